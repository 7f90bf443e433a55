"""An episode's trajectories as a table: one row per vehicle and step, as SUMO's FCD output.

:func:`trajectory_table` turns a recorded :class:`~grdf.sim.episode.EpisodeLog` into columns
(every active vehicle at every recorded step, in step order, then slot order) and
:func:`write_trajectories` writes them as CSV, so an episode can be plotted or analysed
with any tool (``pandas.read_csv``, a spreadsheet, SUMO's FCD scripts after renaming).

Columns (units in the names): ``time_s``; ``id`` (the vehicle's id, unique in the episode;
slots are reused, ids are not); ``role`` (``cav`` or ``hdv``); ``member`` (the CAV's platoon
index, 0 = the leader; -1 for HDVs); ``style`` (the HDV's driver style name, empty for
CAVs); ``x_m``, ``y_m`` (rear-axle centre, road frame: x along the road, y = lane index x
lane width); ``heading_rad``; ``speed_mps``; ``accel_mps2``; ``lane``, ``target_lane``;
``crashed`` (0/1); ``length_m``; for the CAVs of a reorganising method (GRDF, GRDF-GT,
RRL, the game splits), ``configuration`` and ``phase``: the configuration the method had asked
for by then (``(0)(1,2)``) and the lower layer's phase (hold, split, merge), from the log's
``extra`` (:func:`grdf.sim.episode.decided_at`, stored by
:func:`grdf.viz.episode.keep_configurations`), empty otherwise.  Floats are written in Python's shortest round-trip form,
so reading the file back gives the recorded numbers bit for bit.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from grdf.errors import ConfigError
from grdf.run_files import replacing
from grdf.sim.episode import EpisodeLog, decided_at
from grdf.sim.state import CAV

__all__ = ["COLUMNS", "trajectory_table", "write_trajectories"]

COLUMNS = ("time_s", "id", "role", "member", "style", "x_m", "y_m", "heading_rad", "speed_mps",
           "accel_mps2", "lane", "target_lane", "crashed", "length_m", "configuration", "phase")
_RECORDED = {"id": "vid", "x_m": "x", "y_m": "y", "heading_rad": "heading", "speed_mps": "speed",
             "accel_mps2": "accel", "lane": "lane", "target_lane": "target_lane",
             "crashed": "crashed", "length_m": "length"}


def trajectory_table(log: EpisodeLog, style_names: Sequence[str]) -> dict[str, np.ndarray]:
    """The columns of :data:`COLUMNS` (module docstring), one entry per active vehicle and
    recorded step; ``style_names``: the names of the traffic's driver styles, by index."""
    if not log.arrays:
        raise ConfigError("log", "not recorded", "an episode run with record=True")
    a = log.arrays
    step, slot = np.nonzero(a["active"])  # step-major: rows in time order, then slot order
    member_of = np.full(a["active"].shape[1], -1, dtype=np.int64)
    member_of[log.platoon] = np.arange(log.platoon.size)
    is_cav = a["kind"][step, slot] == CAV
    names = np.array([*style_names, ""], dtype=object)  # index -1 (CAVs): ""
    table: dict[str, np.ndarray] = {
        "time_s": log.time[step],
        "role": np.where(is_cav, "cav", "hdv"),
        "member": np.where(is_cav, member_of[slot], -1),
        "style": np.where(is_cav, "", names[a["style"][step, slot]]),
    }
    for column, recorded in _RECORDED.items():
        table[column] = a[recorded][step, slot]
    table["crashed"] = table["crashed"].astype(np.int64)
    names, phases = decided_at(log, table["time_s"])
    table["configuration"] = np.where(is_cav, names, "")
    table["phase"] = np.where(is_cav, phases, "")
    return {c: table[c] for c in COLUMNS}


def write_trajectories(path: str | Path, log: EpisodeLog, style_names: Sequence[str]) -> Path:
    """Write :func:`trajectory_table` as CSV with a header row; returns the path."""
    table = trajectory_table(log, style_names)
    columns = [table[c].tolist() for c in COLUMNS]  # Python scalars: repr round-trips floats
    out = Path(path)
    with replacing(out) as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        writer.writerows(zip(*columns))
    return out
