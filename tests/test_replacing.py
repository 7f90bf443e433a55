"""Files written in one step (grdf.run_files.replacing): a reader, and a run stopped while
writing, see the old file or the whole new one, never part of one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from grdf.figures import save_png
from grdf.rl.policy import Dense, NumpyPolicy, load_policy, save_policy
from grdf.run_files import replacing, write_text_replacing


class Stopped(Exception):
    """A writer stopped halfway (a full disk, a Ctrl-C)."""


def test_a_finished_block_replaces_the_file_in_one_step(tmp_path: Path) -> None:
    path = tmp_path / "table.md"
    path.write_text("old")
    with replacing(path) as tmp:
        assert tmp.parent == path.parent and tmp.suffix == ".md" and tmp != path
        tmp.write_text("new, and longer")
        assert path.read_text() == "old"  # a reader meanwhile sees the old file whole
    assert path.read_text() == "new, and longer"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.md"]


def test_a_failing_block_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "REPORT.md"
    path.write_text("old")
    with pytest.raises(Stopped), replacing(path) as tmp:
        tmp.write_text("half of the ne")
        raise Stopped
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["REPORT.md"]
    with pytest.raises(Stopped), replacing(tmp_path / "new.md") as tmp:
        raise Stopped  # nothing written: no file at all
    assert sorted(p.name for p in tmp_path.iterdir()) == ["REPORT.md"]


def test_a_symbolic_link_is_written_through(tmp_path: Path) -> None:
    target = tmp_path / "results" / "table.md"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "latest.md"
    link.symlink_to(target)
    write_text_replacing(link, "new")
    assert link.is_symlink() and target.read_text() == "new"
    assert sorted(p.name for p in target.parent.iterdir()) == ["table.md"]


def test_the_file_keeps_its_permissions(tmp_path: Path) -> None:
    path = tmp_path / "summary.json"
    path.write_text("{}")
    path.chmod(0o640)
    write_text_replacing(path, "{}\n")
    assert path.stat().st_mode & 0o777 == 0o640


def test_the_directory_is_made(tmp_path: Path) -> None:
    path = write_text_replacing(tmp_path / "a" / "b" / "summary.json", "{}\n")
    assert path.read_text() == "{}\n"


class _HalfFigure(Figure):
    """A figure whose PNG writer stops after the first bytes."""

    def savefig(self, fname: object, *args: object, **kwargs: object) -> None:  # type: ignore[override]
        Path(str(fname)).write_bytes(b"\x89PNG\r\n")
        raise Stopped


def test_a_png_stopped_mid_write_leaves_the_old_picture(tmp_path: Path) -> None:
    path = tmp_path / "box_min_ttc.png"
    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot([0, 1], [1, 0])
    save_png(fig, path)
    whole = path.read_bytes()
    assert whole[:8] == b"\x89PNG\r\n\x1a\n" and len(whole) > 1000
    with pytest.raises(Stopped):
        save_png(_HalfFigure(), path)
    assert path.read_bytes() == whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box_min_ttc.png"]


def test_a_policy_export_stopped_mid_write_leaves_the_old_policy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An evaluation reading ``policy`` while a training run exports a new one, or after
    the export was stopped, loads the old policy whole."""
    pol = NumpyPolicy((), Dense(np.eye(3, 90), np.zeros(3)), (), Dense(np.zeros((1, 90)),
                      np.zeros(1)), "tanh", {"kind": "discrete", "n": 3}, (9, 10))  # fmt: skip
    save_policy(pol, tmp_path / "policy")
    obs = np.arange(90.0).reshape(9, 10)
    before = load_policy(tmp_path / "policy").predict(obs)

    def half_savez(file: object, **arrays: object) -> None:
        Path(str(file)).write_bytes(b"PK\x03\x04 half a zip")
        raise Stopped

    monkeypatch.setattr(np, "savez_compressed", half_savez)
    with pytest.raises(Stopped):
        save_policy(pol, tmp_path / "policy")
    assert load_policy(tmp_path / "policy").predict(obs) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy.json", "policy.npz"]


PACKAGE = Path(__file__).resolve().parents[1] / "grdf"
# Whole-file writes must go to the temporary path that replacing yields ("tmp"; "buf" is an
# in-memory buffer); appending is for the line-at-a-time logs, whose torn last line the
# readers repair.
WHOLE_FILE_WRITES = (r"\.write_(?:text|bytes)\(", r"\.savefig\((?!tmp\b)",
                     r"savez(?:_compressed)?\((?!tmp\b)", r"\.save\((?!tmp\b|buf\b|str\(tmp\))",
                     r"\bopen\((?!tmp\b)[^)]*[\"']wb?[\"']")
APPENDS = r"\bopen\([^)]*[\"']ab?[\"']"
APPEND_LOGS = {"eval/state.py", "eval/runner.py", "rl/train.py", "bench/traffic.py"}


def test_the_package_writes_its_files_through_replacing() -> None:
    import re

    found, appends = [], set()
    for path in sorted(PACKAGE.rglob("*.py")):
        name = path.relative_to(PACKAGE).as_posix()
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if name != "run_files.py" and any(re.search(p, line) for p in WHOLE_FILE_WRITES):
                found.append(f"{name}:{k}: {line.strip()}")
            if re.search(APPENDS, line):
                appends.add(name)
    assert found == []
    assert appends <= APPEND_LOGS, appends - APPEND_LOGS
    assert "savefig(tmp" in (PACKAGE / "figures.py").read_text()  # the scan sees the writers
