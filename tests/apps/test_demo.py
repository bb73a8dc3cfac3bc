from rio3d.apps.demo import DemoConfig, available_methods, run_demo


def test_demo_on_a_tiny_dataset(tmp_path, capsys):
    cfg = DemoConfig(out=tmp_path / "out", cache=tmp_path / "cache", scenes=1, preset="tiny",
                     methods=("fpfh",), workers=1)
    summaries = run_demo(cfg, progress=False)
    text = capsys.readouterr().out
    assert "Table 3" in text and "| fpfh |" in text and "pictures:" in text
    assert summaries["fpfh"]["instances"] >= 1
    pics = list((tmp_path / "out" / "pictures").glob("*.png"))
    assert pics
    from PIL import Image

    with Image.open(pics[0]) as im:
        assert im.size[0] > 1000
    page = (tmp_path / "out" / "report.html").read_text()  # the pictures are on the page
    assert "report:" in text and page.count("data:image/jpeg") == len(pics)
    # the dataset is reused from the cache
    cached = list((tmp_path / "cache").iterdir())
    run_demo(cfg, progress=False)
    assert list((tmp_path / "cache").iterdir()) == cached


def test_available_methods_lists_the_handcrafted_ones():
    assert available_methods()[:2] == ("fpfh", "shot")
