"""Three small ops of dense evaluation against what they replaced, on blocks of a room's
size, with a check that both give the same values to the bit.

    python benchmarks/bench_dense_ops.py [--repeats 10]

- ``pair_maxima`` (``rio3d.models.networks``): the front's stride-1 pooling as three
  shifted maxima, against ``F.max_pool3d(x, 2, stride=1, dilation=d)``, on a batch of four
  tiles' activations at both front steps.
- ``pair_average`` (``rio3d.volumes.patches``), as ``PatchSampler.crop_volume`` calls it:
  a fine volume padded by one voxel on the fly and averaged over voxel pairs along the
  three axes a few planes at a time, against what the sampler did before: the volume
  padded by a whole patch, then three whole-volume passes (each into a new array).
- ``FrontMap.fronts`` (``rio3d.descriptors.dense``): 256 fronts gathered in one take from a
  ring of two slabs, against one strided copy per front from a buffer whose slabs lie in
  order (the old code shifted the second slab to the first half for every new slab: one
  copy of half the buffer, not counted here).

Prints a Markdown table: the op, the old and new seconds a call (the median and the least
of the repeats, after one call to warm up), and whether the outputs are equal. Each call's
output is dropped before the next, so that its memory can serve it, as in the pipeline;
where the system hands back fresh pages instead, their first writes can cost more than
the op (the averaged volumes are tens to hundreds of MB).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch
import torch.nn.functional as F

from rio3d.descriptors.dense import TILE, FrontMap
from rio3d.descriptors.learned import LearnedDescriptor
from rio3d.models.networks import pair_maxima
from rio3d.volumes.patches import pair_average


def _median_seconds(fn, repeats: int):
    out = fn()
    times = []
    for _ in range(repeats):
        out = None  # (its memory free for the next call, as in the pipeline)
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return (statistics.median(times), min(times)), out


def _whole_passes(v: torch.Tensor) -> torch.Tensor:
    for axis in range(3):
        n = v.shape[axis] - 1
        out = torch.empty(v.narrow(axis, 0, n).shape, dtype=v.dtype)
        v = torch.add(v.narrow(axis, 0, n), v.narrow(axis, 1, n), out=out).mul_(0.5)
    return v.contiguous()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=10, help="timed calls per op")
    args = ap.parse_args()
    g = torch.Generator().manual_seed(0)
    rows = []
    with torch.inference_mode():
        for step in (1, 2):
            d = 2 // step
            side = TILE + d  # the pooling's input for a tile of TILE cells
            x = (torch.rand(4, 8, side, side, side, generator=g)).contiguous(
                memory_format=torch.channels_last_3d)
            old_s, old = _median_seconds(lambda x=x, d=d: F.max_pool3d(x, 2, stride=1,
                                                                       dilation=d),
                                         args.repeats)
            new_s, new = _median_seconds(lambda x=x, d=d: pair_maxima(x, d), args.repeats)
            rows.append((f"front pooling, step {step}, 4 x 8 x {side}^3", old_s, new_s,
                         torch.equal(old, new)))
    vol = torch.rand(304, 320, 176, generator=g) * 2 - 1
    pad = 34  # a 0.6 m patch's padding (its 32 voxels and 2)

    def before_average() -> torch.Tensor:
        padded = F.pad(vol[None, None], [pad] * 6, value=1.0)[0, 0].contiguous()
        return _whole_passes(padded)

    old_s, old = _median_seconds(before_average, args.repeats)
    new_s, new = _median_seconds(lambda: pair_average(vol.numpy(), (1, 1, 1), pad=1),
                                 args.repeats)
    laid = np.ones(tuple(old.shape), np.float32)  # the stored box in the padded frame
    o = pad - 1
    laid[o:o + new.shape[0], o:o + new.shape[1], o:o + new.shape[2]] = new
    rows.append(("the 0.6 m scale's averaged volume of 304 x 320 x 176 (padded by a patch,"
                 " then averaged; after: crop_volume's)", old_s, new_s,
                 bool(np.array_equal(old.numpy(), laid))))
    enc = LearnedDescriptor.load("rio").net.encoders[1]
    fmap = FrontMap(enc, torch.ones(8, 8, 8), 1, (0, 0, 0))
    rng = np.random.default_rng(0)
    buf = rng.random((2 * TILE, 4 * TILE, 4 * TILE, enc.front_channels), dtype=np.float32)
    cells = np.column_stack([rng.integers(TILE, 2 * TILE, 256),
                             rng.integers(0, 4 * TILE - fmap.extent, (256, 2))])
    flat = np.concatenate([buf[TILE:], buf[:TILE]])  # the old buffer: its slabs in order
    e, sp = fmap.extent, fmap.spacing

    def strided() -> np.ndarray:
        out = np.empty((len(cells), enc.front_side, enc.front_side, enc.front_side,
                        enc.front_channels), np.float32)
        for i, (a, b, c) in enumerate(cells - [TILE, 0, 0]):
            out[i] = flat[a:a + e:sp, b:b + e:sp, c:c + e:sp]
        return out

    old_s, old = _median_seconds(strided, args.repeats)
    new_s, new = _median_seconds(lambda: fmap.fronts(cells, buf, ring=True), args.repeats)
    rows.append(("256 fronts cut (1.2 m scale)", old_s,
                 new_s, bool(np.array_equal(np.moveaxis(old, -1, 1), new.numpy()))))
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads")
    print("| op | before, median (min) s | after, median (min) s | equal |")
    print("|---|---|---|---|")
    for name, a, b, same in rows:
        print(f"| {name} | {a[0]:.4f} ({a[1]:.4f}) | {b[0]:.4f} ({b[1]:.4f}) | {same} |")


if __name__ == "__main__":
    main()
