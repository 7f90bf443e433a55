"""The fixed configuration rules that drive the lower layer without the upper layer."""

from __future__ import annotations

import numpy as np
import pytest

from grdf.baselines.split_rule import FixedConfigurationSource, SplitRuleParams, TriggerSplitSource
from grdf.errors import ConfigError
from grdf.game.scene import Car, make_scene

LINE = [Car(100.0, 1), Car(90.0, 1), Car(80.0, 1)]


def test_split_while_the_trigger_fires_and_hold_seconds_after() -> None:
    src = TriggerSplitSource(SplitRuleParams(hold=5.0))
    threat = [Car(115.0, 1, 15.0)]  # 10 m bumper gap closing at 10 m/s: TTC 1 s < 4 s
    calm = [Car(400.0, 1, 25.0)]
    src.reset(make_scene(LINE, calm), np.random.default_rng(0))
    assert src.configuration(make_scene(LINE, calm, time=0.0)) == 0
    assert src.configuration(make_scene(LINE, threat, time=1.0)) == 3  # (0)(1)(2)
    assert src.fires == [(1.0, "risk")]
    assert src.configuration(make_scene(LINE, calm, time=5.9)) == 3  # held for 5 s
    assert src.configuration(make_scene(LINE, calm, time=6.1)) == 0  # then one platoon again
    four = [Car(100.0 - 10.0 * k, 1) for k in range(4)]
    assert src.configuration(make_scene(four, threat, time=7.0)) == 7  # (0)(1)(2)(3)


def test_fixed_source_and_bad_index() -> None:
    inp = make_scene(LINE)
    src = FixedConfigurationSource(2)
    src.reset(inp, np.random.default_rng(0))
    assert src.configuration(inp) == 2
    with pytest.raises(ConfigError, match="configuration"):
        FixedConfigurationSource(4).reset(inp, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="hold"):
        SplitRuleParams(hold=-1.0)
