"""The evaluation harness: resumable, worker-independent, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from grdf.cli import main
from grdf.errors import ConfigError
from grdf.eval.runner import RECORD_FIELDS, EvalJob, chunks, evaluate, run_chunk, run_job
from grdf.eval.state import read_records
from grdf.sim.scenarios import scenario_config

CFG = scenario_config("cut-in", duration=4.0)


def lines(path: Path) -> list[dict]:
    return [json.loads(s) for s in (path / "episodes.jsonl").read_text().splitlines()]


def test_resume_skips_done_and_never_duplicates(tmp_path: Path) -> None:
    evaluate(CFG, ["keep-lane"], 2, 0, 1, tmp_path, progress=False)
    first = lines(tmp_path)
    assert [r["seed"] for r in first] == [0, 1]
    # a torn last line (a run killed mid-write) is dropped and redone
    with (tmp_path / "episodes.jsonl").open("a") as fh:
        fh.write('{"method": "keep-lane", "seed": 2, "collis')
    recs = evaluate(CFG, ["keep-lane"], 4, 0, 1, tmp_path, progress=False)
    after = lines(tmp_path)
    assert sorted(r["seed"] for r in after) == [0, 1, 2, 3]
    assert after[:2] == first  # already-done episodes were not rerun or rewritten
    assert len(recs) == 4
    assert (tmp_path / "config.json").exists()


def test_workers_do_not_change_results(tmp_path: Path) -> None:
    a = evaluate(CFG, ["keep-lane"], 3, 10, 1, tmp_path / "w1", progress=False)
    b = evaluate(CFG, ["keep-lane"], 3, 10, 2, tmp_path / "w2", progress=False)
    assert a == b
    assert sorted(read_records(tmp_path / "w1", RECORD_FIELDS), key=lambda r: r["seed"]) == \
        sorted(read_records(tmp_path / "w2", RECORD_FIELDS), key=lambda r: r["seed"])


def test_other_configuration_in_out_dir_is_refused(tmp_path: Path) -> None:
    evaluate(CFG, ["keep-lane"], 1, 0, 1, tmp_path, progress=False)
    with pytest.raises(ConfigError, match="out"):
        evaluate(scenario_config("free", duration=4.0), ["keep-lane"], 1, 0, 1, tmp_path,
                 progress=False)


def test_cli_writes_summary_table_and_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["evaluate", "--scenario", "cut-in", "--method", "keep-lane", "--episodes", "2",
               "--duration", "3", "--workers", "1", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "| collision rate |" in out and "± " in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["keep-lane"]["avg_speed"]["n"] == 2
    for name in ("box_avg_speed", "box_min_ttc", "violin_avg_distance", "violin_formation_time"):
        assert (tmp_path / f"{name}.png").stat().st_size > 5000


@pytest.mark.parametrize("argv, word", [
    (["evaluate", "--method", "magic"], "method"),
    (["evaluate", "--scenario", "fog"], "scenario"),
    (["evaluate", "--episodes", "0"], "episodes"),
    (["evaluate", "--workers", "x"], "workers"),
])
def test_cli_bad_input_one_line_exit_2(argv, word, tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        code = main([*argv, "--out", str(tmp_path)])
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]


def test_batched_episodes_give_the_lone_runs_records() -> None:
    # cut-in with lane-changing SiPLC: episodes that crash and end early sit beside others
    cfg = scenario_config("cut-in", duration=8.0)
    jobs = [EvalJob("siplc", s) for s in (3, 0, 7, 1)]
    lone = [run_job(cfg, j) for j in jobs]
    assert run_chunk(cfg, jobs) == lone
    assert any(r["collision"] for r in lone) and not all(r["collision"] for r in lone)


def test_chunks_are_runs_of_one_method() -> None:
    jobs = [EvalJob("a", s) for s in range(5)] + [EvalJob("b", 0)]
    assert [[(j.method, j.seed) for j in c] for c in chunks(jobs, 2)] == \
        [[("a", 0), ("a", 1)], [("a", 2), ("a", 3)], [("a", 4)], [("b", 0)]]


def test_out_may_be_a_string_as_in_train(tmp_path: Path) -> None:
    """``out`` as a str (what a notebook passes) runs and resumes like a Path."""
    a = evaluate(CFG, ["keep-lane"], 1, 0, 1, str(tmp_path / "s"), progress=False)
    b = evaluate(CFG, ["keep-lane"], 1, 0, 1, tmp_path / "s", progress=False)  # resumed
    assert a == b and len(lines(tmp_path / "s")) == 1
