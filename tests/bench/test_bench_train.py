"""grdf bench train on a tiny budget: its report agrees with itself (timings not asserted)."""

from __future__ import annotations

import re

import pytest

NUM = r"([0-9.]+)"


def _rel(printed: float, decimals: int) -> float:
    """Relative rounding error of a value printed with ``decimals`` decimals."""
    return 0.5 * 10.0**-decimals / max(abs(printed), 1e-12)


def test_train_bench_rates_ratios_verdict_and_profile_agree(
        capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("stable_baselines3")
    from grdf.bench import train

    train.main(["--envs", "2", "--workers", "1", "--rollouts", "1", "--n-steps", "4",
                "--batch-size", "4", "--peer-steps", "4", "--profile"])
    out = capsys.readouterr().out
    loop = re.search(rf"grdf, 1 process\(es\): (\d+) env steps in {NUM} s: {NUM} steps/s "
                     rf"\(CPU s per process: {NUM}; {NUM} steps/s with a core each\)", out)
    assert loop is not None
    steps, wall, rate, cpu, rate_cpu = (float(g) for g in loop.groups())
    assert steps == 8  # one rollout of 2 envs x 4 steps
    assert rate == pytest.approx(steps / wall, rel=_rel(wall, 3) + _rel(rate, 1))
    assert rate_cpu == pytest.approx(steps / cpu, rel=_rel(cpu, 3) + _rel(rate_cpu, 1))
    peer = re.search(rf"peer, SB3 PPO on highway-env highway-v0 \(1 env\): (\d+) env steps in "
                     rf"{NUM} s: {NUM} steps/s \(CPU {NUM} s; {NUM} steps/s with a core\)", out)
    assert peer is not None
    p_steps, p_wall, p_rate, p_cpu, p_rate_cpu = (float(g) for g in peer.groups())
    assert p_steps == 4
    assert p_rate == pytest.approx(p_steps / p_wall, rel=_rel(p_wall, 3) + _rel(p_rate, 2))
    assert p_rate_cpu == pytest.approx(p_steps / p_cpu, rel=_rel(p_cpu, 3) + _rel(p_rate_cpu, 2))
    ratio = re.search(rf"grdf \(1 process\(es\)\) / peer = {NUM}x wall, {NUM}x with a core", out)
    assert ratio is not None
    want = (rate / p_rate, rate_cpu / p_rate_cpu)
    for got, w, r1, r2 in zip(map(float, ratio.groups()), want, (rate, rate_cpu),
                              (p_rate, p_rate_cpu)):
        assert got == pytest.approx(w, rel=_rel(r1, 1) + _rel(r2, 2) + _rel(got, 1))
    verdict = re.search(r"target 280 steps/s: (met|not met) \(([0-9.]+) wall", out)
    assert verdict is not None and float(verdict[2]) == rate
    assert (verdict[1] == "met") == (rate >= 280.0)
    # profile: own-time shares add up to 100 %, and each part lies inside the one it is in
    own = re.findall(r"^  (grdf\.\S+.*?|stable-baselines3|torch|numpy|gymnasium|scipy|other .*?)"
                     r"\s+([0-9.]+)\s+([0-9.]+)%$", out, re.M)
    assert len(own) >= 5
    assert sum(float(s) for *_, s in own) == pytest.approx(100.0, abs=0.05 * len(own) + 0.01)
    part = {m[0].strip(): float(m[1]) for m in re.findall(
        r"^  (\s*\S[^\n]*?\))\s+([0-9.]+) s\s+[0-9.]+%$", out, re.M)}
    nest = ["rollout collection (SB3 collect_rollouts)", "env steps (ShardedVecEnv.step_wait)",
            "controllers of all envs (driver_commands)",
            "lattice planner, all envs (plan_batch)"]
    assert all(part[a] >= part[b] - 0.01 for a, b in zip(nest, nest[1:]))
    assert part["lattice planner, all envs (plan_batch)"] > 0.0  # the stage is found
    assert part["controllers of all envs (driver_commands)"] >= (
        part["tracking, all envs (track_together)"] - 0.01)
    assert part["rollout collection (SB3 collect_rollouts)"] >= (
        part["policy forward (ActorCriticPolicy.forward)"] - 0.01)


def test_train_bench_names_the_method_it_measured(capsys: pytest.CaptureFixture[str]) -> None:
    """The rate lines name the method measured (they once said "grdf" for every method)."""
    pytest.importorskip("stable_baselines3")
    from grdf.bench import train

    train.main(["--method", "rrl", "--envs", "2", "--workers", "1", "--rollouts", "1",
                "--n-steps", "4", "--batch-size", "4", "--no-peer"])
    out = capsys.readouterr().out
    assert "(rrl, cut-in)" in out
    assert re.search(r"^  rrl, 1 process\(es\): 8 env steps in ", out, re.M) is not None
    assert "grdf, 1 process" not in out


@pytest.mark.parametrize("args, field", [(["--rollouts", "0"], "--rollouts"),
                                         (["--rollouts", "-1"], "--rollouts"),
                                         (["--peer-steps", "0"], "--peer-steps"),
                                         (["--n-steps", "1"], "--n-steps"),
                                         (["--batch-size", "0"], "--batch-size"),
                                         (["--envs", "x"], "--envs"),
                                         (["--workers", "1", "0"], "--workers")])
def test_train_bench_refuses_bad_options_in_one_line(
        args: list[str], field: str, capsys: pytest.CaptureFixture[str]) -> None:
    """A bad count is refused before anything runs: exit 2, one line naming the option
    and its allowed range (a negative rollout count once printed negative rates)."""
    from grdf.bench import train

    with pytest.raises(SystemExit) as e:
        train.main([*args, "--no-peer"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert f"argument {field}:" in err and "an integer in [" in err
