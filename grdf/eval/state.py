"""The saved state of a resumable run: ``config.json`` and ``episodes.jsonl`` in its directory.

Reading never changes a file it does not understand: a damaged ``config.json``, one of
another configuration, or a line of ``episodes.jsonl`` that is not an episode record is
reported (file, line, what is wrong, how to go on) as :class:`grdf.errors.InputError`.  The
one repair made is dropping a torn last line (a run killed while writing it: the line has
no newline at its end), which the rerun then runs again.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from grdf.errors import InputError
from grdf.run_files import (
    GO_ON,
    differing_fields,
    fields_phrase,
    no_config_beside,
    read_run_config,
    write_run_config,
)

FORMAT = 3  # [-] layout of config.json / episodes.jsonl; bumped when a metric changes
CONFIG = "config.json"
EPISODES = "episodes.jsonl"
RECORD_START = b'{"method": '  # [-] how every record line begins (see record_line)


def check_config(out: Path, sim: dict[str, Any]) -> bool:
    """True when ``out`` holds a run of this simulator configuration, False when it holds
    none yet; InputError when it holds something else."""
    path = out / CONFIG
    if not path.exists():
        if (out / EPISODES).exists():
            raise no_config_beside(out / EPISODES, CONFIG, "its episodes ran")
        return False
    saved = read_run_config(path, "sim", "a grdf run")
    if saved.get("format") != FORMAT:
        raise InputError("out", f"{path} was written by another version of grdf (format "
                         f"{saved.get('format')!r}, this one writes {FORMAT}; its metrics "
                         f"differ); {GO_ON}")
    diff = differing_fields(saved["sim"], sim)
    if diff:
        raise InputError("out", f"{path} holds results of another configuration (differs in "
                         f"{fields_phrase(diff)}); nothing was changed; run with that "
                         "configuration to resume, or use another --out")
    return True


def write_config(out: Path, sim: dict[str, Any], run: dict[str, Any]) -> None:
    """Write ``config.json`` (the simulator configuration and this run's options) atomically."""
    write_run_config(out / CONFIG, {"format": FORMAT, "sim": sim, **run})


def _check_record(rec: Any, required: Sequence[str]) -> str | None:
    """Why ``rec`` is not an episode record, or None when it is one."""
    if not isinstance(rec, dict):
        return f"a JSON {type(rec).__name__}, not an object"
    if not isinstance(rec.get("method"), str):
        return "no method name"
    seed = rec.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        return "no non-negative integer seed"
    missing = [k for k in required if k not in rec]
    if missing:
        return f"no {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''}"
    for k in required:
        v = rec[k]
        if isinstance(v, float) and not math.isfinite(v):
            return f"a non-finite {k}"
    return None


def read_records(out: Path, required: Sequence[str]) -> list[dict[str, Any]]:
    """The episode records of ``out/episodes.jsonl``, each checked.

    A torn last line (no newline at its end, the start of a record but not a whole one) is
    cut from the file; anything else that is not a record raises InputError.
    """
    path = out / EPISODES
    if not path.exists():
        return []
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    last = lines.pop()  # b"" when the file ends with a newline
    torn = bool(last) and last.startswith(RECORD_START) and _parse(last, required)[1] is not None
    if last and not torn:
        lines.append(last)
    records: list[dict[str, Any]] = []
    seen: dict[tuple[str, int], int] = {}
    for no, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        rec, why = _parse(line, required)
        key = (rec.get("method"), rec.get("seed")) if isinstance(rec, dict) else None
        if why is None and key in seen:
            why = f"the episode (method, seed) of line {seen[key]} again"  # type: ignore[index]
        if why is not None:
            raise InputError("out", f"{path}, line {no}: not an episode record of grdf ({why}); "
                             "nothing was changed; remove that line to resume, or use another "
                             "--out")
        seen[key] = no  # type: ignore[index]
        records.append(rec)
    if torn:
        os.truncate(path, len(raw) - len(last))
    elif last:  # a whole record without its newline: end the line before appending more
        with path.open("ab") as fh:
            fh.write(b"\n")
    return records


def _parse(line: bytes, required: Sequence[str]) -> tuple[Any, str | None]:
    """(the parsed line, why it is not an episode record or None)."""
    try:
        rec = json.loads(line)
    except (json.JSONDecodeError, UnicodeDecodeError):
        return None, "not valid JSON"
    return rec, _check_record(rec, required)


def record_line(rec: dict[str, Any]) -> str:
    """One episode record as its line of ``episodes.jsonl`` (method first, newline at the end)."""
    return json.dumps({"method": rec["method"], **rec}, allow_nan=False) + "\n"
