"""Writing matplotlib figures as PNG files: one helper for every picture grdf draws."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Concatenate, Literal, ParamSpec

from grdf.run_files import replacing

if TYPE_CHECKING:  # the figure functions import matplotlib themselves
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plain_values", "png_writer", "save_png"]

MIN_SPAN = 0.02  # [-] a value axis spans at least 2 % of its values' size (at least 0.1)

P = ParamSpec("P")


def save_png(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG at ``path`` (creating its directory; in one step,
    :func:`grdf.run_files.replacing`); return the path."""
    out = Path(path)
    with replacing(out) as tmp:
        fig.savefig(tmp, format="png")
    return out


def plain_values(ax: Axes, axis: Literal["x", "y"] = "y") -> None:
    """Label a value axis with the values themselves and keep it from magnifying rounding.

    Values that agree to many digits (every method at 24.19 m/s) would otherwise get
    matplotlib's offset labels ("1e-5 + 2.4191e1") over a range of 1e-5; here the axis
    spans at least ``MIN_SPAN`` of the values' size, and at least 0.1, around them, and its
    labels never take an offset.  Call it after plotting."""
    ax.ticklabel_format(axis=axis, useOffset=False, style="plain")
    get, set_ = (ax.get_ylim, ax.set_ylim) if axis == "y" else (ax.get_xlim, ax.set_xlim)
    low, high = get()
    half = 0.5 * max(MIN_SPAN * max(abs(low), abs(high)), 0.1)
    if high - low < 2.0 * half:
        centre = 0.5 * (low + high)
        set_(centre - half, centre + half)


def png_writer(make_figure: Callable[P, Figure]) -> Callable[Concatenate[str | Path, P], Path]:
    """``write(path, *args, **kwargs)``: save ``make_figure(*args, **kwargs)`` as a PNG at
    ``path`` and return the path (the figure function stays the one place of its options)."""

    def write(path: str | Path, /, *args: P.args, **kwargs: P.kwargs) -> Path:
        return save_png(make_figure(*args, **kwargs), path)

    write.__doc__ = f"Write :func:`{make_figure.__name__}` of the other arguments as a PNG at path."
    write.__module__ = make_figure.__module__
    return write
