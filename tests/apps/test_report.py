"""rio3d report: one self-contained HTML page of a run."""

import re
import shutil
import subprocess

import pytest

from rio3d.apps.report import ReportConfig, build_report, find_parts, markdown_to_html
from rio3d.benchmark.runner import BenchmarkConfig, run_benchmark
from rio3d.cli.main import main
from rio3d.errors import DatasetError


@pytest.fixture(scope="module")
def bench_run(tiny_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "bench"
    run_benchmark(BenchmarkConfig(root=tiny_dataset, out=out, methods=("fpfh",), limit=1),
                  progress=False)
    return out


def test_report_of_a_benchmark(bench_run, tmp_path):
    path = build_report(ReportConfig(run=bench_run, out=tmp_path / "r.html", max_pairs=1))
    page = path.read_text()
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    for want in ("Settings", "Table 3", "Table 4", "Why instances were lost",
                 "The paper", "Every instance", "Pairs", "<table", "sortable", "<script>"):
        assert want in page, want
    assert re.search(r'<img alt="[^"]+" src="data:image/jpeg;base64,', page)
    # nothing is fetched: no remote or local references outside the page
    assert not re.search(r'(src|href)="(?!data:)', page)
    assert "http://" not in page and "https://" not in page
    assert path.stat().st_size < 3 * 2 ** 20
    rows = re.findall(r"<tr><td>fpfh</td>", page)
    assert len(rows) >= 1  # one row per scored instance


def test_markdown_tables_and_inline_code():
    out = markdown_to_html("# T\n\nsome `code` and **bold**\n\n| a | b |\n|---|---|\n| 1 | 2 |\n")
    assert "<h2>T</h2>" in out and "<code>code</code>" in out and "<b>bold</b>" in out
    assert "<th>a</th>" in out and "<td>2</td>" in out and "---" not in out


def test_bad_run_folders(tmp_path, bench_run, capsys):
    with pytest.raises(DatasetError, match="no such run folder"):
        find_parts(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="not a benchmark"):
        find_parts(tmp_path / "empty")
    no_preds = tmp_path / "nopreds"
    no_preds.mkdir()
    shutil.copy(bench_run / "tables.md", no_preds / "tables.md")
    with pytest.raises(DatasetError, match="no predictions"):
        find_parts(no_preds)
    assert main(["report", str(tmp_path / "empty")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a benchmark" in err[0]
    assert not (tmp_path / "empty" / "report.html").exists()


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.mark.skipif(_chromium() is None,
                    reason="no Chromium (install it with: apt-get install chromium)")
def test_report_opens_in_headless_chromium(bench_run, tmp_path):
    """The page renders offline in a real browser: a screenshot is written and is not
    blank."""
    from PIL import Image

    path = build_report(ReportConfig(run=bench_run, out=tmp_path / "r.html", max_pairs=1))
    shot = tmp_path / "shot.png"
    subprocess.run([_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
                    "--no-first-run", "--proxy-server=127.0.0.1:9", f"--screenshot={shot}",
                    "--window-size=1200,1600", path.as_uri()],
                   check=True, capture_output=True, timeout=120)
    with Image.open(shot) as im:
        lo, hi = im.convert("L").getextrema()
    assert hi - lo > 100  # text and pictures, not an empty page


def test_report_of_a_training_run(tmp_path):
    """A training folder: its loss plot, embedded."""
    from PIL import Image

    run = tmp_path / "train"
    run.mkdir()
    (run / "loss.json").write_text("[]")
    Image.new("RGB", (1600, 900), (200, 30, 30)).save(run / "loss.png")
    page = build_report(ReportConfig(run=run)).read_text()
    assert (run / "report.html").is_file()
    assert page.count("data:image/jpeg;base64,") == 1 and "Plots" in page
