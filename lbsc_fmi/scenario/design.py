"""The controller design numbers a scenario states: the ones the paper gives and those it leaves
open. Shared by every problem; a problem adds its own references (e.g. a desired speed) by
subclassing :class:`ControllerDesign`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from lbsc_fmi.schema import spec

__all__ = ["ControllerDesign", "GpDesign", "GpasDesign"]


@dataclass(frozen=True)
class GpDesign:
    """GP model-error learner (paper: T_s = 30 observations at 50 Hz, c_delta = 3).

    Kernel: signal_variance * ARD-RBF over each learned channel's features (the problem names
    them; the first is time, the others velocities) plus white noise, prior mean = window
    mean. The band is the predictive one, mu +- c_delta sqrt(sigma_latent^2 + noise_variance)
    (what scikit-learn's predict gives with a WhiteKernel). Hyper-parameters are refitted by
    marginal likelihood when the window first fills, every ``refit_every`` steps, and at once
    when the newest observation falls outside the band (``surprise_refit``: a change of the
    road or plant).
    """

    window: int = spec(30, ge=2)
    c_delta: float = spec(3.0, ge=0.0)
    signal_variance: float = spec(1.0, unit="m2/s4", gt=0.0)
    length_scale_time: float = spec(0.5, unit="s", gt=0.0)
    length_scale_velocity: float = spec(2.0, unit="m/s", gt=0.0)
    noise_variance: float = spec(1e-4, unit="m2/s4", gt=0.0)
    noise_variance_min: float = spec(1e-6, unit="m2/s4", gt=0.0, doc="lower bound of the refit")
    length_scale_min: float = spec(
        0.1, gt=0.0, doc="lower bound of every length scale (s, m/s): no faster than 5 samples"
    )
    surprise_refit: bool = spec(True, doc="refit at once when an observation leaves the band")
    refit_every: int = spec(
        1000, ge=0, doc="steps between periodic marginal-likelihood refits (0: never)"
    )
    refit_max_iter: int = spec(10, ge=1)
    refit_max_evaluations: int = spec(
        20,
        ge=1,
        doc="objective evaluations after which a refit stops when its iteration ends "
        "(L-BFGS-B's maxfun): with refit_max_line_search, a refit's worst case",
    )
    refit_max_line_search: int = spec(
        20,
        ge=1,
        doc="line-search steps per refit iteration (L-BFGS-B's maxls; a longer one "
        "ends the refit at its last iterate)",
    )
    refits_per_step: int = spec(
        1,
        ge=0,
        doc="at most this many channels refit in one control step; the others wait for the "
        "next steps, owed ones first (0: no limit; lbsc_fmi.control.refit_budget)",
    )
    sensor_noise_aware: bool = spec(
        False,
        doc="lbsc: bound each channel's noise variance below by the measurement noise the "
        "problem states, propagated to the channel's target (first order, at the start)",
    )
    refit_time_limit: float | None = spec(
        None,
        unit="s",
        gt=0.0,
        doc="stop a refit at its best iterate after this long; makes runs depend on timing, "
        "so replays and shrinking are no longer exact (off by default)",
    )


@dataclass(frozen=True)
class GpasDesign:
    """GP-based adaptive-sampling MPC with the cross-entropy method (paper baseline)."""

    horizon: int = spec(20, ge=1, doc="prediction steps")
    step: float = spec(0.1, unit="s", gt=0.0, doc="prediction step")
    samples: int = spec(64, ge=4)
    iterations: int = spec(3, ge=1)
    elite_fraction: float = spec(0.125, gt=0.0, le=1.0)
    tracking_weight: float = spec(1.0, ge=0.0)
    barrier_weight: float = spec(100.0, ge=0.0, doc="weight of squared barrier violation")
    smoothness_weight: float = spec(0.05, ge=0.0)
    seed: int = spec(0, ge=0)


@dataclass(frozen=True)
class ControllerDesign:
    """Gains and weights of the controllers (every problem's)."""

    clf_rate: float = spec(0.6, unit="1/s", gt=0.0, doc="c in V' + c V <= eta")
    cbf_alpha1: float = spec(0.3, unit="1/s", gt=0.0, doc="inner gain: psi = h' + alpha1 h")
    cbf_alpha2: float = spec(
        5.0, unit="1/s", gt=0.0, doc="outer class-K gain: psi' + alpha2 psi >= 0"
    )
    K_eps: float = spec(1e30, gt=0.0, doc="safety slack weight")
    K_eta: float = spec(1e20, gt=0.0, doc="stability slack weight")
    K_equal: float = spec(1e30, gt=0.0, doc="both slack weights of LBSC-N")
    input_rate_max: float | None = spec(
        None,
        gt=0.0,
        doc="lbsc's comfort level: each input moves by at most this much per second (in the "
        "input's unit per s) unless safety needs more; none: the paper's formulation",
    )
    accel_max: float | None = spec(
        None,
        unit="m/s2",
        gt=0.0,
        omit_default=True,
        doc="lbsc's comfort level: each learned channel's predicted acceleration (the nominal "
        "model plus the GP's mean error) stays at or below this unless safety needs more; in "
        "the learned error's unit (an acceleration), so it bounds what the ride-comfort "
        "requirement judges and follows a mass or resistance the model has wrong; none: no "
        "bound",
    )
    decel_max: float | None = spec(
        None,
        unit="m/s2",
        gt=0.0,
        omit_default=True,
        doc="lbsc's comfort level: the same for braking (the predicted acceleration stays at "
        "or above -decel_max unless safety needs more); none: no bound",
    )
    clf_smoothing: float | None = spec(
        None,
        gt=0.0,
        doc="lbsc: rounds the kink of the robust CLF row's |L_sigma V| term over this width "
        "(in L_sigma V's unit): the stability row no longer makes the input switch as the "
        "tracking error changes sign; none: the paper's |.|",
    )
    input_cost: tuple[float, ...] | None = spec(
        None,
        gt=0.0,
        doc="the diagonal of H in the QP's input cost 1/2 (u - u_ref)' H (u - u_ref), one "
        "per input (in 1/input-unit^2); none: the problem's H",
    )
    clf_row: bool = spec(
        True,
        omit_default=True,
        doc="false: leave the CLF row out of the QP (a pure safety filter of the reference "
        "input: u = u_ref unless a barrier or bound needs otherwise)",
    )
    barrier_margins: dict[str, float] = spec(  # noqa: RUF009 (spec returns a field)
        default_factory=dict,
        doc="lbsc: per barrier name, a margin in the barrier's unit its row keeps (h >= margin "
        "instead of h >= 0), e.g. the distance stale V2V data can hide; lbsc-paper ignores it",
    )
    gp: GpDesign = dataclasses.field(default_factory=GpDesign)
    gpas: GpasDesign = dataclasses.field(default_factory=GpasDesign)
