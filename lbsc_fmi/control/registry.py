"""The controllers, built from a scenario's design section: the paper's four (``lbsc-paper``,
``lbsc-n``, ``cbf-clf-qp``, ``gpas``) and ``lbsc``, the paper's LBSC with the design's comfort
level (see :mod:`lbsc_fmi.control.lbsc`)."""

from __future__ import annotations

import dataclasses

from lbsc_fmi.control.base import CONTROLLERS, Controller
from lbsc_fmi.control.core import resolve_core
from lbsc_fmi.control.gpas import GpasController
from lbsc_fmi.control.lbsc import LbscController
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = ["CONTROLLERS", "make_controller"]


def make_controller(name: str, scenario: ScenarioBase, *, core: str | None = None) -> Controller:
    """The controller ``name`` for ``scenario``; a learning controller is told the scenario's
    coupling (Jacobi: the plant runs each step with the decision before), so it learns
    against the input the plant really ran with. ``core``: ``compiled`` or ``reference``
    (:mod:`lbsc_fmi.control.core`; None: compiled when built)."""
    core = resolve_core(core)
    design = scenario.design
    delay = 1 if scenario.coupling == "jacobi" else 0
    # every QP controller: its input cost H (around the scenario's reference input), its rows
    cost, clf_row = design.input_cost, design.clf_row
    if name == "lbsc":
        return LbscController(
            name=name,
            K_eps=design.K_eps,
            K_eta=design.K_eta,
            gp=design.gp,
            input_rate_max=design.input_rate_max,
            period=scenario.control_period,
            accel_max=design.accel_max,
            decel_max=design.decel_max,
            barrier_margins=dict(design.barrier_margins),
            input_delay=delay,
            clf_smoothing=design.clf_smoothing,
            core=core,
            input_cost=cost,
            clf_row=clf_row,
        )
    paper_gp = dataclasses.replace(design.gp, sensor_noise_aware=False)  # the paper's GP
    if name == "lbsc-paper":
        return LbscController(
            name=name,
            K_eps=design.K_eps,
            K_eta=design.K_eta,
            gp=paper_gp,
            input_delay=delay,
            core=core,
            input_cost=cost,
            clf_row=clf_row,
        )
    if name == "lbsc-n":
        return LbscController(
            name=name,
            K_eps=design.K_equal,
            K_eta=design.K_equal,
            gp=paper_gp,
            input_delay=delay,
            core=core,
            input_cost=cost,
            clf_row=clf_row,
        )
    if name == "cbf-clf-qp":
        return LbscController(
            name=name,
            K_eps=design.K_eps,
            K_eta=design.K_eta,
            learn=False,
            gp=paper_gp,
            core=core,
            input_cost=cost,
            clf_row=clf_row,
        )
    if name == "gpas":
        return GpasController(
            design=design.gpas, gp=paper_gp, period=scenario.control_period, core=core
        )
    raise ConfigError(f"controller: {name!r} is not one of {', '.join(CONTROLLERS)}")
