"""Seconds and counts per named stage of a run."""

from __future__ import annotations

import time
from collections import defaultdict


class Timer:
    """Seconds spent per named stage."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.counts: dict[str, int] = defaultdict(int)

    def add(self, stage: str, seconds: float, n: int = 0) -> None:
        self.seconds[stage] += seconds
        self.counts[stage] += n

    class _Ctx:
        def __init__(self, timer: Timer, stage: str) -> None:
            self.timer, self.stage = timer, stage

        def __enter__(self):
            self.t = time.perf_counter()
            return self

        def __exit__(self, *exc):
            self.timer.add(self.stage, time.perf_counter() - self.t)

    def __call__(self, stage: str) -> Timer._Ctx:
        return Timer._Ctx(self, stage)
