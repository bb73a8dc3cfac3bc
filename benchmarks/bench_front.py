"""The dense front's convolutions: ``F.conv3d`` against :func:`front_conv3d` (oneDNN called
directly), on blocks of random TSDF values, alone and in a batch of four.

    python benchmarks/bench_front.py [--sides 30,50,70,90] [--repeats 3] [--method rio]

Prints, per front step (1: the 1.2 m scale's map of every phase, 2: the 0.6 m scale's) and
block side, the seconds of one front over one block and over a batch of four with each
kernel, and the largest difference between the two kernels' outputs. ``F.conv3d`` picks
its kernel by the input's size, so a block alone may take PyTorch's direct kernels where
a batch takes oneDNN's; ``front_conv3d`` takes oneDNN's for both.
"""

from __future__ import annotations

import argparse
import time
from unittest import mock

import torch

from rio3d.descriptors.learned import LearnedDescriptor
from rio3d.models import networks


def _seconds(fn, repeats: int) -> tuple[float, torch.Tensor]:
    out = fn()  # warm up
    t = time.perf_counter()
    for _ in range(repeats):
        out = fn()
    return (time.perf_counter() - t) / repeats, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sides", default="30,50,70,90", help="block sides in voxels")
    ap.add_argument("--repeats", type=int, default=3, help="timed calls per case")
    ap.add_argument("--method", default="rio", help="the learned method whose encoder runs")
    args = ap.parse_args()
    enc = LearnedDescriptor.load(args.method).net.encoders[-1]
    g = torch.Generator().manual_seed(0)

    def plain(x, w, b, stride=1, dilation=1):
        return torch.nn.functional.conv3d(x, w, b, stride=stride, dilation=dilation)

    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads")
    print("| step | side | F.conv3d, 1 block (s) | front_conv3d, 1 block (s) | "
          "F.conv3d, 4 blocks (s) | front_conv3d, 4 blocks (s) | max difference |")
    print("|---|---|---|---|---|---|---|")
    with torch.inference_mode():
        for step in (1, 2):
            for side in (int(s) for s in args.sides.split(",")):
                one = torch.rand(1, 1, side, side, side, generator=g) * 2 - 1
                four = torch.cat([one] * 4)
                row = []
                outs = []
                for x in (one, four):
                    for kernel in (plain, networks.front_conv3d):
                        with mock.patch.object(networks, "front_conv3d", kernel):
                            s, out = _seconds(lambda x=x, k=step: enc.front(x, k),
                                              args.repeats)
                        row.append(s)
                        outs.append(out)
                diff = max(float((outs[0] - outs[1]).abs().max()),
                           float((outs[2] - outs[3]).abs().max()))
                print(f"| {step} | {side} | " + " | ".join(f"{s:.4f}" for s in row)
                      + f" | {diff:.1e} |")


if __name__ == "__main__":
    main()
