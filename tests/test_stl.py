"""STL requirements: the vectorized robustness against RTAMT's own evaluator (the reference),
the one place the reading differs on purpose, bad formulas as one-line configuration errors,
and the STL twins of the barrier requirements on real campaigns."""

from __future__ import annotations

import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lbsc_fmi import ConfigError
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.settings import RunSettings
from lbsc_fmi.verification.campaign import CampaignOptions, run_campaign
from lbsc_fmi.verification.requirements.catalogue import catalogue_from_dict
from lbsc_fmi.verification.requirements.stl import Robustness, StlError, parse_formula

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import rtamt

H = 0.02
SIGNALS = ("x", "y")
QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"
ROOT = Path(__file__).resolve().parent.parent


def _rtamt(formula: str, data: dict[str, np.ndarray]) -> np.ndarray:
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in data:
        spec.declare_var(name, "float")
    spec.spec = formula
    spec.set_sampling_period(20, "ms", 0.1)
    spec.parse()
    n = len(next(iter(data.values())))
    series = {"time": (np.arange(n) * H).tolist(), **{k: v.tolist() for k, v in data.items()}}
    return np.array([value for _, value in spec.evaluate(series)])


def _ours(formula: str, data: dict[str, np.ndarray]) -> Robustness:
    tree = parse_formula(formula, tuple(data))
    return Robustness(tree, data, H, len(next(iter(data.values()))))


def _bounds(draw: st.DrawFn) -> str:
    lo = draw(st.integers(0, 3))
    hi = lo + draw(st.integers(0, 4))
    return f"[{lo * H:g}:{hi * H:g}]"


@st.composite
def formulas(draw: st.DrawFn, depth: int = 3) -> str:
    """Formulas RTAMT and this evaluator read alike: every operator, bounded future ones."""
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        c = draw(st.sampled_from([-1, -0.5, 0, 0.5, 1]))
        return draw(
            st.sampled_from(
                [f"(x >= {c})", f"(y <= {c})", f"(x - y > {c})", f"(abs(x) < {c} + 1)", "(x == y)"]
            )
        )
    sub = formulas(depth - 1)  # type: ignore[call-arg]
    kind = draw(st.integers(0, 5))
    if kind == 0:
        op = draw(st.sampled_from(["not", "prev", "next"]))
        return f"({op} {draw(sub)})"
    if kind == 1:
        op = draw(st.sampled_from(["rise", "fall"]))
        return f"{op}({draw(sub)})"
    if kind == 2:
        op = draw(st.sampled_from(["and", "or", "implies", "iff", "xor"]))
        if op in ("iff", "xor"):  # of two infinities (empty windows) NaN: see the NaN test
            atom = formulas(0)  # type: ignore[call-arg]
            return f"({draw(atom)} {op} {draw(atom)})"
        return f"({draw(sub)} {op} {draw(sub)})"
    if kind == 3:
        op = draw(st.sampled_from(["always", "eventually", "historically", "once"]))
        return f"({op}{_bounds(draw)} {draw(sub)})"
    if kind == 4:
        op = draw(st.sampled_from(["until", "since"]))
        return f"({draw(sub)} {op}{_bounds(draw)} {draw(sub)})"
    op = draw(st.sampled_from(["historically", "once"]))
    return f"({op} {draw(sub)})"  # unbounded past


def _signal(n: int) -> st.SearchStrategy[np.ndarray]:
    # halves: exact ties between samples and with the constants, both happen
    return st.lists(st.integers(-4, 4).map(lambda k: k / 2), min_size=n, max_size=n).map(np.array)


@st.composite
def runs(draw: st.DrawFn) -> dict[str, np.ndarray]:
    n = draw(st.integers(2, 30))  # RTAMT cannot evaluate a single sample
    return {name: draw(_signal(n)) for name in SIGNALS}


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(formula=formulas(), data=runs())
def test_robustness_equals_rtamt_at_every_sample(formula, data):
    expected = _rtamt(formula, data)
    got = _ours(formula, data).signal(parse_formula(formula, SIGNALS))
    assert np.array_equal(got, expected), (formula, got, expected)


@settings(max_examples=100, deadline=None)
@given(data=runs(), c=st.sampled_from([-1.0, 0.0, 0.5]))
def test_unbounded_always_judges_the_samples_the_record_decides(data, c):
    # with an operand that looks 4 samples ahead: RTAMT's always[0:T-H] on the same record
    formula = f"always ((x >= {c}) implies eventually[0:0.08] (y >= {c}))"
    n = len(data["x"])
    rob = _ours(formula, data)
    assert rob.ahead() == 4
    if n > 4:
        bounded = f"always[0:{(n - 5) * H:g}] ((x >= {c}) implies eventually[0:0.08] (y >= {c}))"
        assert rob.at_start == _rtamt(bounded, data)[0]
    else:
        assert rob.at_start == np.inf  # no sample decided: the monitor says "does not apply"


