import json

import numpy as np
import pytest
import torch

from rio3d.models.patchset import PatchSet, dequantize, quantize
from rio3d.models.train import TrainConfig, quarter_turns, train, triplet_loss


def test_triplet_loss_values():
    a = torch.tensor([[1.0, 0.0]])
    p = torch.tensor([[1.0, 0.0]])
    n = torch.tensor([[0.0, 1.0]])
    assert float(triplet_loss(a, p, n)) == 0.0  # 0 - 2 + 1 < 0
    assert float(triplet_loss(a, n, p)) == pytest.approx(3.0)  # 2 - 0 + 1
    assert float(triplet_loss(a, a, a, margin=0.5)) == pytest.approx(0.5)


def test_quarter_turns_and_quantisation():
    x = torch.arange(2 * 1 * 4 * 4 * 4, dtype=torch.float32).reshape(2, 1, 4, 4, 4)
    out = quarter_turns(x, torch.tensor([0, 1]))
    torch.testing.assert_close(out[0], x[0])
    torch.testing.assert_close(out[1], torch.rot90(x[1], 1, dims=(1, 2)))
    v = np.linspace(-1, 1, 11)
    assert np.abs(dequantize(quantize(v)) - v).max() < 1 / 127


def blob_set(n=96, seed=0, R=32):
    """Patches of random blobs; a positive is its anchor with noise, negatives other blobs."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.linspace(-1, 1, R)] * 3, indexing="ij"), -1)

    def blob(c):
        d = np.linalg.norm(g - c, axis=-1) - 0.5
        return np.clip(d * 4, -1, 1)

    cs = rng.uniform(-0.4, 0.4, (n, 3))
    anchors = np.stack([blob(c) for c in cs])
    pos = np.clip(anchors + rng.normal(0, 0.05, anchors.shape), -1, 1)
    negs = np.stack([blob(c) for c in rng.uniform(-0.4, 0.4, (n, 3))])
    def kinds(a):  # both RIO scales alike
        return {"0.6m32": quantize(a), "1.2m32": quantize(a)}

    return PatchSet(kinds(anchors), kinds(pos), np.arange(n) % 4, kinds(negs),
                    (np.arange(n) + 1) % 4, np.zeros(n, np.uint8))


def cfg_for(tmp_path, name, epochs):
    return TrainConfig(root=tmp_path, out=tmp_path / name, epochs=epochs, steps_per_epoch=12,
                       batch_size=8, seed=3, threads=1)


def test_a_tiny_training_run_lowers_the_loss(tmp_path):
    data = blob_set()
    model = train(cfg_for(tmp_path, "run", 4), progress=False, data=data)
    hist = json.loads((tmp_path / "run" / "loss.json").read_text())
    assert len(hist) == 4
    assert hist[-1]["loss"] < hist[0]["loss"]
    assert (tmp_path / "run" / "loss.png").stat().st_size > 1000
    assert (tmp_path / "run" / "epoch-004.pt").is_file() and model.is_file()
    from rio3d.models.checkpoint import load_checkpoint

    _, cfg, ck = load_checkpoint(model)
    assert cfg.kind == "multiscale" and ck["meta"]["stage"] == "static"


def test_resume_gives_the_same_model(tmp_path):
    data = blob_set(48)
    straight = train(cfg_for(tmp_path, "a", 3), progress=False, data=data)
    train(cfg_for(tmp_path, "b", 2), progress=False, data=data)  # interrupted after 2
    resumed = train(cfg_for(tmp_path, "b", 3), progress=False, data=data)
    a = torch.load(straight, weights_only=False)["state_dict"]
    b = torch.load(resumed, weights_only=False)["state_dict"]
    for k in a:
        torch.testing.assert_close(a[k], b[k])
    other = cfg_for(tmp_path, "b", 3)
    other.lr = 0.5
    from rio3d.errors import RioError

    with pytest.raises(RioError, match=r"other lr; pass --fresh"):
        train(other, progress=False, data=data)


def test_dynamic_stage_trains_only_the_head(tmp_path):
    data = blob_set(48)
    static = train(cfg_for(tmp_path, "s", 1), progress=False, data=data)
    dyn = cfg_for(tmp_path, "d", 1)
    dyn.stage, dyn.init = "dynamic", static
    model = train(dyn, progress=False, data=data)
    a = torch.load(static, weights_only=False)["state_dict"]
    b = torch.load(model, weights_only=False)["state_dict"]
    enc = [k for k in a if k.startswith("encoders.")]
    head = [k for k in a if k.startswith("head.")]
    assert all(torch.equal(a[k], b[k]) for k in enc)
    assert any(not torch.equal(a[k], b[k]) for k in head)


_TRAIN_SCRIPT = """
import sys
from pathlib import Path
from tests.models.test_train import blob_set, cfg_for
from rio3d.models.train import train
train(cfg_for(Path(sys.argv[1]), "run", 3), progress=False, data=blob_set(48))
"""


def test_a_training_killed_midway_resumes_exactly(tmp_path):
    """SIGKILL a training run after its first epoch's checkpoint, start it again, and its
    model equals that of an uninterrupted run."""
    from tests.conftest import run_killed

    data = blob_set(48)
    whole = torch.load(train(cfg_for(tmp_path / "a", "run", 3), progress=False, data=data),
                       weights_only=True)["state_dict"]
    run_killed(["-c", _TRAIN_SCRIPT, str(tmp_path / "b")],
               lambda: (tmp_path / "b" / "run" / "epoch-001.pt").is_file())
    assert not (tmp_path / "b" / "run" / "model.pt").exists()
    resumed = torch.load(train(cfg_for(tmp_path / "b", "run", 3), progress=False, data=data),
                         weights_only=True)["state_dict"]
    for k in whole:
        torch.testing.assert_close(whole[k], resumed[k], rtol=0, atol=0)


def test_a_run_with_other_settings_or_init_is_refused_until_fresh(tmp_path):
    """The run's stamp covers the settings and the --init checkpoint's content; the error
    names what differs and the flag that starts afresh."""
    from rio3d.errors import RioError
    from rio3d.models.train import discard_run

    data = blob_set(48)
    init = train(cfg_for(tmp_path, "init", 1), progress=False, data=data)
    cfg = cfg_for(tmp_path, "run", 1)
    cfg.init = tmp_path / "init.pt"
    cfg.init.write_bytes(init.read_bytes())
    train(cfg, progress=False, data=data)
    cfg.epochs = 2
    ck = torch.load(init, weights_only=True)  # same path, other content
    ck["state_dict"] = {k: v + 0.01 if v.is_floating_point() else v
                        for k, v in ck["state_dict"].items()}
    torch.save(ck, cfg.init)
    with pytest.raises(RioError, match=r"other init_sha256.*--fresh"):
        train(cfg, progress=False, data=data)
    discard_run(cfg.out)
    assert not (cfg.out / "last.pt").exists()
    train(cfg, progress=False, data=data)
    assert len(json.loads((cfg.out / "loss.json").read_text())) == 2


def test_near_negatives_take_their_share_of_a_batch(tmp_path):
    """With ``near_share``, that share of a batch's negatives are the pairs' own near
    negatives; without them mined, a positive share is refused; 0 draws as before."""
    from rio3d.errors import RioError
    from rio3d.models.train import TripletSampler

    data = blob_set(64)
    kinds = ["0.6m32", "1.2m32"]
    data.near = {k: np.full_like(v, 255) for k, v in data.anchor.items()}  # all 1.0
    idx = np.arange(64)
    _, _, plain = TripletSampler(data, idx, np.random.default_rng(5), kinds).batch(400, False)
    _, _, zero = TripletSampler(data, idx, np.random.default_rng(5), kinds,
                                0.0).batch(400, False)
    torch.testing.assert_close(plain, zero)
    _, _, mixed = TripletSampler(data, idx, np.random.default_rng(5), kinds,
                                 0.5).batch(400, False)
    is_near = (mixed == 1.0).flatten(1).all(1)
    assert 0.4 < float(is_near.float().mean()) < 0.6
    _, _, only = TripletSampler(data, idx, np.random.default_rng(5), kinds,
                                1.0).batch(50, False)
    assert bool((only == 1.0).all())
    data.near = {}
    with pytest.raises(RioError, match="no near negatives"):
        TripletSampler(data, idx, np.random.default_rng(5), kinds, 0.5)
    cfg = cfg_for(tmp_path, "r", 1)
    cfg.near_share = 1.5
    with pytest.raises(RioError, match="near-share"):
        train(cfg, progress=False, data=data)


def test_a_training_with_near_negatives_runs(tmp_path):
    data = blob_set(48)
    rng = np.random.default_rng(9)
    data.near = {k: v[rng.permutation(len(v))] for k, v in data.anchor.items()}
    cfg = cfg_for(tmp_path, "near", 2)
    cfg.near_share = 0.5
    model = train(cfg, progress=False, data=data)
    assert model.is_file()
    hist = json.loads((tmp_path / "near" / "loss.json").read_text())
    assert len(hist) == 2 and all(np.isfinite(h["loss"]) for h in hist)


def test_dynamic_stage_with_train_encoders_trains_them(tmp_path):
    data = blob_set(48)
    static = train(cfg_for(tmp_path, "s", 1), progress=False, data=data)
    dyn = cfg_for(tmp_path, "d", 1)
    dyn.stage, dyn.init, dyn.train_encoders = "dynamic", static, True
    model = train(dyn, progress=False, data=data)
    a = torch.load(static, weights_only=False)["state_dict"]
    b = torch.load(model, weights_only=False)["state_dict"]
    enc = [k for k in a if k.startswith("encoders.") and a[k].is_floating_point()]
    assert any(not torch.equal(a[k], b[k]) for k in enc)
    # the model records how it was trained (evaluation "auto" reads "lattice")
    meta = torch.load(model, weights_only=False)["meta"]
    assert meta["train_encoders"] is True and meta["lattice"] is False
    assert meta["pair_keypoints"] == "harris"
    # it is a setting of its own: a frozen run in the same folder is refused
    frozen = cfg_for(tmp_path, "d", 2)
    frozen.stage, frozen.init = "dynamic", static
    from rio3d.errors import RioError

    with pytest.raises(RioError, match="train_encoders"):
        train(frozen, progress=False, data=data)


def test_hardest_negatives_pick_the_nearest_of_another_scene():
    """Each anchor gets the candidate nearest it in feature space, never one of its own
    scene; an anchor with no candidate of another scene is flagged."""
    from rio3d.models.train import hardest_negatives

    anchors = torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.6, 0.8]])
    cands = torch.tensor([[0.99, 0.14], [0.8, 0.6], [0.0, 1.0], [-1.0, 0.0]])
    cand_scene = np.array([0, 1, 1, 2])
    hard, found = hardest_negatives(anchors, cands, np.array([0, 1, 9]), cand_scene)
    # anchor 0 (scene 0): candidate 0 is nearer but of its scene, so candidate 1
    torch.testing.assert_close(hard[0], cands[1])
    # anchor 1 (scene 1): candidates 1 and 2 are its own; of 0 and 3, candidate 0
    torch.testing.assert_close(hard[1], cands[0])
    # anchor 2 (scene 9): all candidates allowed; candidate 1 is the nearest
    torch.testing.assert_close(hard[2], cands[1])
    assert found.tolist() == [True, True, True]
    _, found = hardest_negatives(anchors[:1], cands[:1], np.array([0]), np.array([0]))
    assert found.tolist() == [False]


def test_mined_negatives_replace_their_share_and_spare_the_near_ones():
    """``_mine`` replaces about its share of the far negatives by the batch's hardest and
    leaves the near negatives and the anchors without a candidate as they were."""
    from rio3d.models.train import _mine, hardest_negatives

    g = torch.Generator().manual_seed(0)
    fa, fp, fn = (torch.nn.functional.normalize(torch.randn(400, 8, generator=g), dim=1)
                  for _ in range(3))
    scene_a = np.arange(400) % 5
    scene_n = (scene_a + 1) % 5
    near = np.zeros(400, bool)
    near[:100] = True
    scene_n[near] = scene_a[near]
    out = _mine(fa, fp, fn, (scene_a, scene_n, near), 0.5, np.random.default_rng(1))
    hard, _ = hardest_negatives(fa, torch.cat([fa, fp, fn]), scene_a,
                                np.concatenate([scene_a, scene_a, scene_n]))
    changed = ~torch.isclose(out, fn).all(1)
    assert not bool(changed[:100].any())
    share = float(changed[100:].float().mean())
    assert 0.4 < share < 0.6
    torch.testing.assert_close(out[changed], hard[changed])
    # the mined ones are harder: nearer the anchor than the negatives they replace
    d_out = (fa[changed] - out[changed]).pow(2).sum(1)
    d_fn = (fa[changed] - fn[changed]).pow(2).sum(1)
    assert bool((d_out <= d_fn).all())
    torch.testing.assert_close(_mine(fa, fp, fn, (scene_a, scene_n, near), 0.0,
                                     np.random.default_rng(1)), fn)


def test_a_training_with_mined_negatives_runs_and_records_it(tmp_path):
    """A run with ``mined_share`` trains, records the share in its model, differs from the
    run without, and a share outside [0, 1] is refused."""
    from rio3d.errors import RioError

    data = blob_set(48)
    plain = train(cfg_for(tmp_path, "plain", 2), progress=False, data=data)
    cfg = cfg_for(tmp_path, "mined", 2)
    cfg.mined_share = 0.5
    model = train(cfg, progress=False, data=data)
    meta = torch.load(model, weights_only=False)["meta"]
    assert meta["mined_share"] == 0.5
    hist = json.loads((tmp_path / "mined" / "loss.json").read_text())
    assert len(hist) == 2 and all(np.isfinite(h["loss"]) for h in hist)
    a = torch.load(plain, weights_only=False)["state_dict"]
    b = torch.load(model, weights_only=False)["state_dict"]
    assert any(not torch.equal(a[k], b[k]) for k in a if a[k].is_floating_point())
    cfg = cfg_for(tmp_path, "bad", 1)
    cfg.mined_share = -0.1
    with pytest.raises(RioError, match="mined-share"):
        train(cfg, progress=False, data=data)


def room_set(n=64, seed=0):
    """:func:`blob_set` with places: the pairs' positives lie in 4 rescans, 0.2 m apart
    along a line, beside a room pool of 12 patches per rescan."""
    data = blob_set(n, seed)
    rng = np.random.default_rng(seed + 1)
    data.pair_scan = (np.arange(n) % 4).astype(np.int32)
    data.positive_pos = np.stack([np.arange(n) * 0.2, np.zeros(n), np.zeros(n)], 1
                                 ).astype(np.float32)
    data.anchor_pos = data.positive_pos.copy()
    data.near_pos = data.positive_pos + np.float32([0.3, 0, 0])
    data.near = {k: v[rng.permutation(n)] for k, v in data.anchor.items()}
    rows = rng.choice(n, 48)
    data.room = {k: v[rows] for k, v in data.negatives.items()}
    data.room_scan = (np.arange(48) % 4).astype(np.int32)
    data.room_pos = rng.uniform(0, n * 0.2, (48, 3)).astype(np.float32)
    return data


def test_hardest_in_room_takes_the_nearest_far_enough_of_the_same_scan():
    """Each anchor gets the candidate nearest it in feature space among those of its
    positive's scan over 0.5 m from the positive; an anchor with none is flagged."""
    from rio3d.models.train import hardest_in_room

    anchors = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    cands = torch.tensor([[1.0, 0.0], [0.9, 0.1], [0.5, 0.5], [0.0, 1.0]])
    c_scan = np.array([0, 0, 0, 1])
    c_pos = np.array([[0.1, 0, 0], [2.0, 0, 0], [0.0, 3.0, 0], [5.0, 0, 0]])
    hard, found = hardest_in_room(anchors, cands, np.array([0, 0]),
                                  np.zeros((2, 3)), c_scan, c_pos)
    # anchor 0: candidate 0 is its own surface (0.1 m), candidate 3 another scan: so 1
    torch.testing.assert_close(hard[0], cands[1])
    # anchor 1: candidate 3 would be nearest, but it lies in another scan: so 2
    torch.testing.assert_close(hard[1], cands[2])
    assert found.tolist() == [True, True]
    _, found = hardest_in_room(anchors[:1], cands[:1], np.array([0]), np.zeros((1, 3)),
                               c_scan[:1], c_pos[:1])
    assert found.tolist() == [False]
    # semi-hard: only candidates farther than the positive (squared distance 0.05 here):
    # for anchor 0, candidate 1 (0.02) is then too near and candidate 2 (0.5) is taken
    hard, found = hardest_in_room(anchors, cands, np.array([0, 0]), np.zeros((2, 3)),
                                  c_scan, c_pos, beyond=torch.tensor([0.05, 2.0]))
    torch.testing.assert_close(hard[0], cands[2])
    assert found.tolist() == [True, False]  # anchor 1: nothing farther than 2.0 there


