"""Training the patch networks with the triplet loss (paper, section 4.3).

``L = mean(max(0, |f_a - f_p|^2 - |f_a - f_n|^2 + margin))`` with margin 1, Adam with
learning rate 1e-3. The static stage trains the whole network on static pairs; the dynamic
stage starts from a static checkpoint and, with the single-scale encoders frozen (unless
``train_encoders``), trains the multi-scale encoder on dynamic pairs. Every epoch writes a
checkpoint (atomically); a run started again with the same settings resumes from the last one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F

from rio3d.errors import RioError
from rio3d.models.build import build_patch_set, cache_key
from rio3d.models.checkpoint import load_checkpoint, load_state
from rio3d.models.mining import PairConfig
from rio3d.models.networks import NetConfig, build_network
from rio3d.models.patchset import PatchSet, dequantize, kind_name
from rio3d.utils.config import check_choice, config_to_dict
from rio3d.utils.device import resolve_device
from rio3d.utils.io import atomic_open, write_json_atomic


@dataclass
class TrainConfig:
    """A training run.

    Attributes:
        root: dataset root (its ``train`` split is used).
        model: ``rio``, ``rio-60``, ``rio-120`` or ``3dmatch``.
        stage: ``static`` or ``dynamic``.
        out: run folder (checkpoints, loss log, loss curve, cache).
        init: checkpoint to start from (the static model, for the dynamic stage).
        epochs, steps_per_epoch, batch_size: the schedule.
        lr, margin: Adam's learning rate and the triplet margin.
        paper_width: the paper-sized network (for a GPU) instead of the CPU size.
        seed: seeds sampling and initialisation.
        threads: torch threads.
        cache: where training patches are cached (default ``out/cache``).
        workers: processes building the training patches (the patches do not depend on it).
        validation_share: pairs held out for the validation loss.
        near_share: the share of negatives that are the pair's near negative (a patch of
            the positive's own scan 0.1 to 0.5 m from it, mined with the pairs); the others
            come from other scenes. 0: the paper's negatives.
        mined_share: the share of the other negatives replaced by the hardest negative of
            the batch, mined in descriptor space: of every patch in the batch from another
            scene (the other pairs' anchors, positives and negatives), the one whose feature
            lies nearest the anchor's (:func:`hardest_negatives`). 0: none (the default).
        room_share: the share of the negatives that are not near ones replaced, before
            ``mined_share`` draws from the rest, by the hardest look-alike elsewhere in the
            positive's own room, mined in descriptor space (:func:`hardest_in_room`): of the
            room pool's patches of that rescan and the batch's other positives and near
            negatives there, the nearest to the anchor's feature among those over
            :data:`ROOM_MIN_DISTANCE` from the positive. Batches then come from
            ``room_groups`` rescans each, with ``room_pool`` pool patches of each. 0: none
            (the default; the batches are then drawn as before).
        room_semi_hard: mine in the room only among the candidates farther from the anchor
            than its positive (the hardest of those).
        pairs: how training pairs are made.
        train_encoders: in the dynamic stage, train the single-scale encoders too (the
            paper freezes them there, and so does the default).
        pair_turns: how the turn about the vertical between a pair's two patches is
            left: ``any`` (the default: as sampled, a dynamic pair's ground-truth turn and a
            static pair's random one, then every patch of a triplet turned by its own random
            quarter turns, so the network learns to ignore the turn) or ``quarter`` (each
            positive and its near negative turned by the quarter turns that leave at most
            45 degrees of the pair's turn, :func:`aligning_quarters`, then the triplet's
            anchor, positive and near negative turned by one shared random quarter turn:
            the turns re-localization's learned turns leave, ``--learned-turns 4``, are all
            the network must ignore).
        device: where the network trains: ``cpu`` (default), ``cuda`` or ``auto``
            (:mod:`rio3d.utils.device`); the patches are made on the CPU either way, and
            the checkpoints are written with CPU tensors, so they load anywhere.
    """

    root: Path
    model: str = "rio"
    stage: str = "static"
    out: Path = Path("runs/rio-static")
    init: Path | None = None
    epochs: int = 10
    steps_per_epoch: int = 150
    batch_size: int = 32
    lr: float = 1e-3
    margin: float = 1.0
    paper_width: bool = False
    seed: int = 0
    threads: int = 2
    cache: Path | None = None
    workers: int = 1
    validation_share: float = 0.1
    near_share: float = 0.0
    mined_share: float = 0.0
    room_share: float = 0.0
    room_groups: int = 4
    room_pool: int = 16
    room_semi_hard: bool = False
    pairs: PairConfig = field(default_factory=PairConfig)
    device: str = "cpu"
    train_encoders: bool = False
    pair_turns: str = "any"

    def identity(self) -> dict:
        """The settings that must match for a run to resume (the schedule's length, the
        threads and the folders may change)."""
        d = config_to_dict(self)
        for k in ("epochs", "threads", "out", "cache", "workers"):
            del d[k]
        if d.get("pair_turns") == "any":  # the former runs' identity, which had no turns
            del d["pair_turns"]
        return d


def run_stamp(cfg: TrainConfig, data_key: str | None) -> dict:
    """What a training run's checkpoints depend on: its settings, the content of the
    ``--init`` checkpoint, the training data (the patch set's key: the dataset's metadata
    and its scan files' sizes and times) and the package version."""
    import hashlib

    from rio3d import __version__

    init = None
    if cfg.init is not None and Path(cfg.init).is_file():
        init = hashlib.sha256(Path(cfg.init).read_bytes()).hexdigest()
    return json.loads(json.dumps({**cfg.identity(), "init_sha256": init, "data": data_key,
                                  "package_version": __version__}))


def discard_run(out: Path) -> None:
    """Remove an earlier run's checkpoints, loss log and model from ``out`` (``--fresh``);
    the patch cache stays, since its own key decides its reuse."""
    out = Path(out)
    for p in [out / "last.pt", out / "model.pt", out / "loss.json", out / "loss.png",
              *out.glob("epoch-*.pt")]:
        if p.is_file():
            p.unlink()


def triplet_loss(fa: torch.Tensor, fp: torch.Tensor, fn: torch.Tensor,
                 margin: float = 1.0) -> torch.Tensor:
    """The paper's triplet loss on squared L2 distances."""
    dp = (fa - fp).pow(2).sum(1)
    dn = (fa - fn).pow(2).sum(1)
    return F.relu(dp - dn + margin).mean()


def quarter_turns(x: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """Turn each patch ``(B, S, X, Y, Z)`` by ``k[b]`` quarter turns about the vertical."""
    out = torch.empty_like(x)
    for q in range(4):
        sel = k == q
        if sel.any():
            out[sel] = torch.rot90(x[sel], q, dims=(2, 3))
    return out


PAIR_TURNS = ("any", "quarter")
"""The modes of :attr:`TrainConfig.pair_turns`."""


def aligning_quarters(turns: np.ndarray) -> np.ndarray:
    """The quarter turns ``k`` (0 to 3, for :func:`quarter_turns`) that bring a patch whose
    surroundings are turned by ``turns`` (radians about the vertical) nearest to unturned:
    what is left, ``turns + k * pi / 2``, lies within 45 degrees of zero."""
    t = np.asarray(turns, np.float64)
    return (-np.rint(t / (np.pi / 2))).astype(np.int64) % 4


def _forward(net: torch.nn.Module, patches: torch.Tensor) -> torch.Tensor:
    return net(*[patches[:, s] for s in range(patches.shape[1])])


def hardest_negatives(anchors: torch.Tensor, candidates: torch.Tensor,
                      anchor_scene: np.ndarray, candidate_scene: np.ndarray
                      ) -> tuple[torch.Tensor, torch.Tensor]:
    """For each anchor feature ``(B, D)``, the candidate feature ``(M, D)`` nearest to it
    (squared L2) among the candidates of other scenes than the anchor's.

    A candidate of the anchor's own scene is never chosen: without the patches' positions,
    it could be the anchor's own surface a few centimetres away. Returns the chosen
    features ``(B, D)`` (differentiable through ``candidates``) and, per anchor, whether
    it had a candidate at all (where not, its row is the anchor's first candidate and must
    not be used).
    """
    same = np.asarray(anchor_scene)[:, None] == np.asarray(candidate_scene)[None, :]
    return _nearest_allowed(anchors, candidates, torch.from_numpy(~same))


def _nearest_allowed(anchors: torch.Tensor, candidates: torch.Tensor, allowed: torch.Tensor,
                     d: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Per anchor, the candidate nearest it (squared L2, ``d`` when already computed) among
    those ``allowed`` ``(B, M)``, and whether it had any (the hard-negative choice of
    :func:`hardest_negatives` and :func:`hardest_in_room`)."""
    if d is None:
        d = torch.cdist(anchors.detach(), candidates.detach()).pow(2)
    d = d.masked_fill(~allowed.to(d.device), float("inf"))
    j = d.argmin(1)
    found = torch.isfinite(d.gather(1, j[:, None])).squeeze(1)
    return candidates[j], found


ROOM_MIN_DISTANCE = 0.5
"""How far from a pair's positive a patch of its room must lie to be mined as its negative
(metres): the far end of the near negatives (:data:`rio3d.models.mining.NEAR_NEGATIVES`),
beyond a 0.6 m patch's half-width and any true match's reach."""


def hardest_in_room(anchors: torch.Tensor, candidates: torch.Tensor,
                    anchor_scan: np.ndarray, anchor_pos: np.ndarray,
                    candidate_scan: np.ndarray, candidate_pos: np.ndarray,
                    min_distance: float = ROOM_MIN_DISTANCE,
                    beyond: torch.Tensor | None = None
                    ) -> tuple[torch.Tensor, torch.Tensor]:
    """For each anchor feature ``(B, D)`` whose positive lies at ``anchor_pos[b]`` in the
    scan ``anchor_scan[b]``, the candidate feature ``(M, D)`` nearest to it (squared L2)
    among the candidates of that same scan that lie over ``min_distance`` from the positive:
    the look-alike elsewhere in the room that re-localization could match instead. With
    ``beyond`` ``(B,)`` (the anchor's squared distance to its positive), only candidates
    farther than that count (semi-hard: a surface the network cannot yet tell from the
    positive at all, often one of the same shape, is left out).

    Returns the chosen features ``(B, D)`` (differentiable through ``candidates``) and, per
    anchor, whether it had a candidate at all (where not, its row must not be used).
    """
    d = torch.cdist(anchors.detach(), candidates.detach()).pow(2)
    a_scan, c_scan = np.asarray(anchor_scan), np.asarray(candidate_scan)
    gap = np.linalg.norm(np.asarray(anchor_pos, np.float64)[:, None, :]
                         - np.asarray(candidate_pos, np.float64)[None, :, :], axis=2)
    allowed = torch.from_numpy((a_scan[:, None] == c_scan[None, :]) & (gap > min_distance)
                               ).to(d.device)
    if beyond is not None:
        allowed &= d > beyond.detach()[:, None]
    return _nearest_allowed(anchors, candidates, allowed, d)


class RoomCandidates(NamedTuple):
    """What :meth:`TripletSampler.room_batch` gives beside its triplets: the pool patches
    ``(G * P, S, R, R, R)`` with their scans and places, and per triplet the positive's scan
    and place and the near negative's place (inf without near negatives)."""

    patches: torch.Tensor
    pool_scan: np.ndarray
    pool_pos: np.ndarray
    pair_scan: np.ndarray
    positive_pos: np.ndarray
    near_pos: np.ndarray


class TripletSampler:
    """Batches of (anchor, positive, negative) patches ``(B, S, R, R, R)`` of the given patch
    kinds from a :class:`PatchSet`; negatives come from other scenes whenever the pool has
    some, and a ``near_share`` of them are the pairs' own near negatives.

    With ``room_groups`` > 0 (:meth:`room_batch`), a batch's pairs come from that many
    rescans (drawn by their number of pairs), an equal number from each, beside
    ``room_pool`` patches of each of those rescans' room pools."""

    def __init__(self, data: PatchSet, indices: np.ndarray, rng: np.random.Generator,
                 kinds: list[str], near_share: float = 0.0, room_groups: int = 0,
                 room_pool: int = 0, pair_turns: str = "any") -> None:
        check_choice("TripletSampler", "pair_turns", pair_turns, PAIR_TURNS)
        if pair_turns == "quarter" and data.positive_turn is None:
            raise RioError("the training patches hold no turns of their pairs (made by an "
                           "older rio3d); use --pair-turns any")
        self.pair_turns = pair_turns
        self.data = data
        self.idx = indices
        self.rng = rng
        self.kinds = kinds
        self.near_share = near_share
        self.room_groups = room_groups
        self.room_pool = room_pool
        if near_share > 0 and any(k not in data.near for k in kinds):
            raise RioError("the training patches hold no near negatives (they were mined "
                           "without them); use --near-share 0")
        self.scans: list[tuple[np.ndarray, np.ndarray]] = []  # (pairs, pool rows) per scan
        if room_groups > 0:
            if (data.pair_scan is None or data.room_scan is None
                    or any(k not in data.room for k in kinds)):
                raise RioError("the training patches hold no room pool or no places (a "
                               "static set, or one made with room_per_scan 0, or by an "
                               "older rio3d); use --room-share 0")
            scan_of = data.pair_scan[indices]
            for sc in np.unique(scan_of):
                rows = np.flatnonzero(data.room_scan == sc)
                if len(rows):
                    self.scans.append((indices[scan_of == sc], rows))
            if not self.scans:
                raise RioError("no training pair has a room pool of its rescan; use "
                               "--room-share 0")
        self.by_scene: dict[int, np.ndarray] = {}
        for s in np.unique(data.negative_scene):
            self.by_scene[int(s)] = np.flatnonzero(data.negative_scene != s)

    def batch(self, n: int, augment: bool = True
              ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``n`` triplets (anchor, positive, negative)."""
        return self.batch_with_scenes(n, augment)[:3]

    def batch_with_scenes(self, n: int, augment: bool = True
                          ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor,
                                     tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """``n`` triplets and, per triplet, the anchor's scene, the negative's scene (the
        anchor's for a near negative) and whether the negative is a near one."""
        return self._triplets(self.rng.choice(self.idx, size=n), augment)

    def room_batch(self, n: int, augment: bool = True) -> tuple:
        """``n`` triplets from ``room_groups`` rescans, as :meth:`batch_with_scenes` gives
        them, then their :class:`RoomCandidates` (``room_pool`` pool patches of each of
        those rescans)."""
        d = self.data
        sizes = np.array([len(p) for p, _ in self.scans], np.float64)
        g = min(self.room_groups, len(self.scans))
        groups = self.rng.choice(len(self.scans), size=g, replace=False, p=sizes / sizes.sum())
        per = [n // g + (1 if q < n % g else 0) for q in range(g)]
        i = np.concatenate([self.rng.choice(self.scans[s][0], size=c)
                            for s, c in zip(groups, per, strict=True)])
        rows = np.concatenate([self.rng.choice(self.scans[s][1], size=self.room_pool)
                               for s in groups])
        ta, tp, tn, scenes = self._triplets(i, augment)
        tr = self._stack(d.room, rows)
        if augment:
            tr = quarter_turns(tr, torch.from_numpy(self.rng.integers(0, 4, len(rows))))
        near_pos = d.near_pos[i] if d.near_pos is not None else np.full((n, 3), np.inf)
        room = RoomCandidates(tr, d.room_scan[rows], d.room_pos[rows], d.pair_scan[i],
                              d.positive_pos[i], near_pos)
        return ta, tp, tn, scenes, room

    def _stack(self, part: dict, rows: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.stack([dequantize(part[k][rows]) for k in self.kinds],
                                         axis=1))

    def _triplets(self, i: np.ndarray, augment: bool) -> tuple:
        d = self.data
        n = len(i)
        neg = np.empty(n, np.int64)
        for b, a in enumerate(i):
            pool = self.by_scene.get(int(d.anchor_scene[a]))
            if pool is None or len(pool) == 0:
                pool = np.arange(len(d.negative_scene))
            neg[b] = pool[self.rng.integers(len(pool))]
        stack = self._stack
        ta, tp, tn = stack(d.anchor, i), stack(d.positive, i), stack(d.negatives, neg)
        near = np.zeros(n, bool)
        if self.near_share > 0:
            near = self.rng.random(n) < self.near_share
            if near.any():
                tn[torch.from_numpy(near)] = stack(d.near, i[near])
        scene_a = d.anchor_scene[i]
        scenes = (scene_a, np.where(near, scene_a, d.negative_scene[neg]), near)
        aligned = self.pair_turns == "quarter"
        if aligned:  # the positive (and the near negative, of its scan) within 45 degrees
            q = torch.from_numpy(aligning_quarters(d.positive_turn[i]))
            tp = quarter_turns(tp, q)
            if near.any():
                sel = torch.from_numpy(near)
                tn[sel] = quarter_turns(tn[sel], q[sel])
        if augment:
            ks = [torch.from_numpy(self.rng.integers(0, 4, n)) for _ in range(3)]
            if aligned:  # one turn for the pair (and its near negative)
                ks[1] = ks[0]
                ks[2] = torch.where(torch.from_numpy(near), ks[0], ks[2])
            ta, tp, tn = (quarter_turns(t, k) for t, k in zip((ta, tp, tn), ks, strict=True))
        return ta, tp, tn, scenes


def _mine(fa: torch.Tensor, fp: torch.Tensor, fn: torch.Tensor,
          scenes: tuple[np.ndarray, np.ndarray, np.ndarray], share: float,
          rng: np.random.Generator) -> torch.Tensor:
    """The batch's negative features with a ``share`` of those that are not near negatives
    replaced by the batch's hardest negative of another scene (:func:`hardest_negatives`
    over the batch's anchors, positives and negatives)."""
    scene_a, scene_n, near = scenes
    pick = (rng.random(len(fa)) < share) & ~near
    if not pick.any():
        return fn
    cand = torch.cat([fa, fp, fn])
    cand_scene = np.concatenate([scene_a, scene_a, scene_n])
    hard, found = hardest_negatives(fa, cand, scene_a, cand_scene)
    use = torch.from_numpy(pick).to(fa.device) & found
    return torch.where(use[:, None], hard, fn)


def _mine_room(fa: torch.Tensor, fp: torch.Tensor, fn: torch.Tensor, fr: torch.Tensor,
               scenes: tuple[np.ndarray, np.ndarray, np.ndarray], room: RoomCandidates,
               share: float, rng: np.random.Generator, semi_hard: bool = False
               ) -> tuple[torch.Tensor, np.ndarray]:
    """The batch's negative features with a ``share`` of those that are not near negatives
    replaced by the hardest look-alike of the positive's room (:func:`hardest_in_room` over
    the room pool's features ``fr``, the batch's positives and its near negatives; with
    ``semi_hard``, the hardest of those farther than the positive), and which rows were
    replaced (spared by the mining of other scenes)."""
    _, _, near = scenes
    _, r_scan, r_pos, p_scan, p_pos, n_pos = room
    pick = (rng.random(len(fa)) < share) & ~near
    if not pick.any():
        return fn, pick
    cand = torch.cat([fr, fp, fn[torch.from_numpy(near).to(fn.device)]])
    cand_scan = np.concatenate([r_scan, p_scan, p_scan[near]])
    cand_pos = np.concatenate([r_pos, p_pos, n_pos[near]])
    beyond = (fa - fp).pow(2).sum(1) if semi_hard else None
    hard, found = hardest_in_room(fa, cand, p_scan, p_pos, cand_scan, cand_pos, beyond=beyond)
    use = pick & found.cpu().numpy()
    out = torch.where(torch.from_numpy(use)[:, None].to(fa.device), hard, fn)
    return out, use


def _cpu_state(net: torch.nn.Module) -> dict:
    """The network's weights as CPU tensors (a checkpoint that loads on any machine)."""
    return {k: v.detach().cpu() for k, v in net.state_dict().items()}


def _save(path: Path, obj: dict) -> None:
    with atomic_open(path, "wb") as f:
        torch.save(obj, f)


def train(cfg: TrainConfig, progress: bool = True, data: PatchSet | None = None) -> Path:
    """Run (or resume) a training; returns the final model file ``out/model.pt``."""
    from tqdm import tqdm

    from rio3d.dataset.root import Dataset
    torch.set_num_threads(cfg.threads)
    if cfg.stage not in ("static", "dynamic"):
        raise RioError(f"--stage must be static or dynamic, not {cfg.stage!r}")
    if not 0.0 <= cfg.near_share <= 1.0:
        raise RioError(f"--near-share must lie from 0 to 1, not {cfg.near_share}")
    if not 0.0 <= cfg.mined_share <= 1.0:
        raise RioError(f"--mined-share must lie from 0 to 1, not {cfg.mined_share}")
    if not 0.0 <= cfg.room_share <= 1.0:
        raise RioError(f"--room-share must lie from 0 to 1, not {cfg.room_share}")
    check_choice("training", "pair_turns", cfg.pair_turns, PAIR_TURNS)
    if cfg.room_share > 0 and (cfg.room_groups < 1 or cfg.room_pool < 1):
        raise RioError("room mining needs room_groups and room_pool of 1 or more")
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    net_cfg = NetConfig.for_method(cfg.model, cfg.paper_width)
    kinds = [kind_name(s, net_cfg.resolution) for s in net_cfg.scales]
    dev = resolve_device(cfg.device)
    torch.manual_seed(cfg.seed)
    net = build_network(net_cfg).to(dev)
    if cfg.init is not None:
        init_net, init_cfg, _ = load_checkpoint(cfg.init)
        if init_cfg != net_cfg:
            raise RioError(f"{cfg.init}: a {init_cfg.kind} network of other shape; cannot "
                           f"initialise a {cfg.model} network from it")
        net.load_state_dict(init_net.state_dict())
    if cfg.stage == "dynamic" and not cfg.train_encoders:
        net.freeze_encoders(True)
    params = [p for p in net.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=cfg.lr)
    history: list[dict] = []
    start = 0
    ds = Dataset(cfg.root) if data is None else None
    stamp = run_stamp(cfg, None if ds is None else cache_key(ds, "train", cfg.stage, cfg.pairs))
    last = out / "last.pt"
    if last.is_file():
        ck = load_state(last)
        have = ck.get("identity") or {}
        if have != stamp:
            diff = sorted(k for k in set(have) | set(stamp) if have.get(k) != stamp.get(k))
            raise RioError(f"{out} holds a training run made with other {', '.join(diff)}; "
                           "pass --fresh to discard it and start afresh, or use another --out")
        net.load_state_dict(ck["state_dict"])
        opt.load_state_dict(ck["optimizer"])
        history = ck["history"]
        start = ck["epoch"] + 1
    if data is None:
        data = build_patch_set(ds, cfg.stage, cfg.pairs, cache_dir=cfg.cache or out / "cache",
                               progress=progress, workers=cfg.workers)
    missing = [k for k in kinds if k not in data.anchor]
    if missing:
        raise RioError(f"the training patches hold no {', '.join(missing)} patches "
                       f"(kinds: {', '.join(data.anchor)})")
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 1]))
    order = rng.permutation(len(data))
    n_val = max(1, int(len(data) * cfg.validation_share)) if len(data) > 10 else 0
    val_idx, train_idx = order[:n_val], order[n_val:]
    val_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 2]))
    val_batches = [TripletSampler(data, val_idx, val_rng, kinds, cfg.near_share,
                                  pair_turns=cfg.pair_turns).batch(cfg.batch_size, False)
                   for _ in range(4)] if n_val else []
    room_on = cfg.room_share > 0
    for epoch in range(start, cfg.epochs):
        # resumable: the sampling of an epoch depends on (seed, epoch) only
        sampler = TripletSampler(data, train_idx,
                                 np.random.default_rng(np.random.SeedSequence([cfg.seed, 3,
                                                                               epoch])), kinds,
                                 cfg.near_share, cfg.room_groups if room_on else 0,
                                 cfg.room_pool if room_on else 0, cfg.pair_turns)
        mine_rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 4, epoch]))
        torch.manual_seed(cfg.seed * 1000 + epoch)
        net.train()
        losses = []
        bar = tqdm(range(cfg.steps_per_epoch), desc=f"epoch {epoch + 1}/{cfg.epochs}",
                   unit="step", disable=not progress, leave=False)
        for _ in bar:
            if room_on:
                *batch, scenes, room = sampler.room_batch(cfg.batch_size)
            else:
                *batch, scenes = sampler.batch_with_scenes(cfg.batch_size)
            a, p, n = (t.to(dev) for t in batch)
            fa, fp, fn = _forward(net, a), _forward(net, p), _forward(net, n)
            if room_on:
                fn, taken = _mine_room(fa, fp, fn, _forward(net, room.patches.to(dev)), scenes,
                                       room, cfg.room_share, mine_rng, cfg.room_semi_hard)
                # the rows taken by the room are spared by the mining of other scenes
                # (and are of the anchor's own scene, as its candidates)
                scenes = (scenes[0], np.where(taken, scenes[0], scenes[1]), scenes[2] | taken)
            if cfg.mined_share > 0:
                fn = _mine(fa, fp, fn, scenes, cfg.mined_share, mine_rng)
            loss = triplet_loss(fa, fp, fn, cfg.margin)
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
            bar.set_postfix(loss=f"{np.mean(losses[-20:]):.3f}")
        net.eval()
        with torch.no_grad():
            val = [float(triplet_loss(_forward(net, a.to(dev)), _forward(net, p.to(dev)),
                                      _forward(net, n.to(dev)), cfg.margin))
                   for a, p, n in val_batches]
        history.append({"epoch": epoch + 1, "loss": float(np.mean(losses)),
                        "validation_loss": float(np.mean(val)) if val else None})
        state = {"config": config_to_dict(net_cfg), "state_dict": _cpu_state(net),
                 "optimizer": opt.state_dict(), "epoch": epoch, "history": history,
                 "identity": stamp}
        _save(out / f"epoch-{epoch + 1:03d}.pt", state)
        _save(last, state)
        write_json_atomic(out / "loss.json", history)
        plot_loss(history, out / "loss.png", f"{cfg.model} ({cfg.stage})")
        if progress:
            print(f"epoch {epoch + 1}: loss {history[-1]['loss']:.4f}, validation "
                  f"{history[-1]['validation_loss']}")
    model = out / "model.pt"
    _save(model, {"config": config_to_dict(net_cfg), "state_dict": _cpu_state(net),
                  "meta": {"model": cfg.model, "stage": cfg.stage, "epochs": cfg.epochs,
                           "pairs": len(data), "history": history,
                           "dataset": str(cfg.root), "lattice": cfg.pairs.lattice,
                           "pair_keypoints": cfg.pairs.dynamic_keypoints,
                           "anchor_context": cfg.pairs.anchor_context,
                           "train_encoders": cfg.train_encoders,
                           "near_share": cfg.near_share, "mined_share": cfg.mined_share,
                           "room_share": cfg.room_share,
                           "room_semi_hard": cfg.room_semi_hard,
                           "pair_turns": cfg.pair_turns}})
    return model


def plot_loss(history: list[dict], path: Path, title: str) -> None:
    """The loss curve (training and validation) as a PNG."""
    from rio3d.render.plots import new_figure, save_figure

    fig, ax = new_figure(5, 3.2)
    ep = [h["epoch"] for h in history]
    ax.plot(ep, [h["loss"] for h in history], "o-", label="training")
    if any(h["validation_loss"] is not None for h in history):
        ax.plot(ep, [h["validation_loss"] for h in history], "s--", label="validation")
    ax.set_xlabel("epoch")
    ax.set_ylabel("triplet loss")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    save_figure(fig, path)


def install_model(model: Path, cfg: TrainConfig) -> Path:
    """Install a trained model as its method's weights in the user cache
    (``$RIO3D_CACHE/models/<method>.pt``), where the methods look before the shipped weights
    (:mod:`rio3d.descriptors.weights`); the package itself is never written."""
    from rio3d.utils.cache import installed_model_path
    from rio3d.utils.io import write_bytes_atomic

    name = cfg.model
    if cfg.model == "rio" and cfg.stage == "static":
        name = "rio-static"
    dest = installed_model_path(name)
    dest.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(dest, Path(model).read_bytes())
    return dest
