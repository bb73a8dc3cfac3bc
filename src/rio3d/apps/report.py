"""``rio3d report``: one self-contained HTML page of a run.

A run is a ``benchmark`` output folder, a ``match-eval`` folder, a ``train`` run folder (its
loss plot), or a ``demo`` output folder (which holds a benchmark and its pictures). The page
has the run's settings, its tables beside the paper's, the failure causes, the plots and
pictures it finds (or draws), and a table of every scored instance that sorts by column.
Everything is inline: CSS, a small script, and the images as data URIs (JPEG, scaled down),
so it opens with no network.
"""

from __future__ import annotations

import base64
import html
import io
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from rio3d.errors import DatasetError
from rio3d.utils.io import write_text_atomic

INSTANCE_COLUMNS = ("method", "rescan", "instance", "label", "rio7", "symmetry", "correct_10",
                    "correct_20", "rotation_error_deg", "translation_error_m", "visible_share",
                    "keypoints", "matches", "inliers", "true_matches", "cause")
"""The per-instance table's columns (keys of ``instances.json``, and the method)."""


@dataclass
class ReportConfig:
    """What ``rio3d report`` writes.

    Attributes:
        run: the run folder (benchmark, match-eval, training or demo output).
        out: the HTML file (default ``RUN/report.html``).
        max_pairs: pictures drawn per method when the run has none of its own (0: none).
        image_width: pictures are scaled down to at most this width (pixels).
    """

    run: Path
    out: Path | None = None
    max_pairs: int = 4
    image_width: int = 720


@dataclass
class RunParts:
    """What a run folder holds."""

    benchmark: Path | None = None
    settings: dict | None = None
    """The benchmark's configuration (its ``run.json``), where it wrote one."""
    match_eval: Path | None = None
    pictures: list[Path] = field(default_factory=list)
    plots: list[Path] = field(default_factory=list)


def find_parts(run: Path) -> RunParts:
    """The benchmark, match-eval and pictures of a run folder.

    Raises:
        DatasetError: the folder is missing, is no run, or its benchmark has no predictions.
    """
    run = Path(run)
    if not run.is_dir():
        raise DatasetError(run, "no such run folder")
    parts = RunParts()
    for cand in (run, run / "benchmark"):
        if (cand / "tables.md").is_file():
            parts.benchmark = cand
            break
    for cand in (run, run / "match-eval"):
        if (cand / "match_metrics.json").is_file():
            parts.match_eval = cand
            break
    training = (run / "loss.json").is_file()
    if parts.benchmark is None and parts.match_eval is None and not training:
        raise DatasetError(run, "not a benchmark, match-eval, training or demo output folder "
                                "(no tables.md, match_metrics.json or loss.json)")
    if parts.benchmark is not None:
        if not _methods(parts.benchmark):
            raise DatasetError(parts.benchmark, "the benchmark has no predictions "
                                                "(no <method>/instances.json)")
        from rio3d.benchmark.runner import RUN_FILE

        if (parts.benchmark / RUN_FILE).is_file():
            parts.settings = json.loads((parts.benchmark / RUN_FILE).read_text())["config"]
    parts.pictures = sorted((run / "pictures").glob("*.png")) if (run / "pictures").is_dir() \
        else []
    for folder in {p for p in (run, parts.match_eval) if p is not None}:
        parts.plots += sorted(folder.glob("*.png"))
    return parts


def _methods(bench: Path) -> list[str]:
    return sorted(p.parent.name for p in bench.glob("*/instances.json"))


# markdown (the subset the tables files use) ---------------------------------------------------
def markdown_to_html(text: str) -> str:
    """Headings, paragraphs with inline code and bold, and pipe tables."""
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in lines[i].strip().strip("|").split("|")])
                i += 1
            out.append(_table(rows))
            continue
        m = re.match(r"^(#{1,4}) (.*)", line)
        if m:
            level = min(len(m.group(1)) + 1, 5)
            out.append(f"<h{level}>{_inline(m.group(2))}</h{level}>")
        elif line.strip():
            para = [line]
            while i + 1 < len(lines) and lines[i + 1].strip() and not lines[i + 1].startswith(
                    ("|", "#")):
                i += 1
                para.append(lines[i])
            out.append(f"<p>{_inline(' '.join(para))}</p>")
        i += 1
    return "\n".join(out)


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"`([^`]*)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]*)\*\*", r"<b>\1</b>", t)


def _table(rows: list[list[str]]) -> str:
    head, body = rows[0], [r for r in rows[1:] if not all(set(c) <= set("-: ") for c in r)]
    th = "".join(f"<th>{_inline(c)}</th>" for c in head)
    trs = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body)
    return f"<table><thead><tr>{th}</tr></thead><tbody>{trs}</tbody></table>"


