"""Fuzz of the command line: any argument values give exit 0 or 2, one line on stderr for 2,
and never a traceback.

Values are drawn per option type (negative, zero, huge, nan, inf, text, empty, duplicates,
bad paths and damaged run directories) next to small valid ones, so that some draws run
for real on tiny budgets.  The CLI runs in-process through ``grdf.cli.main``; an exception
escaping it fails the test just as a traceback would.
"""

from __future__ import annotations

import contextlib
import io
import json
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from grdf.cli import main
from grdf.eval.state import FORMAT

# Per option type: (valid values, bad or odd values).  Valid values are tiny budgets.
COUNT = (["1", "2", " 2"], ["-1", "0", "1000000000000000", "nan", "inf", "x", "", "1.5", "-0",
                            "1e3"])
DURATION = (["0.3", "0.6", "1e-300"], ["nan", "inf", "-inf", "-1", "0", "-0", "1e308", "x", "",
                                      "3601"])  # 1e-300 s: legal, an episode of no step
TIME = (["0", "0.2", "0.3"], ["nan", "inf", "-inf", "-1", "5", "x", ""])
TIMES = (["0", "0.1,0.3", "0.2, 0"], ["", ",", "0,0", "0,", "0,nan", "0.1,5", "x,0",
                                    ",".join(["0"] * 51), "-1,0.2"])
SEED = (["0", "7", "2147483647"], ["-1", "2147483648", "1e3", "x", "", "99999999999999999999"])
METHODS = (["keep-lane", "reference", "reference , keep-lane"],
           ["", ",", " , ", "keep-lane,keep-lane", "magic", "keep-lane,", "keep-lane,magic"])
METHOD = (["keep-lane", "reference"], ["", "magic", "keep-lane,reference", "Keep-Lane"])
SCENARIO = (["cut-in", "free", "hard-brake"], ["fog", "", "CUT-IN"])
WORKERS = (["1"], ["0", "-2", "65", "x", "", "1.0"])
FLAG: tuple[list, list] = ([None], [None])
DIRS = (["fresh", "empty-dir"], ["", "file", "under-file", "proc", "broken-config",
                                 "list-config", "old-format", "foreign-config", "orphan-episodes",
                                 "foreign-line"])
FILES = (["a.png", "a.gif", "a.svg"], ["a.txt", "noext", "dir", "", "under-file/a.png",
                                        "/proc/grdf-fuzz/a.png", "same"])


def materialise(kind: str, root: Path, suffix: str = "") -> str:
    """A path argument of the given kind inside ``root`` (created as needed)."""
    blocker = root / "blocker"
    blocker.write_text("a file")
    if kind in ("fresh", "a.png", "a.gif", "a.svg", "a.txt", "noext"):
        return str(root / ("out" if kind == "fresh" else kind))
    if kind == "same":
        return str(root / f"same{suffix}")
    if kind == "":
        return ""
    if kind == "empty-dir":
        (root / "empty").mkdir()
        return str(root / "empty")
    if kind == "file":
        return str(blocker)
    if kind == "dir":
        return str(root)
    if kind.startswith("under-file"):
        return str(blocker / "x" / kind.split("/")[-1])
    if kind.startswith("/proc"):
        return kind
    if kind == "proc":
        return "/proc/grdf-fuzz/out"
    run = root / kind
    run.mkdir()
    contents = {
        "broken-config": {"config.json": '{"format": 2, "sim": '},
        "list-config": {"config.json": "[1, 2, 3]"},
        "old-format": {"config.json": json.dumps({"sim": {}, "methods": ["keep-lane"]})},
        "foreign-config": {"config.json": json.dumps({"format": FORMAT, "sim": {"x": 1}})},
        "orphan-episodes": {"episodes.jsonl": '{"method": "keep-lane", "seed": 0}\n'},
        "foreign-line": {"config.json": json.dumps({"format": FORMAT, "sim": {"x": 1}}),
                         "episodes.jsonl": '{"foo": 1}\n'},
    }[kind]
    for name, text in contents.items():
        (run / name).write_text(text)
    return str(run)


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``grdf argv`` run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def check(argv: list[str]) -> None:
    """The promise: exit 0 or 2, one stderr line for 2, no traceback."""
    code, out, err = run_cli(argv)
    event(f"exit {code}")  # pytest --hypothesis-show-statistics: the share that ran
    assert code in (0, 2), (argv, code, err)
    assert "Traceback" not in out + err, (argv, err)
    if code == 2:
        assert len(err.strip().splitlines()) == 1, (argv, err)
        assert err.startswith("grdf"), (argv, err)


