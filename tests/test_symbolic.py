"""Problems written symbolically (lbsc_fmi.symbolic): derived against the hand-written
derivatives, the same decisions as the hand-written problem (ACC, both cores), the generated C
plain and Python-free, bad models named, and a native FMU of a symbolic problem equal to the
native master on it."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy

from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.control.registry import make_controller
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.controller import export_controller
from lbsc_fmi.master.cosim import run_episode
from lbsc_fmi.problems.acc.symbolic import acc_model, symbolic_acc_problem
from lbsc_fmi.record.schema import RecordSchema
from lbsc_fmi.symbolic import SymbolicBarrier, SymbolicChannel, SymbolicClf, SymbolicModel
from lbsc_fmi.symbolic.codegen import generate_kernel
from lbsc_fmi.symbolic.model import Derived

HERE = Path(__file__).parent
ACC = load_problem("acc")
SYMBOLIC_ACC = dataclasses.replace(ACC, control_problem=symbolic_acc_problem)


def test_the_derivatives_are_the_hand_written_ones() -> None:
    """At random states: the derived Jacobian, barrier gradient and CLF gradient of the
    symbolic ACC equal the built-in problem's closed forms (to rounding)."""
    scenario = ACC.load_scenario()
    hand, derived = ACC.control_problem(scenario), symbolic_acc_problem(scenario)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.uniform([0.0, 5.0, 10.0, 5.0], [500.0, 35.0, 150.0, 35.0])
        np.testing.assert_allclose(derived.f(x), hand.f(x), rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(
            derived.f_jacobian(x), hand.f_jacobian(x), rtol=1e-14, atol=1e-15
        )
        for mine, theirs in ((derived.barriers[0], hand.barriers[0]), (derived.clf, hand.clf)):
            np.testing.assert_allclose(mine.gradient(x), theirs.gradient(x), rtol=1e-14, atol=1e-14)
    y0 = initial_outputs(ACC, scenario)
    np.testing.assert_array_equal(derived.state(y0), hand.state(y0))


@pytest.mark.parametrize("core", ["compiled", "reference"])
def test_the_symbolic_acc_decides_as_the_built_in_one(core: str) -> None:
    """30 s of the published scenario, LBSC with its GP refits and comfort level: the
    decisions of the symbolic problem (compiled: its generated kernel) within 1e-9 of the
    hand-written one's."""
    scenario = ACC.load_scenario().replace(duration=30.0)
    runs = []
    for binding in (ACC, SYMBOLIC_ACC):
        controller = make_controller("lbsc", scenario, core=core)
        runs.append(run_episode(scenario, controller, problem=binding).trajectory)
        kernel = controller.kernel_
        assert (kernel is not None) == (core == "compiled")
    a, b = (np.asarray(r["F_w"][: r.n], dtype=float) for r in runs)
    assert len(a) == len(b) == scenario.n_steps and np.ptp(a) > 100.0
    assert np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a))) < 1e-9
    np.testing.assert_allclose(runs[0]["mu_ego"], runs[1]["mu_ego"], rtol=1e-9, atol=1e-12)


def test_the_generated_kernel_is_plain_c99(tmp_path: Path) -> None:
    """kernel.c compiles alone (with detmath and the contract header), no Python, strict
    warnings; small powers are products and exp/log are detmath's."""
    compiler = shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler")
    scenario = ACC.load_scenario()
    problem = symbolic_acc_problem(scenario)
    header, source = generate_kernel(Derived.of(acc_model(scenario)), "acc_sym", problem.error_map)
    assert "pow(" not in source and "Python.h" not in source
    (tmp_path / "kernel.h").write_text(header)
    (tmp_path / "kernel.c").write_text(source)
    root = HERE.parent / "lbsc_fmi"
    for path in (root / "problems" / "problem_kernel.h", root / "native" / "detmath.h"):
        shutil.copyfile(path, tmp_path / path.name)
    subprocess.run(
        [compiler, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", "kernel.c"],
        cwd=tmp_path,
        check=True,
    )
    t, x = sympy.symbols("t x", real=True)
    y = sympy.Symbol("y", real=True)
    model = SymbolicModel(
        outputs=[y],
        states=[(x, y)],
        time=t,
        f=[-sympy.exp(x) + sympy.log(2 + x**2)],
        g=[1],
        derivative=[0],
        channels=[SymbolicChannel("c", [1.0], [t, x])],
        barriers=[SymbolicBarrier("h", 1 - x)],
        clf=SymbolicClf("V", x**2, 1.0),
        input_name="u",
        u_min=-1.0,
        u_max=1.0,
        H=1.0,
    )
    _, text = generate_kernel(Derived.of(model), "tiny", np.array([[1.0]]))
    assert "lbsc_exp(" in text and "lbsc_log(" in text and "pow(" not in text


def _model(**changes: object) -> SymbolicModel:
    t, x, v, y1, y2 = sympy.symbols("t x v y1 y2", real=True)
    base = {
        "outputs": [y1, y2],
        "states": [(x, y1), (v, y2)],
        "time": t,
        "f": [v, -v],
        "g": [0, 1],
        "derivative": [y2, 0],
        "channels": [SymbolicChannel("c", [0.0, 1.0], [t, v])],
        "barriers": [SymbolicBarrier("h", 10 - x, 2, 1.0, 1.0)],
        "clf": SymbolicClf("V", v**2, 1.0),
        "input_name": "u",
        "u_min": -1.0,
        "u_max": 1.0,
        "H": 1.0,
    }
    return SymbolicModel(**{**base, **changes})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"f": [sympy.Symbol("v", real=True)]}, "f: expected 2 expressions"),
        ({"g": [0, sympy.Symbol("q")]}, r"g\[1\]: depends on \['q'\]"),
        (
            {"barriers": [SymbolicBarrier("h", 10 - sympy.Symbol("v", real=True), 2)]},
            r"barriers.h: declared relative degree 2, but grad h \. g",
        ),
        (
            {"channels": [SymbolicChannel("c", [0.0, 1.0], [sympy.Symbol("v", real=True)])]},
            "the first feature must be the time",
        ),
        (
            {
                "states": [
                    (sympy.Symbol("y1", real=True), sympy.Symbol("y1", real=True)),
                    (sympy.Symbol("v", real=True), sympy.Symbol("y2", real=True)),
                ]
            },
            r"states: \['y1'\] are also outputs",
        ),
        ({"barriers": [SymbolicBarrier("h", 10 - sympy.Symbol("x", real=True), 3)]}, "1 or 2"),
    ],
)
def test_a_bad_model_is_named(changes: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        Derived.of(_model(**changes))


@pytest.mark.parametrize("version", [2, 3])
def test_a_symbolic_problem_exports_a_native_fmu_that_runs_as_the_master(
    tmp_path: Path, version: int
) -> None:
    sys.path.insert(0, str(HERE))
    from test_export_controller import _gauss_seidel

    scenario = SYMBOLIC_ACC.load_scenario().replace(duration=5.0)
    path = export_controller(
        SYMBOLIC_ACC, "lbsc", tmp_path / "c.fmu", scenario=scenario, fmi_version=version,
        runtime="native",
    )  # fmt: skip
    native = run_episode(scenario, make_controller("lbsc", scenario), problem=SYMBOLIC_ACC)
    schema = RecordSchema.of(SYMBOLIC_ACC, SYMBOLIC_ACC.control_problem(scenario))
    expected = native.trajectory.data[: native.trajectory.n, schema.inputs]
    got = _gauss_seidel(SYMBOLIC_ACC, scenario, path, version)
    assert np.ptp(expected) > 100.0
    np.testing.assert_array_equal(got, expected)
