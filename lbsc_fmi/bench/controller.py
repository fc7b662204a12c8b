"""``lbsc-fmi bench controller``: LBSC's cost per step, per QP and per episode on the compiled
core and on the reference core side by side (so their ratio is measured in one run), the
nominal CBF-CLF-QP likewise, and the paper's recipe measured in the same run on the same
scenario.

The paper's recipe (Sec. V-B: scikit-learn GPs "implemented and tuned", CVXOPT for the QP):
per step and per learned channel a ``GaussianProcessRegressor`` with
``ConstantKernel * RBF + WhiteKernel`` refitted from scratch with its L-BFGS optimizer on the
last 30 observations, one prediction, then CVXOPT on the QP with the paper's weights
(K_eps = 1e30, K_eta = 1e20, H = M^-2). It is replayed on the measurements of an LBSC episode,
so both see the same data.
"""

from __future__ import annotations

import contextlib
import statistics
import time
import warnings
from typing import Any

import numpy as np

from lbsc_fmi._blas import blas_limited
from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = ["bench_controller", "paper_recipe_step_times"]


def paper_recipe_step_times(
    trajectory: Trajectory,
    scenario: ScenarioBase,
    binding: ProblemBinding,
    steps: int = 200,
    start: int = 100,
) -> list[float]:
    """Seconds per control step of the paper's recipe, replayed on ``steps`` recorded steps
    (a problem with one controlled input, as the paper's)."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, WhiteKernel
    from sklearn.gaussian_process.kernels import ConstantKernel as C

    try:
        from cvxopt import matrix, solvers
    except ImportError as exc:  # pragma: no cover - optional extra
        raise RuntimeError(
            "the paper-recipe benchmark needs CVXOPT: pip install 'lbsc-fmi[bench]'"
        ) from exc
    from lbsc_fmi.control.constraints import ErrorBound
    from lbsc_fmi.control.problem import model_error
    from lbsc_fmi.master.truth import true_outputs

    solvers.options["show_progress"] = False
    problem = binding.control_problem(scenario)
    if len(problem.input_names) != 1:
        raise ValueError("the paper's recipe is written for one controlled input")
    design = scenario.design
    Y = true_outputs(binding, trajectory)
    T = trajectory["time"]
    U = trajectory[problem.input_names[0]]
    window = design.gp.window
    q = len(problem.channel_names)
    times = []
    for k in range(start, min(start + steps, trajectory.n)):
        t0 = time.perf_counter()
        lo = max(0, k - window + 1)
        feats: list[list[np.ndarray]] = [[] for _ in range(q)]
        errors: list[list[float]] = [[] for _ in range(q)]
        for j in range(lo, k + 1):
            u_prev = np.array([U[j - 1] if j > 0 else 0.0])
            e = model_error(problem, problem.model(Y[j]), Y[j], u_prev)
            for ch, x in enumerate(problem.features(T[j], Y[j])):
                feats[ch].append(x)
                errors[ch].append(float(e[ch]))
        mu, sigma = np.zeros(q), np.zeros(q)
        for ch in range(q):
            X = np.array(feats[ch])
            kernel = C(design.gp.signal_variance) * RBF(
                np.full(X.shape[1], design.gp.length_scale_time)
            ) + WhiteKernel(design.gp.noise_variance)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                gp = GaussianProcessRegressor(kernel, normalize_y=True).fit(X, np.array(errors[ch]))
            m, s = gp.predict(X[-1:], return_std=True)
            mu[ch], sigma[ch] = m[0], s[0]
        model = problem.model(Y[k])
        x = problem.state(Y[k])
        bound = ErrorBound(mu.tolist(), sigma.tolist(), design.gp.c_delta)
        rows = [b.row(x, model, bound) for b in problem.barriers]
        clf = problem.clf.row(x, model, bound)
        # variables (u, eps, eta); the paper's weights, literally
        P = matrix(np.diag([float(problem.H[0, 0]), 2 * design.K_eps, 2 * design.K_eta]))
        linear = matrix(np.zeros(3))
        G = np.array(
            [[r.A[0], -1.0, 0.0] for r in rows]
            + [[clf.A[0], 0.0, -1.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]
        )
        h = np.array([-r.b for r in rows] + [-clf.b, problem.u_max[0], -problem.u_min[0]])
        # the literal QP often fails (SPEC item 4); its cost is what is measured
        with contextlib.suppress(ValueError, ArithmeticError):
            solvers.qp(P, linear, matrix(G), matrix(h))
        times.append(time.perf_counter() - t0)
    return times


#: What ``bench controller`` runs, back to back in every repeat: the default design and the
#: paper's LBSC, and the nominal CBF-CLF-QP (the learning-free path), each on both cores.
VARIANTS = (
    ("lbsc", "compiled"),
    ("lbsc", "reference"),
    ("lbsc-paper", "compiled"),
    ("lbsc-paper", "reference"),
    ("cbf-clf-qp", "compiled"),
    ("cbf-clf-qp", "reference"),
)


def _key(name: str, core: str) -> str:
    return f"{name.replace('-', '_')}_{core}"


def bench_controller(
    repeats: int = 5, problem: str | None = None, recipe: bool = True
) -> dict[str, Any]:
    """Per variant (:data:`VARIANTS`): the median step (controller only), its 99th
    percentile, the median QP and the episode's wall time (master, plant and controller),
    medians over ``repeats`` interleaved rounds, with ranges; then the compiled core's
    speed-up over the reference per controller, as the median and range of the per-round
    ratios (both measured in the same round). ``recipe``: also the paper's recipe."""
    from lbsc_fmi.binding import load_problem
    from lbsc_fmi.binding.session import plant_session
    from lbsc_fmi.control.core import resolve_core
    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.master.cosim import run_episode
    from lbsc_fmi.settings import RunSettings

    resolve_core("compiled")  # a clear error if it is not built
    binding = load_problem(problem)
    scenario = binding.load_scenario()
    steps: dict[tuple[str, str], list[float]] = {v: [] for v in VARIANTS}
    p99: dict[tuple[str, str], list[float]] = {v: [] for v in VARIANTS}
    qps: dict[tuple[str, str], list[float]] = {v: [] for v in VARIANTS}
    episodes: dict[tuple[str, str], list[float]] = {v: [] for v in VARIANTS}
    result = None

    def episode(name: str, core: str) -> Any:
        controller = make_controller(name, scenario, core=core)
        settings = RunSettings(problem=binding.name, core=core)
        return run_episode(scenario, controller, problem=binding, slave=slave, settings=settings)

    with plant_session(2, problem=binding) as slave:
        for variant in VARIANTS:
            episode(*variant)  # warm-up
        for _ in range(max(1, repeats)):
            for variant in VARIANTS:
                t0 = time.perf_counter()
                run = episode(*variant)
                episodes[variant].append(time.perf_counter() - t0)
                times = run.trajectory["step_time_us"]
                steps[variant].append(float(np.median(times)))
                p99[variant].append(float(np.percentile(times, 99)))
                qps[variant].append(float(np.median(run.trajectory["qp_time_us"])))
                if variant == ("lbsc", "reference"):
                    result = run
    figures: dict[str, Any] = {"problem": binding.name, "steps_per_episode": scenario.n_steps}
    for variant in VARIANTS:
        key = _key(*variant)
        figures[f"{key}_step_us_median"] = statistics.median(steps[variant])
        figures[f"{key}_step_us_range"] = _range(steps[variant], "{:.1f}")
        figures[f"{key}_step_us_p99"] = statistics.median(p99[variant])
        figures[f"{key}_qp_us_median"] = statistics.median(qps[variant])
        figures[f"{key}_episode_s_median"] = statistics.median(episodes[variant])
        figures[f"{key}_episode_s_range"] = _range(episodes[variant], "{:.3f}")
    for name in dict.fromkeys(n for n, _ in VARIANTS):
        fast, ref = (name, "compiled"), (name, "reference")
        for label, table in (("step", steps), ("episode", episodes)):
            ratios = [r / c for r, c in zip(table[ref], table[fast], strict=True)]
            key = f"{name.replace('-', '_')}_{label}_speedup"
            figures[key] = statistics.median(ratios)
            figures[f"{key}_range"] = _range(ratios, "{:.2f}")
    if recipe and result is not None:
        with blas_limited():
            recipe_times = paper_recipe_step_times(result.trajectory, scenario, binding)
        recipe_us = statistics.median(recipe_times) * 1e6
        figures["paper_recipe_step_us_median"] = recipe_us
        figures["paper_recipe_steps_measured"] = len(recipe_times)
        figures["speedup_vs_paper_recipe"] = recipe_us / figures["lbsc_compiled_step_us_median"]
        figures["paper_published_step_us"] = 9800.0
        figures["paper_published_qp_us"] = 2450.0
        figures["paper_published_episode_s"] = 49.0
    return figures


def _range(values: list[float], fmt: str) -> str:
    return f"{fmt.format(min(values))}-{fmt.format(max(values))}"
