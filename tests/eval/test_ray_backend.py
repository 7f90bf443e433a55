"""``--backend ray`` (a local Ray of 2 CPUs) gives the local backend's episode lines."""

from __future__ import annotations

import importlib.util
import socket
from pathlib import Path

import pytest

from grdf.cli import main
from grdf.errors import InputError
from grdf.eval.ray_backend import check_address, host_and_port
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


@pytest.mark.parametrize("address, expected", [
    ("head:6380", ("head", 6380)),
    ("head", ("head", 6379)),  # Ray's GCS port
    ("ray://head", ("head", 10001)),  # the Ray Client's port
    ("ray://10.0.0.2:10002", ("10.0.0.2", 10002)),
    ("[::1]:7000", ("::1", 7000)),
])
def test_cluster_addresses_are_read_as_ray_reads_them(address: str,
                                                      expected: tuple[str, int]) -> None:
    assert host_and_port(address) == expected


@pytest.mark.parametrize("address", ["x:y", "ray://:5", "head:0", "head:70000",
                                     "http://head:1", ":6379"])
def test_what_is_not_a_cluster_address_is_refused(address: str) -> None:
    with pytest.raises(InputError, match="not a Ray cluster address"):
        host_and_port(address)


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_an_address_where_nothing_listens_is_refused_before_ray_is_asked(
        monkeypatch: pytest.MonkeyPatch) -> None:
    with socket.socket() as server:  # something listening: accepted
        server.bind(("127.0.0.1", 0))
        server.listen()
        check_address(f"127.0.0.1:{server.getsockname()[1]}")
    port = _closed_port()
    with pytest.raises(InputError, match=f"--address 127.0.0.1:{port}: no Ray cluster"):
        check_address(f"127.0.0.1:{port}")
    monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")
    with pytest.raises(InputError, match="RAY_ADDRESS 127.0.0.1"):
        check_address(None)
    for left in ("auto", "local"):  # Ray resolves these itself
        check_address(left)


@pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                    reason="Ray is the optional extra .[cluster] (CI installs it)")
def test_grdf_evaluate_on_an_unreachable_cluster_is_one_line_and_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Before, ray.init waited for minutes on such an address, behind a 0 % progress bar.
    argv = ["evaluate", "--method", "keep-lane", "--episodes", "1", "--out", str(tmp_path),
            "--backend", "ray", "--address", f"127.0.0.1:{_closed_port()}"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--address" in err[0] and "no Ray cluster" in err[0]
    assert not (tmp_path / "episodes.jsonl").exists()
