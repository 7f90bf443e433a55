"""``grdf bench traffic --out``: records written as episodes end, a rerun resumes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from grdf.baselines.registry import make_controller
from grdf.bench.traffic import TRAFFIC, method_record, run_scenario
from grdf.cli import main
from grdf.eval.state import EPISODES
from grdf.sim.episode import run_episode
from grdf.sim.measure import measure_traffic
from grdf.sim.scenarios import scenario_config
from grdf.sim.simulator import Simulator

ARGV = ["bench", "traffic", "--scenarios", "free", "--methods", "keep-lane", "--workers", "1",
        "--quiet", "--duration", "2"]


def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def _key(rec: dict) -> tuple[str, int]:
    return rec["method"], rec["seed"]


def test_records_equal_the_episodes_run_on_their_own(tmp_path: Path) -> None:
    cfg = scenario_config("free", duration=2.0)
    recs = run_scenario("free", ["keep-lane"], [0, 1, 2], batch=2, duration=2.0,
                        out=tmp_path)
    assert sorted(map(_key, recs)) == [("keep-lane", s) for s in range(3)] + [
        (TRAFFIC, s) for s in range(3)]
    # a traffic record does not depend on the batch it ran in: seed 2 alone, as JSON
    alone = measure_traffic(cfg, [2], batch=1)[0] | {"method": TRAFFIC}
    saved = {_key(r): r for r in _lines(tmp_path / EPISODES)}
    assert saved[(TRAFFIC, 2)] == json.loads(json.dumps(alone))
    log = run_episode(Simulator(cfg), make_controller("keep-lane", cfg), 1)
    assert saved[("keep-lane", 1)] == method_record(log, cfg) | {"method": "keep-lane"}


def test_a_stopped_run_resumes_to_the_unstopped_runs_tables(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert main([*ARGV, "--seeds", "3", "--out", str(whole)]) == 0
    table = capsys.readouterr().out
    assert "| keep-lane | 0.00 [0.00, 0.56] |" in table  # Wilson 0 of 3: 1.96^2/(3+1.96^2)
    assert (whole / "TRAFFIC.md").read_text().count("| figure | value |") == 1
    # a run killed after 2 records, the second torn mid-line
    lines = (whole / "free" / EPISODES).read_text().splitlines(keepends=True)
    (cut / "free").mkdir(parents=True)
    (cut / "free" / "config.json").write_text((whole / "free" / "config.json").read_text())
    (cut / "free" / EPISODES).write_text(lines[0] + lines[1][:25])
    assert main([*ARGV, "--seeds", "3", "--out", str(cut)]) == 0
    assert capsys.readouterr().out == table
    assert sorted(map(_key, _lines(cut / "free" / EPISODES))) == sorted(
        map(_key, _lines(whole / "free" / EPISODES)))
    # a larger --seeds runs only the new seed's two episodes
    assert main([*ARGV, "--seeds", "4", "--out", str(cut)]) == 0
    assert len(_lines(cut / "free" / EPISODES)) == 8
    assert "seeds 0-3" in capsys.readouterr().out


def test_another_configuration_in_out_is_refused_and_left_alone(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*ARGV, "--seeds", "1", "--out", str(tmp_path)]) == 0
    before = (tmp_path / "free" / EPISODES).read_bytes()
    capsys.readouterr()
    assert main([*ARGV[:-1], "3", "--seeds", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another configuration" in err[0] and "duration" in err[0]
    assert (tmp_path / "free" / EPISODES).read_bytes() == before


def test_two_worker_processes_give_the_same_records(tmp_path: Path) -> None:
    def run(workers: int) -> list[dict]:
        recs = run_scenario("free", ["keep-lane"], [0, 1], batch=1, duration=1.0,
                            workers=workers, out=tmp_path / str(workers))
        return sorted(recs, key=_key)

    assert run(2) == run(1)
