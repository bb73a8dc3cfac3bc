"""Entry point of the ``rio3d`` command.

Every command is registered by a module of this package and implemented as a thin function
over the library; errors become one line on standard error (``--debug`` shows the traceback
instead) and the exit status says which kind: 2 for a usage error (an unknown option value,
method, split or preset, a count out of range), 1 for bad input data or a failed write.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rio3d import __version__
from rio3d.errors import RioError, UsageError

COMMAND_MODULES = ("rio3d.cli.dataset_cmds", "rio3d.cli.synth_cmds", "rio3d.cli.pipeline_cmds",
                   "rio3d.cli.learn_cmds", "rio3d.cli.report_cmds")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every command registered."""
    import importlib

    from rio3d.utils.o3d import install_lazy_open3d_ml

    install_lazy_open3d_ml()  # the command starts faster; see rio3d.utils.o3d
    parser = argparse.ArgumentParser(
        prog="rio3d",
        description="3D object instance re-localization in changing indoor scenes "
                    "(RIO / 3RScan). Run 'rio3d COMMAND --help' for a command's options.",
    )
    parser.add_argument("--version", action="version", version=f"rio3d {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the full traceback when a command fails")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except RioError as exc:
        if args.debug:
            raise
        print(f"rio3d {args.command}: error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, UsageError) else 1
    except OSError as exc:  # an unwritable output folder, a full disk...
        if args.debug:
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"rio3d {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"rio3d {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(status or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
