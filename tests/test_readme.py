"""The README's Python examples run as written, and the results their comments state hold."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_the_readme_has_its_examples() -> None:
    assert len(BLOCKS) >= 4  # the batch simulator, both envs and the lower layer


@pytest.mark.parametrize("block", BLOCKS, ids=[b.splitlines()[0][:40] for b in BLOCKS])
def test_every_python_example_runs(block: str) -> None:
    exec(compile(block, str(README), "exec"), {})


def test_the_lower_layer_example_decides_what_its_comment_says() -> None:
    block = next(b for b in BLOCKS if "make_lower_layer" in b)
    namespace: dict = {}
    exec(compile(block, str(README), "exec"), namespace)
    d = namespace["d"]
    comment = next(line for line in block.splitlines() if line.startswith("d.target_lane"))
    stated = re.match(
        r".*#\s*\[([-\d ]+)\],\s*\[([-\d ]+)\],\s*'(\w+)',\s*\(([\d, ]+)\)", comment)
    assert stated is not None, comment
    lanes, refs, phase, joint = stated.groups()
    np.testing.assert_array_equal(d.target_lane, [int(v) for v in lanes.split()])
    np.testing.assert_array_equal(d.reference, [int(v) for v in refs.split()])
    assert d.phase == phase
    assert tuple(d.joint_action) == tuple(int(v) for v in joint.split(","))


STATED = re.compile(r"^(?P<expr>[^#\n]+?)\s+# -> (?P<want>.+)$", re.M)


def _agrees(got: object, want: object) -> bool:
    """``got`` as the README states it: a float to the digits shown (22.2981: within
    5e-5), the rest exactly, tuples element by element."""
    if isinstance(want, tuple):
        return (isinstance(got, tuple) and len(got) == len(want)
                and all(_agrees(g, w) for g, w in zip(got, want)))
    if isinstance(want, float) and not isinstance(got, bool):
        shown = repr(want).partition(".")[2].partition("e")[0]
        return isinstance(got, (int, float)) and abs(got - want) <= 0.5 * 10.0 ** -len(shown) + 1e-12
    return type(got) is type(want) and got == want


@pytest.mark.parametrize("block", [b for b in BLOCKS if STATED.search(b)],
                         ids=lambda b: b.splitlines()[0][:40])
def test_every_stated_result_holds(block: str) -> None:
    import ast

    namespace: dict = {}
    exec(compile(block, str(README), "exec"), namespace)
    for m in STATED.finditer(block):
        got = eval(m["expr"], namespace)
        want = ast.literal_eval(m["want"].strip())
        assert _agrees(got, want), f"{m['expr']} gives {got!r}, the README says {want!r}"


DOCS = [README, *sorted((README.parent / "docs").glob("*.md"))]
COMMANDS = [c for doc in DOCS for c in re.findall(r"`(grdf [^`]+)`", doc.read_text())]
# complete commands: no [optional] parts, "...", <placeholders>, CAPITALISED placeholders
# (DIR, N) or @policy stems (those must exist when parsed)
RUNNABLE = sorted({c for c in COMMANDS
                   if not re.search(r"\[|\.\.\.|<|\||@|(^|[\s=,/])[A-Z]+\b", c)})


def test_the_readme_quotes_commands() -> None:
    assert len(RUNNABLE) >= 10 and any(c.startswith("grdf bench traffic") for c in RUNNABLE)


@pytest.mark.parametrize("command", RUNNABLE, ids=lambda c: c[:50])
def test_every_quoted_command_parses(command: str) -> None:
    """Each complete `grdf ...` command the README or docs/ quote is accepted by the parser as
    written (options renamed or removed since would fail here); nothing is run."""
    import argparse
    import shlex

    from grdf.cli import build_parser

    try:
        args = build_parser().parse_args(shlex.split(command)[1:])
    except SystemExit as exc:  # --help and --version exit 0 once printed
        assert exc.code == 0, f"{command!r}: exit {exc.code}"
        return
    assert isinstance(args, argparse.Namespace) and callable(args.run)
