"""No traceback from misuse: one line naming the problem, exit status 2 for usage errors and
1 for bad data; ``--debug`` keeps the traceback."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rio3d.cli.main import main
from rio3d.errors import UsageError


def run(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("argv", [
    ["benchmark", "{root}", "--split", "foo", "--out", "{tmp}/b"],
    ["benchmark", "{root}", "--k", "0", "--out", "{tmp}/b"],
    ["benchmark", "{root}", "--workers", "-1", "--out", "{tmp}/b"],
    ["benchmark", "{root}", "--methods", "sift", "--out", "{tmp}/b"],
    ["benchmark", "{root}", "--methods", ",", "--out", "{tmp}/b"],
    ["synth", "{tmp}/s", "--scenes", "0"],
    ["synth", "{tmp}/s", "--scenes", "2", "--preset", "huge"],
    ["train", "{root}", "--epochs", "0", "--out", "{tmp}/t"],
    ["match-eval", "{root}", "--split", "nope", "--methods", "fpfh", "--out", "{tmp}/m"],
    ["benchmark", "{root}", "--weights", "rio", "--out", "{tmp}/b"],
    ["benchmark", "{root}", "--weights", "fpfh={root}/3RScan.json", "--out", "{tmp}/b"],
    ["benchmark", "{root}", "--weights", "rio={tmp}/none.pt", "--out", "{tmp}/b"],
    ["relocalize", "{root}", "--reference", "r", "--rescan", "s", "--out", "{tmp}/p.json",
     "--weights", "rio={tmp}/none.pt"],
    ["match-eval", "{root}", "--weights", "rio=", "--out", "{tmp}/m"],
    ["benchmark", "{root}", "--device", "tpu", "--out", "{tmp}/b"],
    ["train", "{root}", "--device", "gpu", "--out", "{tmp}/t"],
    ["train", "{root}", "--room-share", "1.5", "--out", "{tmp}/t"],
    ["train", "{root}", "--pair-turns", "half", "--out", "{tmp}/t"],
])
def test_usage_errors_exit_2_in_one_line(toy, tmp_path, capsys, argv):
    argv = [a.format(root=toy.root, tmp=tmp_path) for a in argv]
    with pytest.raises(SystemExit) as e:  # argparse refuses the value itself...
        raise SystemExit(main(argv))  # ...or the command does, returning its status
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err


def test_command_level_usage_errors(toy, tmp_path, capsys):
    code, err = run(capsys, ["benchmark", str(toy.root), "--methods", "sift",
                             "--out", str(tmp_path / "b")])
    assert code == 2 and len(err.strip().splitlines()) == 1 and "sift" in err


def test_cuda_without_a_gpu_is_one_line(toy, tmp_path, capsys):
    """``--device cuda`` where PyTorch sees no GPU: a usage error naming the option, before
    any work, for each command that runs a network."""
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    for argv in (["benchmark", str(toy.root), "--methods", "rio", "--device", "cuda",
                  "--out", str(tmp_path / "b")],
                 ["match-eval", str(toy.root), "--methods", "rio", "--device", "cuda",
                  "--out", str(tmp_path / "m")],
                 ["train", str(toy.root), "--device", "cuda", "--epochs", "1",
                  "--out", str(tmp_path / "t")]):
        code, err = run(capsys, argv)
        assert code == 2 and len(err.strip().splitlines()) == 1 and "--device cuda" in err
    assert not (tmp_path / "t" / "model.pt").exists()


def test_data_errors_exit_1(toy, tmp_path, capsys):
    code, err = run(capsys, ["benchmark", str(toy.root), "--split", "train",
                             "--out", str(tmp_path / "b")])
    assert code == 1 and "no rescans" in err and len(err.strip().splitlines()) == 1
    code, err = run(capsys, ["train", str(toy.root), "--init", str(tmp_path / "none.pt"),
                             "--out", str(tmp_path / "t"), "--epochs", "1"])
    assert code == 1 and "none.pt" in err and len(err.strip().splitlines()) == 1


def test_unwritable_output_is_one_line(toy, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, err = run(capsys, ["evaluate", str(toy.root), str(tmp_path / "missing.json")])
    assert code == 1 and "missing.json" in err
    code, err = run(capsys, ["synth", str(blocker / "sub"), "--scenes", "1", "--preset",
                             "tiny"])
    assert code == 1 and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_debug_keeps_the_traceback(toy, tmp_path):
    with pytest.raises(UsageError):
        main(["--debug", "benchmark", str(toy.root), "--methods", "sift",
              "--out", str(tmp_path / "b")])


@settings(max_examples=25, deadline=None)
@given(k=st.integers(-5, 0), workers=st.integers(-5, 0))
def test_fuzzed_counts_never_trace(k, workers):
    for argv in (["benchmark", "/nonexistent", "--k", str(k), "--out", "/tmp/x"],
                 ["benchmark", "/nonexistent", "--workers", str(workers), "--out", "/tmp/x"],
                 ["synth", "/tmp/x", "--scenes", str(k)]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2


def _value_options(command: str) -> list[str]:
    """The options of a subcommand that take a value."""
    import argparse

    from rio3d.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return [a.option_strings[-1] for a in sub.choices[command]._actions
            if a.option_strings and a.nargs != 0 and a.dest != "help"]


# every subcommand with options that take a value, but demo (which, given valid values,
# would run; info and validate take none), each with arguments that
# point nowhere, so that a value the parser accepts still ends in a data error, not a run
_NOWHERE = {
    "evaluate": ["/nonexistent/root", "/nonexistent/p.json"],
    "synth": ["/dev/null/out", "--scenes", "1"],
    "render": ["/nonexistent/scan", "--out", "/dev/null/x.png"],
    "relocalize": ["/nonexistent/root", "--reference", "a", "--rescan", "b",
                   "--out", "/dev/null/p.json"],
    "benchmark": ["/nonexistent/root", "--out", "/dev/null/b"],
    "train": ["/nonexistent/root", "--out", "/dev/null/t"],
    "match-eval": ["/nonexistent/root", "--out", "/dev/null/m"],
}
_VALUES = st.one_of(st.integers(-3, 3).map(str), st.sampled_from(
    ["", "foo", "0.0", "-1e9", "nan", "rio=", "=x", "fpfh,,shot", "fpfh+fpfh", "a=b=c"]))


@pytest.mark.parametrize("command", sorted(_NOWHERE))
def test_fuzzed_options_of_every_command_never_trace(command, capsys):
    """Any value for any option of any command: exit status 2 (usage) or 1 (data), with an
    error message and never a traceback."""
    options = _value_options(command)
    assert options

    @settings(max_examples=20, deadline=None)
    @given(opt=st.sampled_from(options), value=_VALUES)
    def check(opt, value):
        argv = [command, *_NOWHERE[command], f"{opt}={value}"]
        try:
            code = main(argv)
        except SystemExit as e:  # argparse refused the value
            code = e.code
        err = capsys.readouterr().err
        assert code in (1, 2), (argv, code, err)
        assert "Traceback" not in err and "error" in err, (argv, err)

    check()
