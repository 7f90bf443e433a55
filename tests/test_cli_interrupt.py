"""Ctrl-C (SIGINT to the process group) during ``grdf evaluate --workers 2``: one line, exit
130, no traceback from the main process or a worker, and the same command resumes."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

EPISODES = 40  # [-] 40 x 2 s episodes take ~3 s on 2 workers: long enough to interrupt


def command(out: Path) -> list[str]:
    """The evaluate command line of this test."""
    return [sys.executable, "-m", "grdf.cli", "evaluate", "--scenario", "cut-in", "--method",
            "keep-lane", "--episodes", str(EPISODES), "--duration", "2", "--workers", "2",
            "--out", str(out), "--quiet"]


def lines(out: Path) -> list[dict]:
    """The episode records written so far."""
    path = out / "episodes.jsonl"
    return [json.loads(s) for s in path.read_text().splitlines()] if path.exists() else []


@pytest.mark.slow  # ~20 s: two real `grdf evaluate` processes
@pytest.mark.skipif(sys.platform == "win32", reason="process groups and SIGINT are POSIX")
def test_sigint_to_process_group_saves_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = subprocess.Popen(command(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 120.0
    while len(lines(out)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr + stdout and "KeyboardInterrupt" not in stderr
    err = stderr.strip().splitlines()
    assert len(err) == 1, stderr
    m = re.fullmatch(r"interrupted: (\d+) episodes saved in (.+); run the same command to resume",
                     err[0])
    assert m is not None, err[0]
    saved = lines(out)
    assert int(m.group(1)) == len(saved) and m.group(2) == str(out)
    assert 2 <= len(saved) < EPISODES

    again = subprocess.run(command(out), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    after = lines(out)
    assert after[:len(saved)] == saved  # nothing saved was rewritten
    assert sorted(r["seed"] for r in after) == list(range(EPISODES))  # none lost, none twice
