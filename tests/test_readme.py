"""The README's Python example runs as written (on a small generated dataset in place of
the demo's)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_example_prints_poses_and_a_recall(tiny_dataset, monkeypatch, capsys):
    import rio3d.apps.demo as demo

    blocks = python_blocks()
    assert blocks, "README.md has no Python example"
    # the demo's dataset takes minutes to make: the tiny one stands in for it
    monkeypatch.setattr(demo, "demo_dataset", lambda cfg, progress=True: tiny_dataset)
    exec(compile(blocks[0], str(README), "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out.splitlines()
    recall = [line for line in out if line.startswith("recall at 10 cm, 10 deg: ")]
    assert len(recall) == 1
    n = int(re.search(r"over (\d+) objects", recall[0]).group(1))
    assert n >= 1
    poses = [line for line in out if re.match(r"^\d+ \d+ \[\[", line)]
    assert len(poses) == n  # each pose's first line: instance, inliers, the matrix
