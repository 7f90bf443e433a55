"""The learning-curve PNG of a training run, drawn from its CSV log."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from grdf.figures import save_png


def read_log(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a training log (empty cells are NaN)."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return {}
    return {k: np.array([float(r[k]) if r[k] not in ("", None) else np.nan for r in rows])
            for k in rows[0]}


def plot_learning_curve(log_path: str | Path, png_path: str | Path, title: str) -> Path:
    """Mean episode reward (training and held-out evaluation) and the evaluation's
    collision rate and mean speed against env steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = read_log(log_path)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), dpi=100, sharex=True)
    if log:
        t = log["timesteps"]
        top.plot(t, log["ep_rew_mean"], label="training episodes (last 100)")
        ev = ~np.isnan(log["eval_mean_reward"])
        top.plot(t[ev], log["eval_mean_reward"][ev], "o-", label="held-out seeds")
        bottom.plot(t[ev], log["eval_collision_rate"][ev], "o-", color="C3",
                    label="collision rate (held-out)")
        speed = bottom.twinx()
        speed.plot(t[ev], log["eval_mean_speed"][ev], "s--", color="C2",
                   label="mean speed (held-out)")
        speed.set_ylabel("mean speed [m/s]")
        speed.legend(loc="upper right")
    top.set_ylabel("mean episode reward")
    top.set_title(title)
    top.legend(loc="best")
    bottom.set_ylabel("collision rate")
    bottom.set_ylim(-0.05, 1.05)
    bottom.set_xlabel("env steps")
    bottom.legend(loc="upper left")
    fig.tight_layout()
    out = save_png(fig, png_path)
    plt.close(fig)
    return out