def test_room_batches_come_from_few_rescans_with_their_pools():
    """A room batch draws its pairs from ``room_groups`` rescans and the pool patches of
    those rescans; a set without places or pool is refused."""
    from rio3d.errors import RioError
    from rio3d.models.train import TripletSampler

    data = room_set()
    kinds = ["0.6m32", "1.2m32"]
    s = TripletSampler(data, np.arange(64), np.random.default_rng(2), kinds, 0.5, 2, 6)
    for _ in range(5):
        ta, tp, tn, (scene_a, _, near), room = s.room_batch(10)
        tr, r_scan, r_pos, p_scan, p_pos, n_pos = room
        assert ta.shape == tp.shape == tn.shape == (10, 2, 32, 32, 32) and tr.shape[0] == 12
        assert len(set(p_scan)) == 2 and set(r_scan) == set(p_scan)
        assert np.sum(p_scan == p_scan[0]) == 5  # an equal number from each
        assert len(scene_a) == len(near) == 10
        # the places are those of the drawn pairs and pool rows
        for pos, scan, npos in zip(p_pos, p_scan, n_pos, strict=True):
            rows = np.flatnonzero((data.positive_pos == pos).all(1))
            assert len(rows) == 1 and data.pair_scan[rows[0]] == scan
            np.testing.assert_array_equal(npos, data.near_pos[rows[0]])
        for pos, scan in zip(r_pos, r_scan, strict=True):
            assert scan in data.room_scan[(data.room_pos == pos).all(1)]
    bare = blob_set(64)
    with pytest.raises(RioError, match="no room pool"):
        TripletSampler(bare, np.arange(64), np.random.default_rng(2), kinds, 0.0, 2, 6)


