"""Writing matplotlib figures as PNG files: one helper for every picture grdf draws."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Concatenate, ParamSpec

from grdf.run_files import replacing

if TYPE_CHECKING:  # the figure functions import matplotlib themselves
    from matplotlib.figure import Figure

__all__ = ["png_writer", "save_png"]

P = ParamSpec("P")


def save_png(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at ``path`` (creating its directory; in one step,
    :func:`grdf.run_files.replacing`); return the path."""
    out = Path(path)
    with replacing(out) as tmp:
        fig.savefig(tmp, format="png")
    return out


def png_writer(make_figure: Callable[P, Figure]) -> Callable[Concatenate[str | Path, P], Path]:
    """``write(path, *args, **kwargs)``: save ``make_figure(*args, **kwargs)`` as a PNG at
    ``path`` and return the path (the figure function stays the one place of its options)."""

    def write(path: str | Path, /, *args: P.args, **kwargs: P.kwargs) -> Path:
        return save_png(make_figure(*args, **kwargs), path)

    write.__doc__ = f"Write :func:`{make_figure.__name__}` of the other arguments as a PNG at path."
    write.__module__ = make_figure.__module__
    return write