def test_an_undefined_robustness_is_an_error_not_a_margin():
    # iff of two empty windows (nothing before the first sample) is inf - inf: NaN, as in
    # RTAMT; a NaN compares as no violation, so the monitor refuses it instead of passing
    from lbsc_fmi.experiments import simulate
    from lbsc_fmi.problems.ccc import binding, paper_scenario
    from lbsc_fmi.verification.requirements.monitors import MonitorContext
    from lbsc_fmi.verification.requirements.monitors.temporal import KINDS, StlParams

    formula = "(prev (v4 >= 0)) iff (prev (v4 >= 1))"
    rob = _ours(formula.replace("v4", "x"), {"x": np.zeros(2)})
    assert np.isnan(rob.at_start)
    ccc, scenario = binding(), paper_scenario().replace(duration=0.1, phases=())
    result, _ = simulate(scenario, "cbf-clf-qp", problem=ccc)
    context = MonitorContext(ccc, scenario, result.trajectory, "STL-X")
    (stl,) = KINDS
    with pytest.raises(StlError, match=r"STL-X: the robustness at t = 0 is undefined \(NaN\)"):
        stl.monitor(StlParams(formula), context)


def test_the_deciding_sample():
    x = np.array([3.0, 2.0, -1.0, 0.5, -0.5])
    rob = _ours("always (x >= 0)", {"x": x})
    assert rob.at_start == -1.0 and rob.decided_at() == 2
    y = np.array([0.0, 0.0, 0.0, 5.0, 0.0])
    formula = "always[0:0.04] ((x <= 0) implies eventually[0:0.04] (y >= 1))"
    # x > 0 at sample 0 decides it there: implies = max(x, best y - 1 ahead) = max(3, -1)
    rob = _ours(formula, {"x": x, "y": y})
    assert rob.at_start == 3.0 and rob.decided_at() == 0
    # with x = 9 there, sample 1 is the least (max(2, 4)), decided by y = 5 at sample 3
    rob = _ours(formula, {"x": np.array([9.0, 2.0, -1.0, 0.5, -0.5]), "y": y})
    assert rob.at_start == 4.0 and rob.decided_at() == 3


@pytest.mark.parametrize(
    ("formula", "message"),
    [
        ("always (true_h1 >= ", r"syntax error at line 1, column 20"),
        ("always (headwey >= 0)", r"unknown signal 'headwey'; the run has: F1, F2, .* v5"),
        ("eventually (headway >= 30)", r"unbounded 'eventually' cannot be decided on a finite"),
        ("(v4 > 0) until (headway >= 30)", r"unbounded 'until' cannot be decided"),
        ("always[2:1] (headway >= 30)", r"need 0 <= lower <= upper"),
        ("always[0:0.03] (headway >= 30)", r"\[0:0.03\] s are not whole numbers of the .* 0.02 s"),
        ("", r"the formula is empty"),
    ],
)
def test_a_bad_formula_is_refused_at_load_naming_the_requirement(formula, message, tmp_path):
    ccc = load_problem("ccc")
    data = tomllib.loads(ccc.catalogue.read_text())
    stl = next(r for r in data["requirement"] if r["id"] == "STL-RECOVER")
    stl["formula"] = formula
    with pytest.raises(ConfigError, match=r"my\.toml: requirement\[\d+\] \(STL-RECOVER\)") as e:
        catalogue_from_dict(data, ccc, "my.toml")
    assert e.match(message)
    assert "\n" not in str(e.value)


def test_a_bad_formula_is_one_line_and_exit_2(tmp_path):
    text = (ROOT / "verification" / "ccc" / "requirements.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('formula = "always (true_h1 >= 0)"', 'formula = "always (h >= "'))
    run = subprocess.run(
        [sys.executable, "-m", "lbsc_fmi.cli", "verify", "--controller", "lbsc", "--catalogue",
         str(bad), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "(STL-H1)" in lines[0]
    assert "syntax error at line 1, column 14" in lines[0] and "Traceback" not in run.stderr


def test_a_formula_longer_than_the_run_does_not_apply():
    tree = parse_formula("always[0:0.1] (x >= 0)", ("x",))
    assert Robustness(tree, {"x": np.zeros(5)}, H, 5).ahead() == 5  # needs 6 samples
    with pytest.raises(StlError, match="not whole numbers of the record's period"):
        Robustness(
            parse_formula("always[0:0.03] (x >= 0)", ("x",)), {"x": np.zeros(9)}, H, 9
        ).ahead()


@pytest.mark.parametrize(
    ("problem", "barrier", "twin", "controller", "duration"),
    [("ccc", "SAF-H1", "STL-H1", "cbf-clf-qp", 20.0), ("acc", "SAF-H", "STL-H", "lbsc", 30.0)],
)
def test_the_stl_twin_of_the_barrier_requirement_on_a_50_scenario_campaign(
    tmp_path, problem, barrier, twin, controller, duration
):
    binding = load_problem(problem)
    report = run_campaign(
        CampaignOptions(
            controller=controller,
            out=tmp_path / "campaign",
            examples=50,
            workers=2,
            duration=duration,
            compare=False,
            progress=False,
            settings=RunSettings(problem=problem),
        )
    )
    judged = [o for o in report.scenarios if o.margins.get(barrier) is not None]
    assert len(judged) == 50 and binding.name == problem
    worst = min(o.margins[barrier] for o in judged)
    assert abs(min(o.margins[twin] for o in judged) - worst) <= 1e-9
    assert all(abs(o.margins[twin] - o.margins[barrier]) <= 1e-9 for o in judged)
    assert [o.verdicts[twin] for o in judged] == [o.verdicts[barrier] for o in judged]
    rows = {r.id: r for r in report.requirements}
    assert rows[twin].verdict == rows[barrier].verdict  # the same statistical rule