def options(draw: st.DrawFn, table: dict[str, tuple[list, list]], min_bad: int = 0
            ) -> list[str]:
    """Some options of ``table`` in a drawn order, with valid values except for up to two
    drawn from the bad ones (none in about a sixth of the draws: those run for real, unless
    ``min_bad``).  A value None is a flag; a tuple is several tokens of a list option."""
    chosen = draw(st.lists(st.sampled_from(sorted(table)), unique=True, min_size=min_bad,
                           max_size=len(table)))
    n_bad = max(min_bad, draw(st.sampled_from([0, 1, 1, 1, 1, 2])))
    bad = set(draw(st.lists(st.sampled_from(chosen), unique=True, min_size=min(n_bad, len(chosen)),
                            max_size=min(n_bad, len(chosen))))) if chosen else set()
    argv: list[str] = []
    for opt in chosen:
        good, wrong = table[opt]
        value = draw(st.sampled_from(wrong if opt in bad else good))
        if value is None:
            argv.append(opt)
        else:
            argv += [opt, *value] if isinstance(value, tuple) else [opt, value]
    return argv


EXTRA: list[list[str]] = [[]] * 8 + [["--bogus"], ["stray"], ["--seed"]]
SETTINGS = settings(max_examples=35, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def evaluate_argv(draw: st.DrawFn) -> list[str]:
    """``grdf evaluate`` with drawn values after tiny defaults (one short episode, one worker:
    a spawn pool costs seconds, the 2-worker path is tests/test_cli_interrupt.py's);
    ``--out`` is a path kind that :func:`materialise` makes."""
    return ["evaluate", "--duration", "0.3", "--episodes", "1", "--workers", "1", *options(draw, {
        "--duration": DURATION, "--scenario": SCENARIO, "--method": METHODS, "--episodes": COUNT,
        "--seed": SEED, "--workers": WORKERS, "--quiet": FLAG, "--out": DIRS,
        "--backend": (["local"], ["Ray", "", "cluster"])}),
        *draw(st.sampled_from(EXTRA))]


def with_paths(argv: list[str], root: Path) -> list[str]:
    """``argv`` with the path kinds after --out, --png, --slices, --gif made in ``root``."""
    out = list(argv)
    for i, tok in enumerate(argv[:-1]):
        if tok in ("--out", "--png", "--slices", "--gif"):
            out[i + 1] = materialise(argv[i + 1], root, ".gif" if tok == "--gif" else ".png")
    return out


@pytest.mark.slow  # ~10 s: evaluate draws run episodes for real
@given(evaluate_argv())
@SETTINGS
def test_fuzz_evaluate(argv: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        argv = argv if "--out" in argv else [*argv, "--out", "fresh"]
        check(with_paths(argv, Path(tmp)))


@st.composite
def simulate_argv(draw: st.DrawFn) -> list[str]:
    """``grdf simulate`` with drawn values and output files."""
    return ["simulate", "--duration", "0.3", *options(draw, {
        "--duration": DURATION, "--scenario": SCENARIO, "--method": METHOD, "--seed": SEED,
        "--png-time": TIME, "--json": FLAG, "--png": FILES, "--slices": FILES, "--gif": FILES,
        "--slice-times": TIMES}),
        *draw(st.sampled_from(EXTRA))]


@given(simulate_argv())
@SETTINGS
def test_fuzz_simulate(argv: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        check(with_paths(argv, Path(tmp)))


BENCH: dict[str, dict[str, tuple[list, list]]] = {
    "pdi": {"--sizes": (["3", ("2", "4")], ["0", "-1", "11", "x", ("3", "3"), ""]),
            "--layouts": COUNT, "--reps": COUNT, "--seed": SEED, "--literal": FLAG,
            "--others": (["0", "3"], ["-1", "501", "nan", ""])},
    "planner": {"--calls": COUNT, "--seed": SEED, "--batch": COUNT},
    "sim": {"--steps": COUNT, "--counts": (["2", ("1", "2")], ["0", "-3", "501", ("2", "2")]),
            "--scaling": (["2", ("1", "2")], ["0", "851", ("2", "2"), ""]), "--batch": COUNT,
            "--repeats": COUNT, "--he-repeats": COUNT, "--seed": SEED},
}


@st.composite
def bench_argv(draw: st.DrawFn) -> list[str]:
    """``grdf bench NAME`` with drawn values; the sim benchmark always with tiny budgets
    (its defaults run for a minute)."""
    name = draw(st.sampled_from(sorted(BENCH)))
    argv = ["bench", name]
    if name == "sim":
        argv += ["--no-gym", "--steps", "1", "--counts", "1", "--scaling", "1", "--repeats",
                 "1", "--batch", "1"]
    elif name == "pdi":
        argv += ["--layouts", "1", "--reps", "1"]
    else:
        argv += ["--calls", "1"]
    return argv + options(draw, BENCH[name]) + draw(st.sampled_from(EXTRA))


@given(bench_argv())
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_fuzz_bench(argv: list[str]) -> None:
    check(argv)


@given(st.lists(st.sampled_from(["evaluate", "simulate", "bench", "reproduce", "-h", "--version",
                                 "--seed", "-1", "", "x", "--", "--out", "sim"]), max_size=4))
@settings(max_examples=40, deadline=None)
def test_fuzz_top_level(argv: list[str]) -> None:
    # the parser's answers only: whatever could run (an episode, a benchmark on its
    # defaults) gets a bad --duration
    runs = {"evaluate", "simulate", "bench", "reproduce", "sweep"} & set(argv)
    check([*argv, "--duration", "nan"] if runs else argv)


@st.composite
def long_run_argv(draw: st.DrawFn) -> list[str]:
    """``grdf reproduce`` / ``grdf sweep`` with at least one bad value (a valid draw would
    run for minutes; their runs are tests/eval/test_reproduce.py's and test_sweep.py's)."""
    command = draw(st.sampled_from(["reproduce", "sweep"]))
    table = {"--method": METHODS, "--episodes": COUNT, "--seed": SEED, "--workers": WORKERS,
             "--duration": DURATION, "--backend": (["local"], ["Ray", ""]),
             # bad places only: a damaged file at the top of --out is not theirs to read
             "--out": (["fresh"], ["", "file", "under-file", "proc"])}
    if command == "sweep":
        table["--sweep"] = (["size", "lanes,severity"], ["", "size,size", "colour", ","])
    return [command, *options(draw, table, min_bad=1)]


@given(long_run_argv())
@settings(max_examples=30, deadline=None)
def test_fuzz_reproduce_and_sweep_refuse_bad_values(argv: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        argv = argv if "--out" in argv else [*argv, "--out", "fresh"]
        code, out, err = run_cli(with_paths(argv, Path(tmp)))
        assert code == 2 and len(err.strip().splitlines()) == 1, (argv, err)
        assert "Traceback" not in out + err


REAL = (["0.5", "1e-3"], ["nan", "inf", "-inf", "x", "", "1e400"])
UNIT = (["0.1", "0.9"], ["nan", "-0.1", "1.5", "inf", "x", ""])
BUDGET = (["32", "1e3"], ["-1", "0", "nan", "x", "", "1.5", "1e400"])  # [env steps]


@st.composite
def train_argv(draw: st.DrawFn) -> list[str]:
    """``grdf train`` with at least one bad value (a valid draw would train; the runs are
    tests/rl/test_train.py's), among valid tiny ones."""
    return ["train", "--steps", "32", "--envs", "2", "--n-steps", "16", "--batch-size", "16",
            "--workers", "1", *options(draw, {
                "--method": (["grdf", "rrl"], ["", "ppo", "grdf,rrl", "keep-lane"]),
                "--scenario": (["cut-in", "cut-in,hard-brake"],
                               ["", "fog", "cut-in,cut-in", ",", "cut-in,"]),
                "--steps": BUDGET, "--envs": (["2"], ["0", "-1", "1e9", "x", "2.5"]),
                "--workers": WORKERS, "--seed": SEED, "--duration": DURATION,
                "--lr": REAL, "--gamma": UNIT, "--clip": UNIT, "--vf-coef": REAL,
                "--ent-coef": REAL, "--batch-size": (["16"], ["0", "33", "-1", "x"]),
                "--n-steps": (["16"], ["0", "1", "-4", "x"]),
                "--n-epochs": (["1"], ["0", "-1", "x", "", "1e3"]),
                "--net-arch": (["8,8", "16"], ["", "0", "8,", "-8", "x", "8,,8"]),
                "--eval-every": BUDGET, "--checkpoint-every": BUDGET,
                "--eval-episodes": (["0", "1"], ["-1", "x", "", "1001", "1.5"]),
                "--torch-threads": (["1"], ["0", "-1", "x", "1000"]),
                "--env-config": (['{"decision_period": 6}'],
                                 ["{", "[1]", '{"nope": 1}', '{"decision_period": -1}',
                                  "missing.json"]),
                "--out": (["fresh"], ["", "file", "under-file", "proc", "broken-config",
                                      "list-config", "foreign-config"])}, min_bad=1)]


@given(train_argv())
@SETTINGS
def test_fuzz_train_refuses_bad_values(argv: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        argv = argv if "--out" in argv else [*argv, "--out", "fresh"]
        code, out, err = run_cli(with_paths(argv, Path(tmp)))
        assert code == 2 and len(err.strip().splitlines()) == 1, (argv, code, err)
        assert "Traceback" not in out + err and err.startswith("grdf"), (argv, err)


@st.composite
def traffic_argv(draw: st.DrawFn) -> list[str]:
    """``grdf bench traffic`` on tiny budgets (one seed, one short episode, one worker)."""
    return ["bench", "traffic", "--seeds", "1", "--duration", "0.3", "--workers", "1",
            "--quiet", *options(draw, {
                "--seeds": (["1"], ["0", "-1", "x", "", "100001"]),
                "--workers": WORKERS, "--batch": (["1", "4"], ["0", "257", "x"]),
                "--duration": DURATION,
                "--scenarios": ([("free",), ("cut-in", "free")], [("fog",), ("free", "free")]),
                "--methods": ([("keep-lane",), ()], [("grdf",), ("siplc", "siplc")]),
                "--out": DIRS}), *draw(st.sampled_from(EXTRA))]


@given(traffic_argv())
@SETTINGS
def test_fuzz_bench_traffic(argv: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        check(with_paths(argv, Path(tmp)))
