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
