"""Shared setup of the game tests: every joint action of a random scene, predicted."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from grdf.game.actions import action_set
from grdf.game.communication import ChannelParams
from grdf.game.prediction import (
    JointPrediction,
    PredictionParams,
    lateral_paths,
    predict_joint,
    predict_others,
)
from grdf.game.scene import random_scene
from grdf.game.solvers import joint_actions
from grdf.game.view import LeaderInbox, SensingParams


class EveryJointAction(NamedTuple):
    """A random scene's LLPF view and the prediction of every joint action (unpruned)."""

    view: Any
    codes: np.ndarray
    lanes: np.ndarray
    lat: Any
    others: Any
    pred: JointPrediction


def every_joint_action(rng: np.random.Generator, n: int, n_others: int,
                       params: PredictionParams) -> EveryJointAction:
    """Random road (``n`` CAVs, ``n_others`` HDVs), read through the LLPF inbox, and
    every joint action of the whole platoon as one coalition predicted."""
    inp = random_scene(rng, n, n_others, spread=0.5)
    box = LeaderInbox(ChannelParams(), SensingParams())
    box.reset(inp, np.random.default_rng(0))
    box.send(inp)
    v = box.view(inp, (tuple(range(n)),))
    acts = action_set(v.y, v.target_lane, 3, 4.0, 1.0)
    codes = joint_actions(n)
    lanes = acts.target[np.arange(n)[None, :], codes]
    lat = lateral_paths(v, acts.target, params)
    others = predict_others(v.others, 4.0, params)
    return EveryJointAction(v, codes, lanes, lat, others,
                            predict_joint(v, codes, lanes, lat, others, params))