def test_room_mining_replaces_its_share_and_a_run_records_it(tmp_path):
    """``_mine_room`` replaces about its share of the far negatives by the hardest of the
    positive's room and spares the near ones; a training run with it (and the other
    negatives' mining) trains and records the share."""
    from rio3d.models.train import _mine_room, hardest_in_room

    g = torch.Generator().manual_seed(0)
    fa, fp, fn, fr = (torch.nn.functional.normalize(torch.randn(m, 8, generator=g), dim=1)
                      for m in (200, 200, 200, 40))
    near = np.zeros(200, bool)
    near[:50] = True
    p_scan = np.arange(200) % 2
    p_pos = np.stack([np.arange(200) * 0.1, np.zeros(200), np.zeros(200)], 1)
    n_pos = p_pos + [0.3, 0, 0]
    r_scan, r_pos = np.arange(40) % 2, np.stack([np.arange(40) * 0.5] + [np.zeros(40)] * 2, 1)
    room = (None, r_scan, r_pos, p_scan, p_pos, n_pos)
    scenes = (np.zeros(200), np.ones(200), near)
    out, taken = _mine_room(fa, fp, fn, fr, scenes, room, 0.5, np.random.default_rng(1))
    assert not taken[:50].any() and 0.4 < taken[50:].mean() < 0.6
    hard, _ = hardest_in_room(fa, torch.cat([fr, fp, fn[:50]]), p_scan, p_pos,
                              np.concatenate([r_scan, p_scan, p_scan[:50]]),
                              np.concatenate([r_pos, p_pos, n_pos[:50]]))
    torch.testing.assert_close(out[taken], hard[taken])
    torch.testing.assert_close(out[~taken], fn[~taken])
    cfg = cfg_for(tmp_path, "room", 2)
    cfg.near_share, cfg.room_share, cfg.mined_share = 0.3, 0.5, 0.5
    cfg.room_groups, cfg.room_pool, cfg.room_semi_hard = 2, 4, True
    model = train(cfg, progress=False, data=room_set(48))
    hist = json.loads((tmp_path / "room" / "loss.json").read_text())
    assert len(hist) == 2 and all(np.isfinite(h["loss"]) for h in hist)
    meta = torch.load(model, weights_only=False)["meta"]
    assert meta["room_share"] == 0.5 and meta["room_semi_hard"] is True
    cfg.room_share = 2.0
    from rio3d.errors import RioError

    with pytest.raises(RioError, match="room-share"):
        train(cfg, progress=False, data=room_set(48))


