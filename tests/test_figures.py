"""grdf.figures: value axes that show the values, not matplotlib's offset of rounding."""

from __future__ import annotations

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from grdf.figures import plain_values


def _drawn(values: list[float], plain: bool) -> tuple[str, tuple[float, float], list[str]]:
    """(offset text, y limits, tick labels) of a line through ``values`` once drawn."""
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(range(len(values)), values)
    if plain:
        plain_values(ax)
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_yticklabels()]
    return ax.yaxis.get_offset_text().get_text(), ax.get_ylim(), labels


def test_values_equal_to_many_digits_get_plain_labels_and_a_readable_span() -> None:
    values = [24.19127, 24.19128, 24.191275]  # every method's average speed in one sweep
    offset, _, _ = _drawn(values, plain=False)
    assert offset != ""  # matplotlib alone: "1e-5 + 2.4191e1" above 1e-5 of range
    offset, (low, high), labels = _drawn(values, plain=True)
    assert offset == ""
    assert high - low == pytest.approx(0.02 * 24.19128, rel=1e-3)  # 2 % of the value
    assert low < 24.19127 and high > 24.19128
    assert any(label.startswith("24.") for label in labels)


def test_zero_values_span_at_least_a_tenth_and_wide_ranges_stay() -> None:
    _, (low, high), _ = _drawn([0.0, 0.0], plain=True)  # collision rate 0 everywhere
    assert high - low >= 0.1 and low < 0.0 < high
    _, (low, high), _ = _drawn([1e-9, 2e-9], plain=True)
    assert high - low == pytest.approx(0.1) and low < 1e-9 and high > 2e-9
    _, wide, _ = _drawn([1.0, 9.0], plain=False)
    assert _drawn([1.0, 9.0], plain=True)[1] == pytest.approx(wide)
