"""A training run's checkpoint: one file, written atomically, enough to resume bit for bit.

It holds the SB3 model as SB3 saves it (policy, optimiser, counters, the last
observation), the envs as replay records (:class:`grdf.rl.shards.EnvRecord`), the
random generators of Python, NumPy and torch, the ``VecNormalize`` statistics when the
run normalises, the number of log rows written and the wall time spent.  It is taken
between two PPO updates (before a rollout starts), where nothing else is in flight.
"""

from __future__ import annotations

import os
import pickle
import random
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from grdf.errors import InputError
from grdf.rl.shards import EnvRecord
from grdf.run_files import replacing

CHECKPOINT = "checkpoint.pkl"


class Checkpoint(NamedTuple):
    """Everything a resumed run needs (see the module doc)."""

    model_zip: bytes  # SB3's save() of the model
    envs: list[EnvRecord]  # per env, global order
    rng: dict[str, Any]  # {"python", "numpy", "torch"} generator states
    vec_normalize: dict[str, Any] | None  # obs_rms, ret_rms, returns
    log_rows: int  # [-] rows of the CSV log written up to here
    wall_s: float  # [s] training wall time up to here
    timesteps: int  # [-] env steps done


def rng_states() -> dict[str, Any]:
    """The global generators stable-baselines3 draws from (Python, NumPy, torch)."""
    import torch

    # SB3 shuffles minibatches with NumPy's legacy global generator, so that one it is.
    return {"python": random.getstate(), "numpy": np.random.get_state(),  # noqa: NPY002
            "torch": torch.get_rng_state()}


def restore_rng_states(states: dict[str, Any]) -> None:
    """Put the global generators back in the saved states."""
    import torch

    random.setstate(states["python"])
    np.random.set_state(states["numpy"])  # noqa: NPY002 (see rng_states)
    torch.set_rng_state(states["torch"])


def save_checkpoint(path: str | Path, ckpt: Checkpoint) -> Path:
    """Write ``ckpt`` to ``path`` through a temporary file and a rename, so a kill leaves
    either the old or the new checkpoint."""
    path = Path(path)
    with replacing(path) as tmp, open(tmp, "wb") as fh:
        pickle.dump(ckpt._asdict(), fh, protocol=pickle.HIGHEST_PROTOCOL)
        fh.flush()
        os.fsync(fh.fileno())
    return path


def load_checkpoint(path: str | Path) -> Checkpoint | None:
    """The checkpoint at ``path``, or None when there is none; InputError (the file left
    as it is) when the file is not a whole checkpoint: damaged, cut, or not grdf's."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with open(path, "rb") as fh:
            fields = pickle.load(fh)
        return Checkpoint(**fields)
    except Exception as exc:  # unpickling raises anything: UnpicklingError, EOF, Value, ...
        raise InputError("out", f"{path} is not a whole grdf checkpoint ({type(exc).__name__}: "
                         f"{exc}); nothing was changed; remove it to train from step 0, or "
                         "use another --out") from None
