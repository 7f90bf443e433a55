"""Digest of the lower layers' decisions on random scenes: a refactoring must leave it unchanged.

For each kind (grdf, grdf-gt, rrl) ``--scenes`` random roads (:func:`grdf.game.scene.random_scene`,
seeded) with n = 2..6 CAVs, 0 or 16 HDVs, split or formed platoons and a random configuration;
a quarter of them through a noisy LLPF channel with one step of delay (two messages sent, the
decision at the second step).  Every field of every :class:`~grdf.game.decision.LowerDecision`
is hashed bit for bit (arrays by dtype, shape and bytes), and separately only the decision
fields (target lanes, references, joint action, phase, chosen row, flags, pruning counts), so a
change that moves a profit by one ulp shows apart from one that changes a decision.

Usage: python benchmarks/game_digest.py [--scenes 500] [--dump per_scene.txt]
Prints one line per kind: ``kind  all=<sha256[:16]>  decisions=<sha256[:16]>``.
"""

from __future__ import annotations

import argparse
import hashlib
from collections.abc import Iterator
from dataclasses import replace

import numpy as np

from grdf.game import LowerDecision, make_lower_layer
from grdf.game.communication import N_FIELDS, ChannelParams
from grdf.game.configurations import n_configurations
from grdf.game.lower_layer import GameParams, game_params_for
from grdf.game.rules import RuleParams
from grdf.game.scene import random_scene
from grdf.sim.config import SimConfig

CFG = SimConfig()
DECISION_FIELDS = ("target_lane", "reference", "phase", "configuration", "joint_action",
                   "continuing", "front", "physical", "solver", "flags", "chosen",
                   "n_equilibria", "pruning")  # fmt: skip


def _feed(h: hashlib._Hash, value: object) -> None:
    """Hash a value exactly: arrays by dtype, shape and bytes, containers recursively."""
    if isinstance(value, np.ndarray):
        h.update(f"a{value.dtype.str}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        h.update(b"d")
        for k in sorted(value):
            h.update(repr(k).encode())
            _feed(h, value[k])
    elif isinstance(value, tuple | list):
        h.update(f"t{len(value)}".encode())
        for v in value:
            _feed(h, v)
    else:
        h.update(f"{type(value).__name__}:{value!r}".encode())


def _params(kind: str, noisy: bool) -> GameParams | RuleParams | None:
    """Default parameters, or with a noisy one-step-delay channel."""
    if not noisy:
        return None
    ch = ChannelParams(noise_std=(0.0, 0.2, 0.05, 0.1, 0.02, 0.1, 0.02)[:N_FIELDS], delay_steps=1)
    if kind == "rrl":
        base = RuleParams.for_config(CFG)
        return RuleParams(prediction=base.prediction, channel=ch)
    gp = game_params_for(CFG)
    return GameParams(formation=gp.formation, prediction=gp.prediction, profits=gp.profits,
                      channel=ch)  # fmt: skip


def decisions(kind: str, scenes: int, seed: int = 0) -> Iterator[LowerDecision]:
    """The decisions of lower layer ``kind`` on ``scenes`` random roads (module docstring)."""
    rng = np.random.default_rng([seed, 7])
    for s in range(scenes):
        n = int(rng.integers(2, 7))
        n_others = int(rng.choice([0, 16]))
        spread = float(rng.choice([0.0, 0.3, 0.6]))
        noisy = s % 4 == 3
        inp = random_scene(rng, n, n_others, spread=spread)
        c = int(rng.integers(n_configurations(n)))
        layer = make_lower_layer(kind, CFG, _params(kind, noisy))
        layer.reset(inp, np.random.default_rng([seed, s]))
        layer.observe(inp)
        if noisy:
            inp = replace(inp, step=inp.step + 1)
            layer.observe(inp)
        yield layer.decide(inp, c)


def digest(kind: str, scenes: int, dump: list[str] | None = None) -> tuple[str, str]:
    """(all fields, decision fields) sha256 prefixes over every decision of ``kind``."""
    h_all, h_dec = hashlib.sha256(), hashlib.sha256()
    for s, d in enumerate(decisions(kind, scenes)):
        one = hashlib.sha256()
        for name in d._fields:
            _feed(one, (name, getattr(d, name)))
            if name in DECISION_FIELDS:
                _feed(h_dec, (name, getattr(d, name)))
        h_all.update(one.digest())
        if dump is not None:
            dump.append(f"{kind} {s} {one.hexdigest()[:16]}")
    return h_all.hexdigest()[:16], h_dec.hexdigest()[:16]


def main() -> None:
    """Print the digests (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenes", type=int, default=500, help="[-] random scenes per kind")
    ap.add_argument("--kinds", nargs="+", default=["grdf", "grdf-gt", "rrl"])
    ap.add_argument("--dump", default=None, help="file for one hash per scene")
    args = ap.parse_args()
    lines: list[str] | None = [] if args.dump else None
    for kind in args.kinds:
        a, d = digest(kind, args.scenes, lines)
        print(f"{kind:8s} all={a}  decisions={d}", flush=True)
    if args.dump and lines is not None:
        with open(args.dump, "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
