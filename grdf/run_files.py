"""The configuration file a resumable run keeps in its directory, read and checked.

``grdf evaluate`` / ``reproduce`` / ``sweep`` / ``bench traffic`` (:mod:`grdf.eval.state`)
and ``grdf train`` (:mod:`grdf.rl.train`) refuse a damaged or foreign ``config.json`` the
same way: one :class:`grdf.errors.InputError` that names the file, says what is wrong and
how to go on, and leaves the directory as it is.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from grdf.errors import InputError

GO_ON = "nothing was changed; use another --out, or remove the directory to start over"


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
