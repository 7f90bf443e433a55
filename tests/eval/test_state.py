"""The saved state of a run: damaged or foreign files are named, never changed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from grdf.cli import main
from grdf.errors import InputError
from grdf.eval.runner import RECORD_FIELDS, evaluate
from grdf.eval.state import FORMAT, read_records
from grdf.run_files import differing_fields
from grdf.sim.scenarios import scenario_config

CFG = scenario_config("free", duration=1.0)


def test_differing_fields_names_nested_paths() -> None:
    a = {"duration": 40, "traffic": {"lanes": [{"density": 1}, {"density": 2}]}, "x": 1}
    b = {"duration": 30, "traffic": {"lanes": [{"density": 1}, {"density": 5}]}, "y": 1}
    assert differing_fields(a, b) == ["duration", "traffic.lanes[1].density", "x", "y"]
    assert differing_fields(a, a) == []


def unchanged_error(out: Path, match: str) -> None:
    """Evaluating into ``out`` raises InputError matching ``match`` and changes no file."""
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(InputError, match=match):
        evaluate(CFG, ["keep-lane"], 1, 0, 1, out, progress=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_broken_or_foreign_config_is_named_and_kept(tmp_path: Path) -> None:
    (tmp_path / "config.json").write_text('{"format": 2, "sim": ')
    unchanged_error(tmp_path, r"config\.json is not valid JSON .*use another --out")
    (tmp_path / "config.json").write_text("[1, 2]")
    unchanged_error(tmp_path, r"config\.json is not the configuration of a grdf run .*list")
    (tmp_path / "config.json").write_text(json.dumps({"sim": {}}))
    unchanged_error(tmp_path, "another version of grdf")


def test_other_configuration_names_the_fields(tmp_path: Path) -> None:
    evaluate(CFG, ["keep-lane"], 1, 0, 1, tmp_path, progress=False)
    other = scenario_config("free", duration=2.0, frequency=10.0)
    with pytest.raises(InputError, match=r"differs in duration, frequency\)"):
        evaluate(other, ["keep-lane"], 1, 0, 1, tmp_path, progress=False)


def test_foreign_and_repeated_lines_are_named_by_line(tmp_path: Path) -> None:
    evaluate(CFG, ["keep-lane"], 2, 0, 1, tmp_path, progress=False)
    path = tmp_path / "episodes.jsonl"
    good = path.read_text().splitlines()
    path.write_text("\n".join([good[0], '{"foo": 1}', good[1]]) + "\n")
    unchanged_error(tmp_path, r"episodes\.jsonl, line 2: not an episode record .*no method")
    path.write_text("\n".join([good[0], good[1], good[0]]) + "\n")
    unchanged_error(tmp_path, r"line 3: .*\(method, seed\) of line 1 again")
    path.write_text("\n".join([good[0], "not json", good[1]]) + "\n")
    unchanged_error(tmp_path, r"line 2: .*not valid JSON")


def test_episodes_without_config_are_refused(tmp_path: Path) -> None:
    (tmp_path / "episodes.jsonl").write_text('{"method": "keep-lane", "seed": 0}\n')
    unchanged_error(tmp_path, "has no config.json beside it")


def test_torn_tail_is_cut_and_a_whole_last_line_kept(tmp_path: Path) -> None:
    evaluate(CFG, ["keep-lane"], 2, 0, 1, tmp_path, progress=False)
    path = tmp_path / "episodes.jsonl"
    text = path.read_text()
    path.write_text(text.rstrip("\n"))  # the last record lost only its newline
    assert len(read_records(tmp_path, RECORD_FIELDS)) == 2 and path.read_text() == text
    path.write_text(text + '{"method": "keep-lane", "seed": 2, "coll')  # killed mid-write
    assert len(read_records(tmp_path, RECORD_FIELDS)) == 2 and path.read_text() == text
    path.write_text(text + '{"foo": 1}')  # not the start of a record: foreign, kept
    with pytest.raises(InputError, match="line 3"):
        read_records(tmp_path, RECORD_FIELDS)
    assert path.read_text().endswith('{"foo": 1}')


def test_config_records_format_and_run(tmp_path: Path) -> None:
    evaluate(CFG, ["keep-lane"], 1, 5, 1, tmp_path, progress=False)
    saved = json.loads((tmp_path / "config.json").read_text())
    assert saved["format"] == FORMAT and saved["seed"] == 5 and saved["methods"] == ["keep-lane"]
    assert saved["sim"] == json.loads(CFG.to_json())


@pytest.mark.parametrize("content", [{"config.json": "[]"}, {"config.json": "{"},
                                     {"episodes.jsonl": "{}\n"}])
def test_cli_damaged_state_one_line(tmp_path: Path, content: dict[str, str],
                                    capsys: pytest.CaptureFixture[str]) -> None:
    for name, text in content.items():
        (tmp_path / name).write_text(text)
    assert main(["evaluate", "--method", "keep-lane", "--episodes", "1", "--duration", "1",
                 "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(tmp_path) in err[0] and "--out" in err[0]
