"""Error types raised on bad input."""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value is outside its allowed range.

    The message names the field and the allowed range, e.g.
    ``lanes_count=7 is outside the allowed range [2, 5]``.
    """

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}={value!r} is not allowed: {allowed}")


def check_range(
    field: str,
    value: float,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Raise :class:`ConfigError` unless ``low <= value <= high`` (bounds optional/open)."""
    ok = value == value  # rejects NaN
    if low is not None:
        ok = ok and (value > low if low_open else value >= low)
    if high is not None:
        ok = ok and (value < high if high_open else value <= high)
    if not ok:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        lb = "(" if (low_open or low is None) else "["
        hb = ")" if (high_open or high is None) else "]"
        raise ConfigError(field, value, f"allowed range {lb}{lo}, {hi}{hb}")
