"""Atomic writes (rio3d.utils.io): what a killed writer leaves is swept on resume."""

from rio3d.utils.io import remove_stale_temporaries, write_text_atomic


def test_stale_temporaries_are_removed_and_nothing_else(tmp_path):
    write_text_atomic(tmp_path / "train.txt", "a\n")
    (tmp_path / ".train.txt.ab12.tmp").write_text("half")  # atomic_open's, killed
    (tmp_path / ".scan.cd34.partial").mkdir()  # atomic_dir's, killed
    (tmp_path / ".scan.cd34.partial" / "mesh.obj").write_text("v")
    (tmp_path / ".synth").mkdir()  # a state folder: kept
    (tmp_path / "deep").mkdir()
    (tmp_path / "deep" / ".x.tmp").write_text("")  # subfolders are not swept
    assert remove_stale_temporaries(tmp_path) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == [".synth", "deep", "train.txt"]
    assert (tmp_path / "deep" / ".x.tmp").is_file()
    assert remove_stale_temporaries(tmp_path / "missing") == 0


def test_keep_unchanged_leaves_an_equal_file_alone(tmp_path):
    import os

    from rio3d.utils.io import write_json_atomic

    path = tmp_path / "a.json"
    write_json_atomic(path, {"a": 1}, indent=None, keep_unchanged=True)  # a new file
    os.utime(path, ns=(1_000_000_000, 1_000_000_000))
    write_json_atomic(path, {"a": 1}, indent=None, keep_unchanged=True)
    assert path.stat().st_mtime_ns == 1_000_000_000  # the same content: left alone
    write_json_atomic(path, {"a": 2}, indent=None, keep_unchanged=True)
    assert path.read_text() == '{"a": 2}\n' and path.stat().st_mtime_ns != 1_000_000_000
    write_text_atomic(path, '{"a": 2}\n')  # without it, written anyway
    assert path.stat().st_mtime_ns != 1_000_000_000
