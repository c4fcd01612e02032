"""Figure plumbing shared by every plot: matplotlib on the file-only Agg backend, atomic PNG writes."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

DPI = 200  # print quality


def pyplot():
    """matplotlib's pyplot on the file-only Agg backend (no display needed)."""
    import matplotlib  # noqa: PLC0415  (matplotlib, only where a figure is drawn; its backend first)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415  (matplotlib, only where a figure is drawn; its backend first)

    return plt


def save_figure(fig, path: Path) -> None:
    """Write a figure as PNG atomically (a temporary file renamed into place)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    fig.savefig(tmp, dpi=DPI)
    os.replace(tmp, path)


def finish(plt, fig, path: Path) -> None:
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
