"""Open3D imported without Open3D-ML's dataset readers (:mod:`rio3d.utils.o3d`), and the
command line's parser built without PyTorch and Open3D.

Each case runs in a fresh interpreter: this session has imported Open3D already."""

import subprocess
import sys


def _run(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_torch_after_the_stand_in_imports_neither_open3d_nor_its_datasets():
    # PyTorch's import asks every loaded module for its __file__ (inspect.getmodule); the
    # stand-in must answer that itself rather than import what it stands in for
    out = _run("from rio3d.utils.o3d import install_lazy_open3d_ml; install_lazy_open3d_ml()\n"
               "import inspect, sys, torch\n"
               "m = sys.modules['open3d.ml.datasets']\n"
               "inspect.getmodule(torch.nn.Module)\n"
               "print(hasattr(m, '__file__'), 'open3d' in sys.modules, 'sklearn' in sys.modules)")
    assert out == "False False False", out


def test_open3d_imports_with_the_stand_in_and_the_real_module_comes_when_asked():
    out = _run("from rio3d.utils.o3d import install_lazy_open3d_ml; install_lazy_open3d_ml()\n"
               "import sys, open3d\n"
               "lazy = type(sys.modules['open3d.ml.datasets']).__name__\n"
               "from open3d.ml import datasets\n"
               "real = hasattr(datasets, 'SemanticKITTI')\n"
               "print(lazy, real, type(sys.modules['open3d.ml.datasets']).__name__)")
    assert out == "_LazyModule True module", out


def test_the_command_line_help_imports_neither_torch_nor_open3d():
    out = _run("import sys\nfrom rio3d.cli.main import build_parser\nbuild_parser()\n"
               "print(sorted(m for m in ('torch', 'open3d') if m in sys.modules))")
    assert out == "[]", out
