"""grdf.risk and grdf.pdi load matplotlib only when a figure function is asked for, and
grdf.game its decision layers (and scipy's solvers) only when one is asked for."""

from __future__ import annotations

import subprocess
import sys

import pytest

import grdf.game
import grdf.pdi
import grdf.risk
from grdf.game.lower_layer import GameLowerLayer, make_lower_layer
from grdf.game.rules import RuleParams
from grdf.pdi.plot import pdi_figure, plot_pdi
from grdf.risk.plot import plot_risk_field, risk_field_figure


def _printed_by_fresh_python(code: str) -> list[str]:
    """The words ``code`` prints in a new interpreter (nothing imported before it)."""
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.split()


@pytest.mark.parametrize("package", ["grdf.risk", "grdf.pdi"])
def test_the_package_alone_loads_no_matplotlib(package: str) -> None:
    code = (f"import sys, {package}; print('matplotlib' in sys.modules); "
            f"{package}.__all__ and [getattr({package}, n) for n in {package}.__all__]; "
            "print('matplotlib' in sys.modules)")
    out = _printed_by_fresh_python(code)
    assert out == ["False", "True"]  # not at import; every name of __all__ resolves


def test_lazy_names_are_the_plot_modules_functions() -> None:
    assert grdf.risk.plot_risk_field is plot_risk_field
    assert grdf.risk.risk_field_figure is risk_field_figure
    assert grdf.pdi.pdi_figure is pdi_figure and grdf.pdi.plot_pdi is plot_pdi
    with pytest.raises(AttributeError, match="module 'grdf.risk' has no attribute 'nothing'"):
        grdf.risk.nothing  # noqa: B018


def test_the_game_package_loads_its_decision_layers_on_first_use() -> None:
    code = ("import sys, grdf.game.coalitions, grdf.game.configurations; "
            "print('scipy.optimize' in sys.modules, 'grdf.game.lower_layer' in sys.modules); "
            "import grdf.game as g; [getattr(g, n) for n in g.__all__]; "
            "print('grdf.game.lower_layer' in sys.modules)")
    out = _printed_by_fresh_python(code)
    assert out == ["False", "False", "True"]
    assert grdf.game.GameLowerLayer is GameLowerLayer
    assert grdf.game.make_lower_layer is make_lower_layer and grdf.game.RuleParams is RuleParams


def test_the_pdi_and_the_game_solvers_load_scipy_when_a_programme_is_solved() -> None:
    """``import grdf.pdi`` and ``grdf.game.solvers`` leave scipy.optimize and scipy.sparse
    unloaded (0.9 s of ``grdf --help`` before); solving loads them and gives the answer."""
    code = ("import sys, grdf.pdi, grdf.game.solvers as s; "
            "print('scipy.optimize' in sys.modules, 'scipy.sparse' in sys.modules); "
            "r = grdf.pdi.pdi_milp(grdf.pdi.build_pdi_graph([20.0, 10.0, 0.0], [4.0] * 3, "
            "None, None, 3)); print('scipy.optimize' in sys.modules, round(r.value, 9))")
    out = _printed_by_fresh_python(code)
    assert out == ["False", "False", "True", "2.0"]  # a 20 m line platoon: 20 m / D (10 m)