def test_aligning_quarters_leave_at_most_45_degrees():
    from rio3d.models.train import aligning_quarters

    turns = np.radians([0.0, 30.0, 44.0, 46.0, 90.0, 135.5, 179.0, -179.0, -60.0, -100.0])
    k = aligning_quarters(turns)
    np.testing.assert_array_equal(k, [0, 0, 0, 3, 3, 2, 2, 2, 1, 1])
    left = (turns + k * np.pi / 2 + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.abs(left) <= np.pi / 4 + 1e-9)


def turned_pair_set(n=16, R=8, seed=0):
    """A set whose positives are their anchors' patches turned by q quarter turns (turn
    q * 90 degrees, as a pair's turn is recorded), with near negatives turned alike."""
    rng = np.random.default_rng(seed)
    anchors = rng.uniform(-1, 1, (n, R, R, R))
    q = rng.integers(0, 4, n)
    pos = np.stack([np.rot90(a, k, (0, 1)) for a, k in zip(anchors, q, strict=True)])
    near = np.stack([np.rot90(a, k, (0, 1)) for a, k in
                     zip(anchors[::-1], q, strict=True)])

    def kinds(a):
        return {"0.6m32": quantize(a)}

    data = PatchSet(kinds(anchors), kinds(pos), np.arange(n) % 4,
                    kinds(rng.uniform(-1, 1, (n, R, R, R))), (np.arange(n) + 1) % 4,
                    np.ones(n, np.uint8), near=kinds(near),
                    positive_turn=(q * np.pi / 2 + rng.uniform(-0.7, 0.7, n)).astype(
                        np.float32))
    return data, q


