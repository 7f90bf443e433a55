"""The directory a resumable run keeps: its configuration file, read and checked, and
the lock that keeps a second run out of it.

``grdf evaluate`` / ``reproduce`` / ``sweep`` / ``bench traffic`` (:mod:`grdf.eval.state`)
and ``grdf train`` (:mod:`grdf.rl.train`) refuse a damaged or foreign ``config.json`` the
same way: one :class:`grdf.errors.InputError` that names the file, says what is wrong and
how to go on, and leaves the directory as it is.

Two runs in one directory at once (the same command started twice, a job resubmitted while
the first still runs) would interleave their episode lines and checkpoints. Each run holds
:func:`hold_run_dir` on its directory while it reads and writes there: an advisory lock
(``flock``) on the file ``.grdf.lock``, which the run removes when it ends and the system
releases however it ends (Ctrl-C, kill, crash), so a lock file left by a killed run never
blocks a resume. Where the platform has no ``fcntl`` (Windows) the lock is not taken.

Every file a command writes (results, figures, GIFs, policies, checkpoints) is written
through :func:`replacing`: to a temporary file beside it, renamed over it when complete, so
that a run stopped mid-write and a reader of the file (an evaluation reading a policy,
a viewer reloading a figure) see the old file or the new one, never half of one.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from grdf.errors import InputError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: runs are not locked
    fcntl = None  # type: ignore[assignment]

LOCK = ".grdf.lock"  # the lock file a run holds in its directory

GO_ON = "nothing was changed; use another --out, or remove the directory to start over"


def _flatten(value: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted path, leaf) pairs of nested dicts and lists: ``traffic.lanes[2].density``."""
    if isinstance(value, dict):
        for k in sorted(value):
            yield from _flatten(value[k], f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _flatten(v, f"{prefix}[{i}]")
    else:
        yield prefix, value


def differing_fields(saved: Any, current: Any) -> list[str]:
    """Dotted names of the fields whose values differ between two JSON values."""
    a, b = dict(_flatten(saved)), dict(_flatten(current))
    return sorted(k for k in set(a) | set(b) if a.get(k, object()) != b.get(k, object()))


def fields_phrase(fields: list[str], most: int = 6) -> str:
    """The first ``most`` dotted field names, comma-separated, and how many more."""
    more = f" and {len(fields) - most} more" if len(fields) > most else ""
    return ", ".join(fields[:most]) + more


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """Write ``path`` in one step: the block writes the yielded temporary path beside it
    (its directory created; the same suffix, for writers that read the format from it),
    which then replaces ``path`` (``os.replace``); if the block fails it is removed and
    ``path`` is left as it was.  A symbolic link is written through, as ``open`` would:
    its target is replaced, the link stays; the file keeps its permissions."""
    out = Path(path)
    if out.is_symlink():
        out = out.resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.{os.getpid()}.tmp{out.suffix}")
    try:
        yield tmp
        if out.exists():  # keep the old file's permissions, as writing into it would
            os.chmod(tmp, stat.S_IMODE(out.stat().st_mode))
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_replacing(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through :func:`replacing`; return the path."""
    with replacing(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_run_config(path: Path, doc: dict[str, Any]) -> None:
    """Write a run's configuration ``doc`` as JSON to ``path`` in one step
    (:func:`replacing`), so that a run killed while writing leaves the old file or the new
    one, never a torn one that would stop the resume."""
    write_text_replacing(path, json.dumps(doc, indent=2) + "\n")


def read_run_config(path: Path, entry: str, kind: str) -> dict[str, Any]:
    """The JSON object in ``path`` that has ``entry``, or InputError when the file is not
    valid JSON or not the configuration of ``kind`` ("a grdf run")."""
    try:
        saved = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError("out", f"{path} is not valid JSON ({exc}); {GO_ON}") from None
    if not isinstance(saved, dict) or entry not in saved:
        raise InputError("out", f"{path} is not the configuration of {kind} (it holds "
                         f"{type(saved).__name__} without a '{entry}' entry); {GO_ON}")
    return saved


def no_config_beside(state: Path, config: str, what: str) -> InputError:
    """The refusal of a run's saved ``state`` found without its ``config`` file: it is not
    known which configuration ``what`` ("its episodes ran")."""
    return InputError("out", f"{state} has no {config} beside it, so it is not known which "
                      f"configuration {what}; {GO_ON}")


@contextlib.contextmanager
def hold_run_dir(out: Path | None) -> Iterator[None]:
    """Hold ``out``'s run lock (creating ``out``) for the body, or refuse at once with an
    InputError naming the process that holds it; ``None`` (a run that saves nothing) holds
    nothing. The lock file keeps the holder's process id while it runs and is removed when
    the body ends, so a refused or finished run leaves the directory as it found it."""
    if out is None:
        yield
        return
    out.mkdir(parents=True, exist_ok=True)
    fh = _take_lock(out / LOCK)
    try:
        fh.write(f"{os.getpid()}\n")
        fh.flush()
        yield
    finally:
        (out / LOCK).unlink(missing_ok=True)  # still locked: a newcomer opens a new file
        fh.close()


def _take_lock(path: Path) -> IO[str]:
    """The open, exclusively locked lock file at ``path``. A file its holder removed while
    this run opened it is retried, so two runs never hold two different files."""
    while True:
        fh = path.open("a+")
        if fcntl is None:  # no lock to take: only the holder's id is kept
            fh.truncate(0)
            return fh
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "unknown"
            fh.close()
            raise InputError("out", f"{path.parent} is in use by another grdf run (process "
                             f"{holder}); wait for it to end, or use another --out; nothing "
                             "was changed") from None
        try:
            if os.stat(path).st_ino == os.fstat(fh.fileno()).st_ino:
                fh.truncate(0)
                return fh
        except FileNotFoundError:
            pass
        fh.close()
