import json

import pytest

from rio3d.cli.main import build_parser, main
from rio3d.dataset.predictions import Prediction, write_predictions
from rio3d.errors import UsageError


def test_every_command_has_help(capsys):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        text = p.format_help()
        assert p.description, name
        for action in p._actions:
            if action.dest != "help":
                assert action.help, f"{name} {action.dest} has no help"
        assert "usage" in text


def test_info_json(toy, capsys):
    assert main(["info", str(toy.root), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["rigid"] == 3 and set(info) >= {"scenes", "splits", "symmetry"}


def test_validate_ok_and_bad(toy, capsys):
    assert main(["validate", str(toy.root)]) == 0
    (toy.root / toy.ref / "semseg.v2.json").write_text("nope")
    assert main(["validate", str(toy.root)]) == 1
    assert "semseg.v2.json" in capsys.readouterr().out


def test_evaluate_json_exact_keys(toy, tmp_path, capsys):
    write_predictions(tmp_path / "p.json", [Prediction(toy.ref, toy.rescan, 1, toy.T[1])])
    assert main(["evaluate", str(toy.root), str(tmp_path / "p.json"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s) == {"instances", "at_10cm_10deg", "at_20cm_20deg", "per_class_at_20cm_20deg"}
    assert set(s["at_10cm_10deg"]) == {"recall", "mre_deg", "mte_m"}
    assert s["instances"] == 3
    assert main(["evaluate", str(toy.root), str(tmp_path / "p.json"),
                 "--translation-error", "literal"]) == 0
    assert "| method |" in capsys.readouterr().out


def test_bad_input_is_one_line(toy, tmp_path, capsys):
    (tmp_path / "p.json").write_text("{oops")
    assert main(["evaluate", str(toy.root), str(tmp_path / "p.json")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "p.json" in err and "malformed JSON" in err
    assert main(["info", str(tmp_path / "missing")]) == 1
    from rio3d.errors import DatasetError

    with pytest.raises(DatasetError):  # --debug lets the exception through
        main(["--debug", "info", str(tmp_path / "missing")])


def test_pipeline_option_defaults_are_the_pipelines():
    """With no pose options, the command line builds exactly RelocalizerConfig(); each
    pose-stage switch reaches the config, and --paper-pose gives the paper's pose stage."""
    from rio3d.cli.pipeline_cmds import _reloc_config
    from rio3d.pose.relocalize import RelocalizerConfig
    from rio3d.utils.config import config_to_dict

    parser = build_parser()
    args = parser.parse_args(["benchmark", "root", "--out", "o"])
    assert config_to_dict(_reloc_config(args)) == config_to_dict(RelocalizerConfig())
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--hypotheses", "6dof",
                              "--verify", "surface", "--verify-refine", "0",
                              "--candidates", "4"])
    cfg = _reloc_config(args)
    assert (cfg.ransac.dof, cfg.verify.score, cfg.verify.refine_top, cfg.candidates) == \
        (6, "surface", 0, 4)
    for dev in ("auto", "cpu"):
        args = parser.parse_args(["benchmark", "root", "--out", "o", "--device", dev])
        assert _reloc_config(args).device == dev
    for ev in ("dense", "patch"):
        args = parser.parse_args(["benchmark", "root", "--out", "o", "--learned-evaluation", ev])
        assert _reloc_config(args).learned_evaluation == ev
    from rio3d.utils.device import cpu_has_bf16

    args = parser.parse_args(["benchmark", "root", "--out", "o", "--learned-precision", "bf16"])
    if cpu_has_bf16():
        assert _reloc_config(args).learned_precision == "bf16"
    else:  # refused in one line before any work
        with pytest.raises(UsageError, match="bfloat16"):
            _reloc_config(args)
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "root", "--out", "o", "--learned-precision", "fp16"])
    for n in (1, 2, 4):
        args = parser.parse_args(["benchmark", "root", "--out", "o", "--learned-turns", str(n)])
        assert _reloc_config(args).learned_turns == n
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "root", "--out", "o", "--learned-turns", "3"])
    assert _reloc_config(parser.parse_args(["benchmark", "root", "--out", "o"])).learned_pool \
        == "sets"
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--learned-pool", "mean"])
    assert _reloc_config(args).learned_pool == "mean"
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "root", "--out", "o", "--learned-pool", "max"])
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-feature-views",
                              "nearest"])
    assert _reloc_config(args).verify.feature_views == "nearest"
    assert _reloc_config(parser.parse_args(["benchmark", "root", "--out", "o"])
                         ).verify.feature_views == "unturned"
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "root", "--out", "o", "--verify-feature-views", "all"])
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--learned-align", "room",
                              "--learned-context", "both"])
    assert (_reloc_config(args).learned_align, _reloc_config(args).learned_context) == \
        ("room", "both")
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--learned-align", "room",
                              "--learned-context", "object", "--paper-pose"])
    assert (_reloc_config(args).learned_align, _reloc_config(args).learned_context) == \
        ("off", "scene")
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-tie", "0.05"])
    assert _reloc_config(args).verify.tie_margin == 0.05
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "root", "--out", "o", "--verify-tie", "-1"])
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-kernel", "soft",
                              "--verify-support", "0.2"])
    assert (_reloc_config(args).verify.kernel, _reloc_config(args).verify.support_weight) == \
        ("soft", 0.2)
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-features", "0.5",
                              "--verify-feature-share", "0.2", "--verify-feature-radius",
                              "0.03"])
    v = _reloc_config(args).verify
    assert (v.feature_weight, v.feature_share, v.feature_radius) == (0.5, 0.2, 0.03)
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-feature-share", "2"])
    with pytest.raises(UsageError, match="feature_share"):
        _reloc_config(args)
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-keep-coarse"])
    assert _reloc_config(args).verify.keep_coarse
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-ranker", "shipped",
                              "--verify-record"])
    assert (_reloc_config(args).verify.ranker, _reloc_config(args).verify.record) == \
        ("shipped", True)
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-ranker", "nope.json"])
    with pytest.raises(UsageError, match=r"nope\.json: cannot read the verifier ranker"):
        _reloc_config(args)
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-ranker", "shipped",
                              "--paper-pose"])
    assert _reloc_config(args).verify.ranker == "off"
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-stay", "0.15"])
    assert _reloc_config(args).verify.stay == 0.15
    args = parser.parse_args(["benchmark", "root", "--out", "o"])
    assert not _reloc_config(args).verify.each_set
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-each-set"])
    assert _reloc_config(args).verify.each_set
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--verify-each-set",
                              "--paper-pose"])
    assert not _reloc_config(args).verify.each_set
    args = parser.parse_args(["benchmark", "root", "--out", "o"])
    assert not _reloc_config(args).pooled_inliers
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--ransac-pooled"])
    assert _reloc_config(args).pooled_inliers
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--ransac-pooled",
                              "--paper-pose"])
    assert not _reloc_config(args).pooled_inliers
    args = parser.parse_args(["benchmark", "root", "--out", "o"])
    assert _reloc_config(args).match_spread == 0.0
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--match-spread", "0.1"])
    assert _reloc_config(args).match_spread == 0.1
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--match-spread", "0.1",
                              "--paper-pose"])
    assert _reloc_config(args).match_spread == 0.0
    args = parser.parse_args(["benchmark", "root", "--out", "o"])
    assert _reloc_config(args).match_hubs == 1.0
    args = parser.parse_args(["relocalize", "root", "--reference", "a", "--rescan", "b",
                              "--out", "o", "--match-hubs", "0"])
    assert _reloc_config(args).match_hubs == 0.0
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--match-hubs", "1",
                              "--paper-pose"])
    assert _reloc_config(args).match_hubs == 0.0
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--fpfh-voxel", "0.05"])
    assert _reloc_config(args).fpfh_voxel == 0.05
    from rio3d.pose.methods import method_components

    descs, _ = method_components("fpfh+shot", fpfh_voxel=0.05)
    assert [getattr(d, "voxel", None) for d in descs] == [0.05, None]
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "root", "--out", "o", "--fpfh-voxel", "-0.1"])
    for pivot in ("origin", "centroid"):
        args = parser.parse_args(["benchmark", "root", "--out", "o", "--icp-pivot", pivot])
        assert _reloc_config(args).icp_pivot == pivot
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--icp-hold", "0.003"])
    assert _reloc_config(args).icp_hold == 0.003
    args = parser.parse_args(["benchmark", "root", "--out", "o", "--ransac-refits", "50",
                              "--ransac-min-hypotheses", "20000"])
    assert (_reloc_config(args).ransac.local_refits,
            _reloc_config(args).ransac.min_iterations) == (50, 20000)
    for bad in (["--verify-kernel", "gauss"], ["--verify-support", "-1"],
                ["--verify-features", "-1"], ["--verify-feature-radius", "0"],
                ["--icp-pivot", "middle"], ["--icp-hold", "-1"], ["--verify-stay", "-0.1"],
                ["--ransac-refits", "-1"]):
        with pytest.raises(SystemExit):
            parser.parse_args(["benchmark", "root", "--out", "o", *bad])
    args = parser.parse_args(["relocalize", "root", "--reference", "a", "--rescan", "b",
                              "--out", "o", "--rescan-spacing", "0.075"])
    assert _reloc_config(args).keypoints.target_spacing == 0.075
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "root", "--out", "o", "--rescan-spacing", "0"])
    cfg = _reloc_config(parser.parse_args(["benchmark", "root", "--out", "o",
                                           "--paper-pose"]))
    assert (cfg.ransac.dof, cfg.candidates, cfg.refine, cfg.verify.refine_top,
            cfg.learned_turns, cfg.verify.tie_margin, cfg.verify.stay,
            cfg.verify.feature_weight) == (6, 1, "none", 0, 1, 0, 0, 0)