# images ---------------------------------------------------------------------------------------
def image_data_uri(path: Path, width: int) -> str:
    """A picture as a JPEG data URI, scaled down to at most ``width`` pixels across."""
    from PIL import Image

    with Image.open(path) as im:
        im = im.convert("RGB")
        if im.width > width:
            im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
        buf = io.BytesIO()
        im.save(buf, "JPEG", quality=82)
    return "data:image/jpeg;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _figure(path: Path, width: int) -> str:
    return (f'<figure><img alt="{html.escape(path.name)}" src="{image_data_uri(path, width)}">'
            f"<figcaption>{html.escape(path.stem)}</figcaption></figure>")


def _draw_pictures(parts: RunParts, cfg: ReportConfig, tmp: Path) -> list[Path]:
    """The benchmark's pairs drawn (as the demo does), when its dataset is at hand."""
    from rio3d.apps.demo import write_pictures

    if parts.benchmark is None or parts.settings is None or cfg.max_pairs < 1:
        return []
    root = Path(parts.settings["root"])
    if not (root / "3RScan.json").is_file():
        return []
    return write_pictures(root, parts.benchmark, tuple(_methods(parts.benchmark)), tmp,
                          max_pairs=cfg.max_pairs)


# the page -------------------------------------------------------------------------------------
def _instances_table(bench: Path) -> str:
    rows = []
    for m in _methods(bench):
        for r in json.loads((bench / m / "instances.json").read_text()):
            rows.append({**r, "method": m})
    th = "".join(f"<th>{c}</th>" for c in INSTANCE_COLUMNS)
    body = []
    for r in rows:
        cells = []
        for c in INSTANCE_COLUMNS:
            v = r.get(c)
            if isinstance(v, float):
                v = f"{v:.3f}"
            elif c == "rescan" and isinstance(v, str):
                v = v[:8]
            cls = ' class="ok"' if c == "cause" and v == "correct" else (
                ' class="bad"' if c == "cause" else "")
            cells.append(f"<td{cls}>{html.escape('' if v is None else str(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return (f'<table class="sortable"><thead><tr>{th}</tr></thead><tbody>{"".join(body)}'
            f"</tbody></table><p>{len(rows)} instances; click a column to sort.</p>")


CSS = """body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:13px}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f2f2f2;cursor:pointer}td.ok{color:#1a7f37}td.bad{color:#b3261e}
figure{display:inline-block;margin:6px}figcaption{font-size:12px;color:#555}
code{background:#f4f4f4;padding:0 3px}pre{background:#f4f4f4;padding:8px;overflow:auto}"""

SORT_JS = """document.querySelectorAll('table.sortable th').forEach(function(th,i){
th.addEventListener('click',function(){var t=th.closest('table'),b=t.tBodies[0];
var rows=Array.from(b.rows),asc=th.dataset.asc!=='1';th.dataset.asc=asc?'1':'0';
rows.sort(function(x,y){var a=x.cells[i].textContent,c=y.cells[i].textContent;
var p=parseFloat(a),q=parseFloat(c);var r=(!isNaN(p)&&!isNaN(q))?p-q:a.localeCompare(c);
return asc?r:-r;});rows.forEach(function(r){b.appendChild(r);});});});"""


def build_report(cfg: ReportConfig, progress: bool = False) -> Path:
    """Write the report of a run; returns its path."""
    import tempfile

    parts = find_parts(cfg.run)
    out = cfg.out or Path(cfg.run) / "report.html"
    sections = [f"<h1>rio3d report: {html.escape(str(cfg.run))}</h1>"]
    if parts.benchmark is not None:
        if parts.settings is not None:
            sections.append("<h2>Settings</h2><pre>"
                            + html.escape(json.dumps(parts.settings, indent=1)) + "</pre>")
        sections.append(markdown_to_html((parts.benchmark / "tables.md").read_text()))
    if parts.match_eval is not None:
        from rio3d.benchmark.match_eval import table2

        results = json.loads((parts.match_eval / "match_metrics.json").read_text())
        methods = {k: v for k, v in results.items() if not k.startswith("_")}
        sections.append("<h2>Keypoint matching (Table 2)</h2>"
                        + markdown_to_html(table2(methods)))
    with tempfile.TemporaryDirectory() as tmp:
        pictures = parts.pictures or _draw_pictures(parts, cfg, Path(tmp))
        if parts.plots:
            sections.append("<h2>Plots</h2>" + "".join(_figure(p, cfg.image_width)
                                                       for p in parts.plots))
        if pictures:
            sections.append("<h2>Pairs</h2><p>Each object at its predicted pose (left) and "
                            "at its true pose (right), in its own colour in both; the legend "
                            "marks it green where correct at 20 cm, 20 deg and red where "
                            "wrong, with the cause.</p>"
                            + "".join(_figure(p, cfg.image_width) for p in pictures))
    if parts.benchmark is not None:
        sections.append("<h2>Every instance</h2>" + _instances_table(parts.benchmark))
    page = ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>rio3d report</title>"
            f"<style>{CSS}</style></head><body>{''.join(sections)}"
            f"<script>{SORT_JS}</script></body></html>\n")
    write_text_atomic(out, page)
    return out