def test_quarter_pair_turns_undo_each_pairs_turn_and_turn_the_pair_as_one():
    """With ``pair_turns="quarter"`` a positive whose surroundings are its anchor's turned
    by q quarter turns (and a little) comes out as its anchor; with augmentation, anchor,
    positive and near negative share one turn; ``any`` leaves the positive turned; sets
    without turns and unknown modes are refused."""
    from rio3d.errors import RioError, UsageError
    from rio3d.models.train import TripletSampler

    data, q = turned_pair_set()
    idx = np.arange(len(q))

    def patch(rows):
        return torch.from_numpy(dequantize(data.anchor["0.6m32"][rows]))

    for augment in (False, True):
        a, p, n = TripletSampler(data, idx, np.random.default_rng(4), ["0.6m32"], 1.0,
                                 pair_turns="quarter").batch(32, augment)
        torch.testing.assert_close(a, p)
        # the triplets' rows, as the sampler draws them first
        rows = np.random.default_rng(4).choice(idx, size=32)
        for b, r in enumerate(rows):  # the near negative (the mirrored row's anchor)
            k = [j for j in range(4) if torch.equal(a[b, 0], torch.rot90(patch(r), j, (0, 1)))]
            assert k == [0] or augment
            assert torch.equal(n[b, 0], torch.rot90(patch(len(q) - 1 - r), k[0], (0, 1)))
    a, p, _ = TripletSampler(data, idx, np.random.default_rng(4), ["0.6m32"]).batch(64, False)
    assert not torch.equal(a, p)  # "any": as sampled
    with pytest.raises(UsageError, match="pair_turns"):
        TripletSampler(data, idx, np.random.default_rng(4), ["0.6m32"], pair_turns="half")
    data.positive_turn = None
    with pytest.raises(RioError, match="--pair-turns any"):
        TripletSampler(data, idx, np.random.default_rng(4), ["0.6m32"], pair_turns="quarter")


