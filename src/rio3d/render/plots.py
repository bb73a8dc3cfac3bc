"""Plots (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

from rio3d.utils.io import atomic_open


def new_figure(width: float = 5.0, height: float = 3.5):
    """A figure and axes on the non-interactive backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(width, height), dpi=100)


def save_figure(fig, path: str | Path) -> None:
    """Write a figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png")
    plt.close(fig)
