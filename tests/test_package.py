"""The package as a whole: importing it has no side effect; every source folder is a package
and no module is long."""

import subprocess
import sys
from pathlib import Path

import rio3d

SRC = Path(rio3d.__file__).parent


def test_import_has_no_side_effect():
    code = ("import sys; before = set(sys.modules); import rio3d; "
            "new = set(sys.modules) - before; "
            "print(sorted(m for m in new if not m.startswith('rio3d')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "open3d" not in out, out


def test_every_folder_is_a_package_and_modules_are_short():
    for d in [SRC, *(p for p in SRC.rglob("*") if p.is_dir() and p.name != "__pycache__")]:
        assert (d / "__init__.py").is_file(), d
    for f in SRC.rglob("*.py"):
        n = len(f.read_text().splitlines())
        assert n < 600, f"{f.relative_to(SRC)} has {n} lines"
