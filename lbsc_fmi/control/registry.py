"""The four controllers of the paper's comparison, built from a scenario's design section."""

from __future__ import annotations

from lbsc_fmi.control.base import CONTROLLERS, Controller
from lbsc_fmi.control.gpas import GpasController
from lbsc_fmi.control.lbsc import LbscController
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = ["CONTROLLERS", "make_controller"]


def make_controller(name: str, scenario: ScenarioBase) -> Controller:
    design = scenario.design
    if name == "lbsc":
        return LbscController(name=name, K_eps=design.K_eps, K_eta=design.K_eta, gp=design.gp)
    if name == "lbsc-n":
        return LbscController(name=name, K_eps=design.K_equal, K_eta=design.K_equal, gp=design.gp)
    if name == "cbf-clf-qp":
        return LbscController(
            name=name, K_eps=design.K_eps, K_eta=design.K_eta, learn=False, gp=design.gp
        )
    if name == "gpas":
        return GpasController(design=design.gpas, gp=design.gp, period=scenario.control_period)
    raise ConfigError(f"controller: {name!r} is not one of {', '.join(CONTROLLERS)}")
