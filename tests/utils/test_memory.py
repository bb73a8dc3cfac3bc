"""The allocator setting that keeps freed memory in the process (rio3d.utils.memory)."""

from __future__ import annotations

import subprocess
import sys

import pytest

CHECK = """
import numpy as np
from rio3d.utils import memory
first = memory.keep_freed_memory()
again = memory.keep_freed_memory()
a = np.ones(50_000_000 // 8)  # a block glibc would otherwise map and unmap
s = float(a.sum())
del a
print(first, again, s)
"""


def _run(env_value: str | None) -> list[str]:
    import os

    env = dict(os.environ)
    env.pop("RIO3D_KEEP_MEMORY", None)
    if env_value is not None:
        env["RIO3D_KEEP_MEMORY"] = env_value
    out = subprocess.run([sys.executable, "-c", CHECK], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.split()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_applied_once_on_linux_and_arrays_work():
    first, again, total = _run(None)
    assert first == again == "True"
    assert float(total) == 50_000_000 // 8


def test_switched_off_by_the_environment():
    first, again, total = _run("0")
    assert first == again == "False"
    assert float(total) == 50_000_000 // 8


def test_the_command_and_the_workers_apply_it(monkeypatch):
    """Both entry points call it: the command line and the worker initializer."""
    import rio3d.utils.memory as memory
    from rio3d.cli.main import main
    from rio3d.utils import parallel

    calls = []
    monkeypatch.setattr(memory, "keep_freed_memory", lambda: calls.append(1) or True)
    parallel._init_worker()
    with pytest.raises(SystemExit):
        main(["--version"])
    assert len(calls) == 2