def test_combined_methods_are_checked_part_by_part():
    from rio3d.cli.pipeline_cmds import _methods
    from rio3d.errors import UsageError

    assert _methods("fpfh,fpfh+rio") == ("fpfh", "fpfh+rio")
    with pytest.raises(UsageError, match="unknown method"):
        _methods("fpfh+sift")
    with pytest.raises(UsageError, match="distinct"):
        _methods("shot+shot")


def test_colour_options_reach_the_config():
    from rio3d.cli.pipeline_cmds import _reloc_config

    parser = build_parser()
    cfg = _reloc_config(parser.parse_args(["benchmark", "root", "--out", "o"]))
    assert cfg.match_color.angle == 5 and cfg.verify.color_angle is None
    cfg = _reloc_config(parser.parse_args(
        ["benchmark", "root", "--out", "o", "--match-color", "0", "--verify-color", "10",
         "--match-color-neighbours", "8", "--match-color-radius", "0"]))
    assert cfg.match_color.angle is None and cfg.verify.color_angle == 10
    assert (cfg.match_color.neighbours, cfg.match_color.radius) == (8, 0)
    cfg = _reloc_config(parser.parse_args(["benchmark", "root", "--out", "o", "--paper-pose"]))
    assert cfg.match_color.angle is None and cfg.verify.color_angle is None
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "root", "--out", "o", "--match-color", "200"])
