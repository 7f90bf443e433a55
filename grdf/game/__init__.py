"""grdf.game package: configurations, coalitions (Eq. 20), LLPF communication, and the vehicle
decision layer (Section V): the coalition game (GRDF, GRDF-GT) and RRL's rules."""

from __future__ import annotations

from typing import TYPE_CHECKING

from grdf.game.coalitions import X_LIM, Y_LIM, detect_subplatoons, lane_of, same_subplatoon_links
from grdf.game.communication import (
    MESSAGE_FIELDS,
    ChannelParams,
    CommunicationChannel,
    Message,
    llpf_adjacency,
)
from grdf.game.configurations import (
    MAX_PLATOON_SIZE,
    MIN_PLATOON_SIZE,
    Partition,
    all_configurations,
    configuration_from_index,
    configuration_name,
    cut_mask,
    index_from_configuration,
    n_configurations,
    parse_configuration,
    subplatoon_leaders,
    subplatoon_of,
    validate_partition,
)
from grdf.lazy import lazy_attributes

if TYPE_CHECKING:
    from grdf.game.decision import LowerDecision, LowerLayer, phase_of
    from grdf.game.lower_layer import (
        GameLowerLayer,
        GameParams,
        game_decision,
        game_params_for,
        make_lower_layer,
    )
    from grdf.game.rules import RuleLowerLayer, RuleParams, rule_decision

# The decision layers, imported on first use: they bring the prediction, the profits, the
# PDI and scipy's solvers, which the configurations and coalitions alone do not need.
_LAYERS = {
    **dict.fromkeys(("LowerDecision", "LowerLayer", "phase_of"), "grdf.game.decision"),
    **dict.fromkeys(("GameLowerLayer", "GameParams", "game_decision", "game_params_for",
                     "make_lower_layer"), "grdf.game.lower_layer"),
    **dict.fromkeys(("RuleLowerLayer", "RuleParams", "rule_decision"), "grdf.game.rules"),
}

__all__ = [
    "GameLowerLayer",
    "GameParams",
    "LowerDecision",
    "LowerLayer",
    "RuleLowerLayer",
    "RuleParams",
    "game_decision",
    "game_params_for",
    "make_lower_layer",
    "phase_of",
    "rule_decision",
    "MAX_PLATOON_SIZE",
    "MESSAGE_FIELDS",
    "MIN_PLATOON_SIZE",
    "X_LIM",
    "Y_LIM",
    "ChannelParams",
    "CommunicationChannel",
    "Message",
    "Partition",
    "all_configurations",
    "configuration_from_index",
    "configuration_name",
    "cut_mask",
    "detect_subplatoons",
    "index_from_configuration",
    "lane_of",
    "llpf_adjacency",
    "n_configurations",
    "parse_configuration",
    "same_subplatoon_links",
    "subplatoon_leaders",
    "subplatoon_of",
    "validate_partition",
]

__getattr__ = lazy_attributes(__name__, _LAYERS)
