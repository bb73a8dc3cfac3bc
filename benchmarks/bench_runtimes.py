"""The learned networks under other CPU runtimes: PyTorch eager (what rio3d runs), the same
model under ``torch.compile``, and ONNX Runtime (when installed), on random TSDF patches.

    python benchmarks/bench_runtimes.py [--methods rio,3dmatch] [--batch 64] [--threads 1,2]
        [--repeats 5]

Prints, per method and thread count, the network's keypoints a second in each runtime
(patch sampling excluded: the same for all), the largest difference of its outputs from
eager's, and the seconds ``torch.compile`` took to compile (paid once per process and
input shape). ONNX Runtime is not a dependency of rio3d: ``pip install onnxruntime onnx`` to
measure it; without it its column is skipped.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from rio3d.descriptors.learned import LearnedDescriptor


def _inputs(d: LearnedDescriptor, batch: int) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(0)
    r = d.config.resolution
    n = len(d.config.scales) if hasattr(d.net, "encoders") else 1
    return tuple(torch.rand(batch, r, r, r, generator=g) * 2 - 1 for _ in range(n))


def _rate(fn, batch: int, repeats: int) -> tuple[float, np.ndarray]:
    out = fn()  # warm up
    t = time.perf_counter()
    for _ in range(repeats):
        out = fn()
    return batch * repeats / (time.perf_counter() - t), np.asarray(out)


def _onnx_session(net: torch.nn.Module, xs: tuple[torch.Tensor, ...], threads: int, path: str):
    import onnxruntime as ort

    names = [f"x{i}" for i in range(len(xs))]
    contiguous = torch.Tensor.contiguous
    # the exporter has no channels-last layouts; export the plain graph (the same maths)
    torch.Tensor.contiguous = lambda self, memory_format=None: contiguous(self)
    try:
        torch.onnx.export(net, xs, path, input_names=names, output_names=["y"],
                          dynamic_axes={**{n: {0: "b"} for n in names}, "y": {0: "b"}},
                          dynamo=False, opset_version=17)
    finally:
        torch.Tensor.contiguous = contiguous
    so = ort.SessionOptions()
    so.intra_op_num_threads, so.inter_op_num_threads = threads, 1
    sess = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
    feed = {n: x.numpy() for n, x in zip(names, xs, strict=True)}
    return lambda: sess.run(None, feed)[0]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--methods", default="rio,3dmatch", help="learned methods (default rio,3dmatch)")
    p.add_argument("--batch", type=int, default=64, help="patches per call (default 64)")
    p.add_argument("--threads", default="1,2", help="thread counts (default 1,2)")
    p.add_argument("--repeats", type=int, default=5, help="timed calls per row (default 5)")
    p.add_argument("--no-compile", action="store_true", help="skip torch.compile")
    args = p.parse_args()
    try:
        import onnxruntime  # noqa: F401
        have_ort = True
    except ImportError:
        have_ort = False
    print("| method | threads | eager kp/s | torch.compile kp/s (compile s) | max diff | "
          "ONNX Runtime kp/s | max diff |")
    print("|---|---|---|---|---|---|---|")
    for method in args.methods.split(","):
        d = LearnedDescriptor.load(method)
        net = d.net.eval()
        xs = _inputs(d, args.batch)
        for th in (int(t) for t in args.threads.split(",")):
            torch.set_num_threads(th)
            with torch.inference_mode():
                eager, y = _rate(lambda net=net, xs=xs: net(*xs), args.batch, args.repeats)
                comp = "skipped"
                if not args.no_compile:
                    torch._dynamo.reset()
                    t = time.perf_counter()
                    c = torch.compile(net)
                    c(*xs)
                    secs = time.perf_counter() - t
                    rate, yc = _rate(lambda c=c, xs=xs: c(*xs), args.batch, args.repeats)
                    comp = f"{rate:,.0f} ({secs:.0f} s) | {np.abs(yc - y).max():.1e}"
            ort_cell = "not installed | -"
            if have_ort:
                fn = _onnx_session(net, xs, th, f"/tmp/rio3d-bench-{method}.onnx")
                rate, yo = _rate(fn, args.batch, args.repeats)
                ort_cell = f"{rate:,.0f} | {np.abs(yo - y).max():.1e}"
            if comp == "skipped":
                comp = "skipped | -"
            print(f"| {method} | {th} | {eager:,.0f} | {comp} | {ort_cell} |", flush=True)


if __name__ == "__main__":
    main()
