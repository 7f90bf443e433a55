"""The package's shape, read from its source with ``ast``: imports point down the layers of
the developers' guide, functions stay short, public names have docstrings."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "grdf"

# What each part of grdf may import from the others (the guide's arrows: sim -> risk/pdi/game
# -> planning/control -> rl -> baselines -> eval/viz -> commands/cli; the helpers errors,
# lazy, jit, jit_rules, libm, run_files, figures and config_dict sit below everything).  Imports inside a function
# are counted too: a lazy import upward is still an arrow upward.
HELPERS = {"errors", "lazy", "run_files", "figures", "config_dict", "jit", "jit_rules", "libm"}
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "lazy": set(),
    "jit": set(),
    "jit_rules": {"jit"},
    "libm": {"jit"},
    "run_files": {"errors"},
    "config_dict": {"errors"},
    "figures": {"run_files"},
    "sim": HELPERS,
    "risk": HELPERS | {"sim"},
    "pdi": HELPERS | {"sim"},
    "game": HELPERS | {"sim", "risk", "pdi"},
    "planning": HELPERS | {"sim"},
    "control": HELPERS | {"sim", "risk", "pdi", "game", "planning"},
    # the Gymnasium env's render() draws with grdf.viz, as highway-env's envs draw themselves
    "rl": HELPERS | {"sim", "risk", "pdi", "game", "planning", "control", "viz"},
    "baselines": HELPERS | {"sim", "risk", "pdi", "game", "planning", "control", "rl"},
    "viz": HELPERS | {"sim", "risk", "pdi", "game"},
    "eval": HELPERS | {"sim", "risk", "pdi", "game", "planning", "control", "rl", "baselines",
                       "viz"},  # fmt: skip
    "cliargs": HELPERS | {"sim"},
    "bench": HELPERS | {"sim", "risk", "pdi", "game", "planning", "control", "rl", "baselines",
                        "eval", "cliargs"},  # fmt: skip
}
MAX_LINES = 60  # the guide: split anything past ~60 lines


def _part(path: Path) -> str:
    rel = path.relative_to(ROOT)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _sources() -> list[Path]:
    return sorted(ROOT.rglob("*.py"))


def _grdf_imports(tree: ast.AST) -> set[str]:
    """The parts of grdf a module imports (``grdf.X...`` -> ``X``)."""
    out = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module == "grdf" and node.level == 0:
            names = [f"grdf.{a.name}" for a in node.names]  # from grdf import jit, libm
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        out |= {n.split(".")[1] for n in names if n.startswith("grdf.")}
    return out


def test_the_sources_are_found() -> None:
    parts = {_part(p) for p in _sources()}
    assert len(_sources()) > 100
    assert set(ALLOWED) <= parts  # every layer named above exists


@pytest.mark.parametrize("part", sorted(ALLOWED))
def test_imports_point_down_the_layers(part: str) -> None:
    upward = {}
    for path in _sources():
        if _part(path) != part:
            continue
        bad = _grdf_imports(ast.parse(path.read_text())) - ALLOWED[part] - {part}
        if bad:
            upward[str(path.relative_to(ROOT))] = sorted(bad)
    assert upward == {}


def test_the_layer_check_sees_an_upward_import() -> None:
    tree = ast.parse("def f():\n    from grdf.eval.runner import EvalJob\nimport grdf.sim.idm\n"
                     "from grdf import viz, jit\n")
    assert _grdf_imports(tree) == {"eval", "sim", "viz", "jit"}


def _functions(tree: ast.AST) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def test_no_function_is_longer_than_the_guide_allows() -> None:
    long = {}
    for path in _sources():
        for fn in _functions(ast.parse(path.read_text())):
            lines = (fn.end_lineno or fn.lineno) - fn.lineno + 1
            if lines > MAX_LINES:
                long[f"{path.relative_to(ROOT)}:{fn.name}"] = lines
    assert long == {}


def _public_top_level(tree: ast.Module) -> list[ast.AST]:
    """Public module-level functions and classes, and the public methods of public classes."""
    out: list[ast.AST] = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and (
                not node.name.startswith("_")):
            out.append(node)
            if isinstance(node, ast.ClassDef):
                out += [m for m in node.body
                        if isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef))
                        and not m.name.startswith("_")]  # fmt: skip
    return out


def test_every_public_function_and_class_has_a_docstring() -> None:
    missing = []
    for path in _sources():
        for node in _public_top_level(ast.parse(path.read_text())):
            assert isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
            if ast.get_docstring(node) is None:
                missing.append(f"{path.relative_to(ROOT)}:{node.lineno}:{node.name}")
    assert missing == []
