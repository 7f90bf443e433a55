"""A run's directory lock (grdf.run_files.hold_run_dir): a second run on a directory in use
is refused at once with one line, the directory left as it was; the lock goes with its
process, however that ends."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import pytest

from grdf.cli import main
from grdf.errors import ConfigError
from grdf.eval.runner import evaluate
from grdf.run_files import LOCK, hold_run_dir, write_run_config
from grdf.sim.scenarios import scenario_config

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="flock is POSIX")

HOLDER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from grdf.run_files import hold_run_dir
    with hold_run_dir(Path(sys.argv[1])):
        print("held", flush=True)
        time.sleep(120)
""")


def snapshot(d: Path) -> dict[str, bytes]:
    """Every file under ``d`` but the lock file, with its bytes."""
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*"))
            if p.is_file() and p.name != LOCK}


@pytest.fixture
def held(tmp_path: Path) -> Iterator[tuple[Path, subprocess.Popen[str]]]:
    """A directory whose lock another process (not this one) holds."""
    d = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(d)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
    yield d, proc
    proc.kill()
    proc.wait()


def test_lock_file_names_its_holder(held: tuple[Path, subprocess.Popen[str]]) -> None:
    d, proc = held
    assert (d / LOCK).read_text().strip() == str(proc.pid)
    with pytest.raises(ConfigError, match=f"in use by another grdf run \\(process {proc.pid}\\)"):
        with hold_run_dir(d):
            pass  # pragma: no cover - never entered


def test_evaluate_on_a_held_directory_changes_nothing(
        held: tuple[Path, subprocess.Popen[str]]) -> None:
    d, _ = held
    (d / "episodes.jsonl").write_text("")  # a run's file, to see that nothing touches it
    before = snapshot(d)
    with pytest.raises(ConfigError, match="in use by another grdf run"):
        evaluate(scenario_config("cut-in", duration=2.0), ["keep-lane"], 1, 0, 1, d,
                 progress=False)
    assert snapshot(d) == before


COMMANDS = {  # every command that keeps a resumable run in --out, on tiny budgets
    "evaluate": ["evaluate", "--method", "keep-lane", "--episodes", "1", "--duration", "2",
                 "--workers", "1", "--quiet"],
    "reproduce": ["reproduce", "--method", "keep-lane", "--episodes", "1", "--duration", "2",
                  "--workers", "1", "--quiet"],
    "sweep": ["sweep", "--sweep", "lanes", "--method", "keep-lane", "--episodes", "1",
              "--duration", "2", "--workers", "1", "--quiet"],
    "bench traffic": ["bench", "traffic", "--seeds", "1", "--duration", "2", "--quiet"],
    "train": ["train", "--steps", "32", "--envs", "2", "--workers", "1"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_cli_on_a_held_directory_is_one_line_exit_2_and_writes_nothing(
        command: str, held: tuple[Path, subprocess.Popen[str]],
        capsys: pytest.CaptureFixture[str]) -> None:
    d, proc = held
    rc = main([*COMMANDS[command], "--out", str(d)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and f"process {proc.pid}" in err and "Traceback" not in err
    assert snapshot(d) == {}  # no config.json, no case or point directory


def test_lock_is_released_when_its_holder_is_killed(
        held: tuple[Path, subprocess.Popen[str]]) -> None:
    d, proc = held
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert (d / LOCK).exists()  # a killed holder cannot remove its file
    with hold_run_dir(d):  # the stale lock file does not block
        assert (d / LOCK).read_text().strip() == str(os.getpid())
    assert not (d / LOCK).exists()


def test_lock_is_released_after_a_run_and_after_a_refusal(tmp_path: Path) -> None:
    cfg = scenario_config("cut-in", duration=2.0)
    evaluate(cfg, ["keep-lane"], 1, 0, 1, tmp_path, progress=False)
    with pytest.raises(ConfigError):  # another configuration: refused, lock released
        evaluate(scenario_config("free", duration=2.0), ["keep-lane"], 1, 0, 1, tmp_path,
                 progress=False)
    assert len(evaluate(cfg, ["keep-lane"], 2, 0, 1, tmp_path, progress=False)) == 2
    assert not (tmp_path / LOCK).exists()  # a finished run leaves no lock file behind


def test_no_directory_holds_nothing() -> None:
    with hold_run_dir(None):
        pass


RACER = textwrap.dedent("""
    import os, sys, time
    from pathlib import Path
    from grdf.errors import ConfigError
    from grdf.run_files import hold_run_dir
    d, inside, held, overlaps = Path(sys.argv[1]), Path(sys.argv[1]) / "inside", 0, 0
    while not (d / "go").exists():
        time.sleep(0.001)
    for _ in range(300):
        try:
            with hold_run_dir(d):
                held += 1
                try:
                    os.close(os.open(inside, os.O_CREAT | os.O_EXCL))
                except FileExistsError:
                    overlaps += 1
                    continue
                time.sleep(0.0002)
                inside.unlink()
        except ConfigError:
            pass
    print(held, overlaps)
""")


def test_racing_runs_never_hold_the_lock_together(tmp_path: Path) -> None:
    """Three processes take and release the lock 300 times each as fast as they can: none
    finds another inside (the lock file is removed and re-created all the while)."""
    tmp_path.mkdir(exist_ok=True)
    procs = [subprocess.Popen([sys.executable, "-c", RACER, str(tmp_path)],
                              stdout=subprocess.PIPE, text=True) for _ in range(3)]
    (tmp_path / "go").touch()
    results = [tuple(map(int, p.communicate(timeout=120)[0].split())) for p in procs]
    assert sum(r[1] for r in results) == 0
    assert sum(r[0] for r in results) >= 50  # the lock was taken often, by turns


def test_a_config_write_that_dies_leaves_the_old_file(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """A run killed while writing its config.json leaves the previous one whole (the new
    text goes to a temporary file first), so the resume is not refused as damaged."""
    path = tmp_path / "config.json"
    write_run_config(path, {"identity": 1})
    assert json.loads(path.read_text()) == {"identity": 1}

    def killed(src: object, dst: object) -> None:
        raise KeyboardInterrupt  # the kill lands between writing and renaming

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        write_run_config(path, {"identity": 2, "long": "x" * 10_000})
    assert json.loads(path.read_text()) == {"identity": 1}
