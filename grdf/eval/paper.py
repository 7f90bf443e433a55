"""The paper's reported values (100 random-traffic episodes each), for comparison.

Method names are grdf's; the paper's Case 1 compares SiPLC, SuPLC and GRDF, Case 2
RRL, GRDF and GRDF-GT.  Times are in seconds (SPEC, "Units and the clock").
"""

from __future__ import annotations

PAPER: dict[str, dict[str, dict[str, float]]] = {
    "cut-in": {
        "siplc": {"collision": 0.884, "avg_speed": 24.47, "min_ttc": 3.21, "avg_distance": 7.39},
        "suplc": {"collision": 0.965, "avg_speed": 24.08, "min_ttc": 3.39, "avg_distance": 9.57},
        "grdf": {"collision": 0.021, "avg_speed": 25.42, "min_ttc": 7.23, "avg_distance": 9.09},
    },
    "hard-brake": {
        "rrl": {"collision": 0.21, "avg_speed": 24.27, "min_ttc": 6.50, "avg_distance": 12.58,
                "formation_success": 0.80, "formation_time": 6.45},
        "grdf": {"collision": 0.01, "avg_speed": 26.08, "min_ttc": 4.13, "avg_distance": 10.19,
                 "formation_success": 0.88, "formation_time": 6.16},
        "grdf-gt": {"collision": 0.0, "avg_speed": 24.91, "min_ttc": 4.08, "avg_distance": 9.74,
                    "formation_success": 0.94, "formation_time": 4.56},
    },
}


def paper_value(scenario: str, method: str, metric: str) -> float | None:
    """The paper's value of a metric, or None where the paper has none."""
    return PAPER.get(scenario, {}).get(method, {}).get(metric)
