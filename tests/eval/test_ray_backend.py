"""``--backend ray`` (a local Ray of 2 CPUs) gives the local backend's episode lines."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from grdf.cli import main
from grdf.eval.runner import RECORD_FIELDS, evaluate
from grdf.eval.state import read_records
from grdf.sim.scenarios import scenario_config

CFG = scenario_config("cut-in", duration=2.0)


@pytest.mark.slow  # ~15 s, most of it starting Ray
@pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                    reason="Ray is the optional extra .[cluster] (CI installs it)")
def test_ray_and_local_backends_write_identical_episodes(tmp_path: Path) -> None:
    methods = ["keep-lane", "siplc"]
    local = evaluate(CFG, methods, 2, 5, 1, tmp_path / "local", progress=False)
    ray_run = evaluate(CFG, methods, 2, 5, 2, tmp_path / "ray", progress=False, backend="ray")
    assert ray_run == local  # sorted by method and seed: every field, digests included
    lines = {p: sorted(read_records(tmp_path / p, RECORD_FIELDS),
                       key=lambda r: (r["method"], r["seed"])) for p in ("local", "ray")}
    assert lines["ray"] == lines["local"] and len(lines["ray"]) == 4


def test_backend_options_are_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    argv = ["evaluate", "--method", "keep-lane", "--episodes", "1", "--out", str(tmp_path)]
    assert main([*argv, "--address", "ray://x:1"]) == 2  # only with --backend ray
    assert "only together with --backend ray" in capsys.readouterr().err
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "ray" else real(name, *a))
    assert main([*argv, "--backend", "ray"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ".[cluster]" in err[0]
