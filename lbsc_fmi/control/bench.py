"""``lbsc-fmi bench controller``: LBSC's cost per step, per QP and per episode, and the paper's
recipe measured in the same run on the same scenario.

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
from threadpoolctl import threadpool_limits

__all__ = ["bench_controller", "paper_recipe_step_times"]


def paper_recipe_step_times(
    trajectory: Any, scenario: Any, steps: int = 200, start: int = 100
) -> list[float]:
    """Seconds per control step of the paper's recipe, replayed on ``steps`` recorded steps."""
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
    from lbsc_fmi.control.ccc import CccProblem
    from lbsc_fmi.control.constraints import ErrorBound
    from lbsc_fmi.control.problem import model_error
    from lbsc_fmi.plant.parameters import OUTPUTS

    solvers.options["show_progress"] = False
    problem = CccProblem(scenario)
    design = scenario.design
    cols = [trajectory.index[name] for name in OUTPUTS]
    Y = trajectory.data[: trajectory.n][:, cols]
    T = trajectory["time"]
    U = trajectory["u4"]
    window = design.gp.window
    times = []
    for k in range(start, min(start + steps, trajectory.n)):
        t0 = time.perf_counter()
        lo = max(0, k - window + 1)
        feats: list[list[np.ndarray]] = [[], []]
        errors: list[list[float]] = [[], []]
        for j in range(lo, k + 1):
            u_prev = np.array([U[j - 1] if j > 0 else 0.0])
            e = model_error(problem, problem.model(Y[j]), Y[j], u_prev)
            for ch, x in enumerate(problem.features(T[j], Y[j])):
                feats[ch].append(x)
                errors[ch].append(float(e[ch]))
        mu, sigma = np.zeros(2), np.zeros(2)
        for ch in range(2):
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
        q = matrix(np.zeros(3))
        G = np.array(
            [[r.A[0], -1.0, 0.0] for r in rows]
            + [[clf.A[0], 0.0, -1.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]
        )
        h = np.array([-r.b for r in rows] + [-clf.b, problem.u_max[0], -problem.u_min[0]])
        # the literal QP often fails (SPEC item 4); its cost is what is measured
        with contextlib.suppress(ValueError, ArithmeticError):
            solvers.qp(P, q, matrix(G), matrix(h))
        times.append(time.perf_counter() - t0)
    return times


def bench_controller(repeats: int = 5) -> dict[str, Any]:
    from lbsc_fmi.control.registry import make_controller
    from lbsc_fmi.master.cosim import plant_session, run_episode
    from lbsc_fmi.scenario.model import paper_scenario

    scenario = paper_scenario()
    episodes, step_medians, qp_medians = [], [], []
    result = None
    with plant_session(2) as slave:
        run_episode(scenario, make_controller("lbsc", scenario), slave=slave)  # warm-up
        for _ in range(max(1, repeats)):
            t0 = time.perf_counter()
            result = run_episode(scenario, make_controller("lbsc", scenario), slave=slave)
            episodes.append(time.perf_counter() - t0)
            step_medians.append(float(np.median(result.trajectory["step_time_us"])))
            qp_medians.append(float(np.median(result.trajectory["qp_time_us"])))
    assert result is not None
    with threadpool_limits(limits=1, user_api="blas"):
        recipe = paper_recipe_step_times(result.trajectory, scenario)
    recipe_us = statistics.median(recipe) * 1e6
    lbsc_us = statistics.median(step_medians)
    return {
        "lbsc_step_us_median": lbsc_us,
        "lbsc_step_us_p99": float(np.percentile(result.trajectory["step_time_us"], 99)),
        "qp_us_median": statistics.median(qp_medians),
        "episode_s_median": statistics.median(episodes),
        "paper_recipe_step_us_median": recipe_us,
        "paper_recipe_steps_measured": len(recipe),
        "speedup_vs_paper_recipe": recipe_us / lbsc_us,
        "paper_published_step_us": 9800.0,
        "paper_published_qp_us": 2450.0,
        "paper_published_episode_s": 49.0,
    }