def test_recorded_turns_are_undone_by_the_aligning_quarters():
    """The turns the pair miners record, read as ``pair_turns="quarter"`` reads them: a
    patch sampled along axes turned by R (a static positive) has the turn -yaw(R), and one
    of a rescan whose surroundings the ground truth T carried (a dynamic positive, the
    reference sampled along axes turned by T's inverse) the turn +yaw(T); the aligning
    quarter turns bring either back onto the unturned patch."""
    from rio3d.geometry.rotations import rotation_z, yaw_rad
    from rio3d.models.train import aligning_quarters
    from rio3d.volumes.patches import PatchSampler
    from rio3d.volumes.tsdf import TSDFVolume

    rng = np.random.default_rng(0)
    vol = TSDFVolume(rng.uniform(-1, 1, (60, 60, 60)).astype(np.float32), np.zeros(3),
                     0.02, 0.06)
    ps = PatchSampler(vol, 0.64, 32)
    c = np.array([[0.6, 0.6, 0.6]])
    plain = ps(c)[:, None]
    for deg in (90, 180, -90):
        R = rotation_z(np.radians(deg))
        for turn, axes in ((-yaw_rad(R), R), (yaw_rad(R), R.T)):
            k = torch.from_numpy(aligning_quarters(np.array([turn])))
            back = quarter_turns(ps(c, axes[None])[:, None], k)
            torch.testing.assert_close(back, plain, atol=1e-4, rtol=0)


def test_a_training_with_quarter_pair_turns_runs_and_records_it(tmp_path):
    from rio3d.errors import RioError
    from rio3d.models.checkpoint import load_checkpoint

    data = blob_set(48)
    cfg = cfg_for(tmp_path, "q", 1)
    cfg.pair_turns = "quarter"
    with pytest.raises(RioError, match="no turns"):  # a set made by an older rio3d
        train(cfg, progress=False, data=data)
    data.positive_turn = np.random.default_rng(0).uniform(-np.pi, np.pi, len(data))
    _, _, ck = load_checkpoint(train(cfg, progress=False, data=data))
    assert ck["meta"]["pair_turns"] == "quarter"
    assert json.loads((tmp_path / "q" / "loss.json").read_text())[0]["loss"] > 0
