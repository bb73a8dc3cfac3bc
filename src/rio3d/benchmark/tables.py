"""Tables 3 and 4 of the paper, in Markdown, for any set of methods."""

from __future__ import annotations

from rio3d.benchmark.diagnostics import CAUSES, SCORED_RIGHT, TRUTH_HIGHER
from rio3d.dataset.labels import RIO7_CLASSES

PAPER_TABLE3: dict[str, tuple[float, float, float, float, float, float]] = {
    "FPFH": (2.61, 7.25, 0.0645, 8.36, 10.57, 0.0776),
    "SHOT": (6.79, 5.35, 0.0268, 12.27, 8.18, 0.0393),
    "3DMatch (dynamic)": (5.48, 5.81, 0.0542, 13.05, 7.30, 0.0708),
    "RIO multi-scale (static)": (9.92, 4.33, 0.0425, 17.75, 6.39, 0.0545),
    "RIO multi-scale (dynamic)": (15.14, 4.75, 0.0437, 23.76, 6.08, 0.0547),
}
"""The paper's Table 3 on the real 3RScan test set: recall, MRE (deg), MTE (m) at 10 cm / 10
deg, then the same at 20 cm / 20 deg."""

PAPER_TABLE4: dict[str, dict[str, float]] = {
    "FPFH": {"seating": 5.08, "table / cabinet": 9.33, "items": 5.06, "bed / sofa": 56.52,
             "cushions": 0.00, "appliances": 11.11, "structure": 0.00, "average": 12.44},
    "SHOT": {"seating": 12.71, "table / cabinet": 5.33, "items": 13.92, "bed / sofa": 21.74,
             "cushions": 15.52, "appliances": 16.67, "structure": 0.00, "average": 12.27},
    "3DMatch": {"seating": 6.78, "table / cabinet": 21.33, "items": 7.59, "bed / sofa": 34.78,
                "cushions": 8.62, "appliances": 33.33, "structure": 8.33, "average": 17.25},
    "RIO-S": {"seating": 14.41, "table / cabinet": 25.33, "items": 11.39, "bed / sofa": 34.78,
              "cushions": 8.62, "appliances": 44.44, "structure": 16.67, "average": 22.23},
    "RIO-D": {"seating": 21.19, "table / cabinet": 29.33, "items": 16.46, "bed / sofa": 47.83,
              "cushions": 10.34, "appliances": 55.56, "structure": 33.33, "average": 30.58},
}
"""The paper's Table 4: recall (%) per RIO7 class at 20 cm / 20 deg."""


def _f(x: float | None, digits: int) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def table3(summaries: dict[str, dict]) -> str:
    """Table 3: recall and median errors at both thresholds, one row per method."""
    lines = ["| method | recall 10 cm, 10 deg | MRE deg | MTE m | recall 20 cm, 20 deg | MRE deg "
             "| MTE m | instances |",
             "|---|---|---|---|---|---|---|---|"]
    for name, s in summaries.items():
        a, b = s["at_10cm_10deg"], s["at_20cm_20deg"]
        lines.append(f"| {name} | {_f(a['recall'], 2)} | {_f(a['mre_deg'], 2)} | "
                     f"{_f(a['mte_m'], 4)} | {_f(b['recall'], 2)} | {_f(b['mre_deg'], 2)} | "
                     f"{_f(b['mte_m'], 4)} | {s['instances']} |")
    return "\n".join(lines)


def table4(summaries: dict[str, dict]) -> str:
    """Table 4: recall per RIO7 class at 20 cm / 20 deg, one column per method."""
    names = list(summaries)
    lines = ["| class | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for cls in (*RIO7_CLASSES, "average"):
        vals = [_f(summaries[n]["per_class_at_20cm_20deg"].get(cls), 2) for n in names]
        lines.append(f"| {'**average**' if cls == 'average' else cls} | " + " | ".join(vals)
                     + " |")
    return "\n".join(lines)


def paper_tables() -> str:
    """The paper's own Tables 3 and 4 (real 3RScan test set), for comparison."""
    t3 = ["| method (paper, real test set) | recall 10 cm, 10 deg | MRE deg | MTE m | "
          "recall 20 cm, 20 deg | MRE deg | MTE m |", "|---|---|---|---|---|---|---|"]
    for name, r in PAPER_TABLE3.items():
        t3.append(f"| {name} | {r[0]:.2f} | {r[1]:.2f} | {r[2]:.4f} | {r[3]:.2f} | {r[4]:.2f} | "
                  f"{r[5]:.4f} |")
    names = list(PAPER_TABLE4)
    t4 = ["| class (paper) | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for cls in (*RIO7_CLASSES, "average"):
        t4.append(f"| {cls} | " + " | ".join(f"{PAPER_TABLE4[n][cls]:.2f}" for n in names)
                  + " |")
    return "\n".join(t3) + "\n\n" + "\n".join(t4)


def causes_table(causes: dict[str, dict[str, int]]) -> str:
    """Why instances were lost: per method, the count (and share) of each cause of
    :mod:`rio3d.benchmark.diagnostics`, in their order of precedence; where the counts hold
    :data:`~rio3d.benchmark.diagnostics.SCORED_RIGHT`, a last row of the lost instances
    whose right pose the verifier had among those it scored; where they hold
    :data:`~rio3d.benchmark.diagnostics.TRUTH_HIGHER`, one of the lost instances whose
    ground truth the verifier's score ranks above the chosen pose."""
    names = list(causes)
    lines = ["| cause | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    totals = {n: sum(v for c, v in causes[n].items() if c in CAUSES) for n in names}
    for c in CAUSES:
        cells = []
        for n in names:
            k, tot = causes[n].get(c, 0), totals[n]
            cells.append(f"{k} ({100.0 * k / tot:.1f}%)" if tot else "0")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    lines.append("| **instances** | " + " | ".join(str(totals[n]) for n in names) + " |")
    if any(SCORED_RIGHT in causes[n] for n in names):
        lines.append("| lost, a right pose among those the verifier scored | " + " | ".join(
            str(causes[n].get(SCORED_RIGHT, "-")) for n in names) + " |")
    if any(TRUTH_HIGHER in causes[n] for n in names):
        lines.append("| lost, the verifier's score higher for the truth than for the chosen "
                     "pose | " + " | ".join(str(causes[n].get(TRUTH_HIGHER, "-"))
                                          for n in names) + " |")
    return "\n".join(lines)
