"""The compiled scalar QP (lbsc_fmi/control/qp/_cscalar.c) against the reference closed form.

Both cores solve the same m = 1 problems: u, the slacks, the status, n_levels, n_solves and
fast_path agree (u and slacks to 1e-9 relative plus a tiny absolute term; on x86-64 they are
bit for bit the same, which the seeded test checks). The problems cover 1-4 groups of 0-4
rows, weights from equal to 1e30 apart, explicit priorities, zero slopes, duplicate rows and
ties, feasible and infeasible all-hard problems (fast path or not), magnitudes from 1e-200 to
1e200 (sums that overflow fall back to the reference), and bounds not symmetric about 0.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
import platform
import shutil
import struct
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lbsc_fmi.control.qp import PriorityQP, QPResult, _cscalar
from lbsc_fmi.control.qp.compiled import CompiledScalar
from lbsc_fmi.control.qp.config import ScaledQP
from lbsc_fmi.errors import ConfigError

M = 1650.0


@st.composite
def problems(draw: st.DrawFn) -> dict:
    ng = draw(st.integers(1, 4))
    mag = 10 ** draw(st.floats(-3.0, 4.0))
    shape = draw(st.sampled_from(["symmetric", "offset", "positive"]))
    if shape == "symmetric":
        lo, hi = -mag, mag
    elif shape == "offset":
        lo, hi = -mag * draw(st.floats(0.01, 2.0)), mag * draw(st.floats(0.01, 2.0))
    else:
        lo = mag * draw(st.floats(0.0, 1.0))
        hi = lo + mag * draw(st.floats(0.01, 2.0))
    H = 10 ** draw(st.floats(-8.0, 3.0))
    wkind = draw(st.sampled_from(["equal", "spread", "paper", "close"]))
    base = 10 ** draw(st.floats(-3.0, 30.0))
    if wkind == "equal":
        weights = [base] * ng
    elif wkind == "spread":
        weights = [10 ** draw(st.floats(-3.0, 30.0)) for _ in range(ng)]
    elif wkind == "paper":
        weights = [1e30, 1e20, 1e10, 1.0][:ng]
    else:
        weights = [base * (1.0 + draw(st.floats(0.0, 1e-6))) for _ in range(ng)]
    priorities = None
    if draw(st.booleans()):
        priorities = [draw(st.integers(0, 2)) for _ in range(ng)]
    feasible = draw(st.booleans())  # all rows hold at u_f (the fast path's all-hard QP)
    u_f = lo + (hi - lo) * draw(st.floats(0.0, 1.0))
    log_scale = st.floats(-200.0, 200.0) if draw(st.integers(0, 9)) == 0 else st.floats(-6.0, 3.0)
    counts: list[int] = []
    al: list[float] = []
    bl: list[float] = []
    for _ in range(ng):
        k = draw(st.integers(0 if draw(st.integers(0, 9)) == 0 else 1, 4))
        scale = 10 ** draw(log_scale)
        for i in range(k):
            if i > 0 and draw(st.integers(0, 5)) == 0:  # a duplicate row (ties)
                al.append(al[-1])
                bl.append(bl[-1])
                continue
            sign = draw(st.sampled_from([-1.0, 1.0]))
            a = 0.0 if draw(st.integers(0, 6)) == 0 else sign * scale * draw(st.floats(1e-3, 1.0))
            if feasible:
                root = u_f
                b = -a * root - abs(a) * (hi - lo) * draw(st.floats(0.0, 0.5))
                if a == 0.0:
                    b = -scale * draw(st.floats(0.0, 1.0))
            else:
                root = lo + (hi - lo) * draw(st.sampled_from([0.0, 1.0, 0.5, -0.3, 1.3, 0.25]))
                b = -a * root if a else scale * (hi - lo) * draw(st.floats(-1.0, 1.0))
            al.append(a)
            bl.append(b)
        counts.append(k)
    return {
        "lo": lo,
        "hi": hi,
        "H": H,
        "weights": weights,
        "priorities": priorities,
        "al": al,
        "bl": bl,
        "counts": tuple(counts),
    }


def _qp(p: dict, core: str) -> PriorityQP:
    groups = [(f"g{j}", w) for j, w in enumerate(p["weights"])]
    return PriorityQP(groups, p["H"], p["lo"], p["hi"], priorities=p["priorities"], core=core)


def _rows(p: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    out, i = [], 0
    for k in p["counts"]:
        out.append((np.array(p["al"][i : i + k]).reshape(-1, 1), np.array(p["bl"][i : i + k])))
        i += k
    return out


def _close(x: float, y: float) -> bool:
    return x == y or abs(x - y) <= 1e-9 * max(abs(x), abs(y)) + 1e-300


def assert_agree(got: QPResult, want: QPResult) -> None:
    assert got.status == want.status, (got, want)
    assert (got.n_levels, got.n_solves, got.fast_path) == (
        want.n_levels,
        want.n_solves,
        want.fast_path,
    ), (got, want)
    assert got.group_names == want.group_names
    assert got.u.shape == want.u.shape == (1,)
    assert _close(float(got.u[0]), float(want.u[0])), (got, want)
    assert len(got.slacks) == len(want.slacks)
    for s, t in zip(got.slacks, want.slacks, strict=True):
        assert _close(s, t) or (math.isnan(s) and math.isnan(t)), (got, want)
    J, K = got.objective, want.objective
    assert J == K or (math.isnan(J) and math.isnan(K)) or _close(J, K), (got, want)


@settings(
    max_examples=3000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(p=problems())
def test_compiled_agrees_with_reference(p: dict) -> None:
    ref, comp = _qp(p, "reference"), _qp(p, "compiled")
    want = ref.solve(_rows(p))
    assert_agree(comp.solve(_rows(p)), want)
    assert_agree(comp.solve_scalar(p["al"], p["bl"], p["counts"], None), want)
    assert_agree(ref.solve_scalar(p["al"], p["bl"], p["counts"], None), want)


def _seeded(rng: np.random.Generator) -> dict:
    ng = int(rng.integers(1, 5))
    lo, hi = -rng.uniform(0.1, 2.0) * 4000.0, rng.uniform(0.1, 2.0) * 4000.0
    counts = tuple(int(k) for k in rng.integers(1, 5, size=ng))
    n = sum(counts)
    a = rng.normal(size=n) * 10 ** rng.uniform(-1.0, 1.0) / M
    a[rng.uniform(size=n) < 0.15] = 0.0
    b = -a * rng.uniform(1.5 * lo, 1.5 * hi, size=n) + 1e-3 * rng.normal(size=n)
    weights = [1e30, 1e20, 1e10, 1.0][:ng] if rng.uniform() < 0.5 else [1e30] * ng
    priorities = [int(x) for x in rng.integers(0, 3, size=ng)] if rng.uniform() < 0.3 else None
    return {
        "lo": lo,
        "hi": hi,
        "H": 1.0 / M**2,
        "weights": weights,
        "priorities": priorities,
        "al": a.tolist(),
        "bl": b.tolist(),
        "counts": counts,
    }


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="bit identity: x86-64")
def test_bit_identical_on_seeded_problems() -> None:
    """On x86-64 (no FMA contraction) the port is exact: u, slacks and objective to the bit,
    over every branch (fast path, strict and weighted levels, priorities)."""
    rng = np.random.default_rng(7)
    fast = levels = 0
    for _ in range(2000):
        p = _seeded(rng)
        want = _qp(p, "reference").solve_scalar(p["al"], p["bl"], p["counts"], None)
        got = _qp(p, "compiled").solve_scalar(p["al"], p["bl"], p["counts"], None)
        assert got == want or (got.u == want.u and got.slacks == want.slacks), (p, got, want)
        assert got.objective == want.objective and got.n_levels == want.n_levels
        fast += got.fast_path
        levels += got.n_levels > 1
    assert fast > 100 and levels > 100  # both paths were exercised


def test_lbsc_shapes_agree_and_take_both_paths() -> None:
    """The controller's problems: safety(2)/stability(1) with 1e30/1e20, and strict
    safety(2)/input_rate(2)/stability(1); fast path and level-by-level data."""
    H, lo, hi = [[1.0 / M**2]], [-8000.0], [4000.0]
    weighted = [
        PriorityQP.from_weights(1e30, 1e20, H, lo, hi, core=c) for c in ("reference", "compiled")
    ]
    levels = [[("safety", 1e30)], [("input_rate", 1e25)], [("stability", 1e20)]]
    strict = [
        PriorityQP.from_priorities(levels, H, lo, hi, core=c) for c in ("reference", "compiled")
    ]
    s = [-1.0 / M, 1.0 / M]
    cases = [
        (weighted, [*s, 5.0 / M], [1000.0 / M, -3000.0 / M, -5.0 * 2000.0 / M], (2, 1), True),
        (weighted, [*s, 5.0 / M], [1000.0 / M, -3000.0 / M, 5.0 * 2000.0 / M], (2, 1), False),
        (
            strict,
            [*s, 1.0, -1.0, 5.0 / M],
            [1e3 / M, -3e3 / M, -2500.0, 500.0, -1e4 / M],
            (2, 2, 1),
            True,
        ),
        (
            strict,
            [*s, 1.0, -1.0, 5.0 / M],
            [1e3 / M, -3e3 / M, -1200.0, 500.0, 1e4 / M],
            (2, 2, 1),
            False,
        ),
    ]
    for (ref, comp), al, bl, counts, fast in cases:
        want = ref.solve_scalar(al, bl, counts, 0.0)
        got = comp.solve_scalar(al, bl, counts, 0.0)
        assert want.fast_path is fast and want.ok
        assert_agree(got, want)
        assert got.u[0] == want.u[0] and got.slacks == want.slacks


def test_solve_scalar_is_solve_with_flat_rows() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        p = _seeded(rng)
        for core in ("reference", "compiled"):
            qp = _qp(p, core)
            assert qp.solve_scalar(p["al"], p["bl"], p["counts"], None) == qp.solve(_rows(p))


def test_not_handled_falls_back_to_reference() -> None:
    """Non-finite data (invalid-data with the projected fallback) and sums that overflow
    (quadprog stages) are not handled in C: the wrapper returns None, the reference runs."""
    qp = PriorityQP.from_weights(1e30, 1e20, 1.0 / M**2, -8000.0, 4000.0, core="compiled")
    kernel = CompiledScalar(qp._data)
    al, bl = [-1.0 / M, 1.0 / M, 5.0 / M], [1e3 / M, -3e3 / M, math.nan]
    assert kernel.solve(al, bl, (2, 1)) is None
    res = qp.solve_scalar(al, bl, (2, 1), 5000.0)
    assert res.status == "invalid-data" and res.u[0] == 4000.0 and "stability" in res.message
    big = [1e305, -1e305, 1e296]  # norms in v (times D = 6000) overflow
    assert kernel.solve(big, [3e304, 2e304, 5e304], (3, 0)) is None
    ref = PriorityQP.from_weights(1e30, 1e20, 1.0 / M**2, -8000.0, 4000.0)
    want = ref.solve_scalar(big, [3e304, 2e304, 5e304], (3, 0), None)
    got = qp.solve_scalar(big, [3e304, 2e304, 5e304], (3, 0), None)
    assert got == want  # whatever the reference makes of it (here: solver-failed)


def test_compiled_core_other_paths_and_h_update() -> None:
    """m > 1 and scalar_exact=False run the reference on the compiled core; a new H per
    call rebuilds the C data."""
    rows2 = [(np.array([[1.0, 0.5]]), np.array([0.3])), (np.array([[0.2, -1.0]]), np.array([0.1]))]
    ref = PriorityQP([("a", 1.0), ("b", 2.0)], np.eye(2), [-1.0, -1.0], [1.0, 1.0])
    comp = PriorityQP(
        [("a", 1.0), ("b", 2.0)], np.eye(2), [-1.0, -1.0], [1.0, 1.0], core="compiled"
    )
    got, want = comp.solve(rows2), ref.solve(rows2)
    assert comp.core == "compiled" and np.array_equal(got.u, want.u)
    assert dataclasses.replace(got, u=want.u) == want
    rows: list[tuple[Any, Any]] = [
        (np.array([-1.0 / M, 1.0 / M]), np.array([1e3 / M, -3e3 / M])),
        ([0.0], [-1.0]),
    ]
    q = [
        PriorityQP.from_weights(1e30, 1e30, 1.0 / M**2, -8000.0, 4000.0, core=c)
        for c in ("reference", "compiled")
    ]
    for H in (2.0 / M**2, 1e-3):
        assert q[1].solve(rows, H=H) == q[0].solve(rows, H=H)
    slow = PriorityQP.from_weights(
        1e30, 1e20, 1.0 / M**2, -8000.0, 4000.0, scalar_exact=False, core="compiled"
    )
    assert slow.solve(rows).n_solves > 0


@pytest.mark.parametrize("core", ["reference", "compiled"])
def test_solve_scalar_bad_arguments_name_them(core: str) -> None:
    qp = PriorityQP.from_weights(1e30, 1e20, 1.0 / M**2, -8000.0, 4000.0, core=core)
    with pytest.raises(ConfigError, match="counts"):
        qp.solve_scalar([1.0], [1.0], (1,), None)
    with pytest.raises(ConfigError, match="counts"):
        qp.solve_scalar([1.0], [1.0], (2, -1), None)
    with pytest.raises(ConfigError, match="counts"):
        qp.solve_scalar([1.0], [1.0], 3, None)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="al, bl"):
        qp.solve_scalar([1.0, 2.0], [1.0], (1, 1), None)
    with pytest.raises(ConfigError, match=r"bl\[1\]"):
        qp.solve_scalar([1.0, 2.0], [1.0, "x"], (1, 1), None)  # type: ignore[list-item]
    m2 = PriorityQP([("a", 1.0)], np.eye(2), [-1.0, -1.0], [1.0, 1.0], core=core)
    with pytest.raises(ConfigError, match="m = 1"):
        m2.solve_scalar([1.0], [1.0], (1,), None)


def test_core_argument_is_checked() -> None:
    with pytest.raises(ConfigError, match="core"):
        PriorityQP([("a", 1.0)], 1.0, -1.0, 1.0, core="fast")
    with pytest.raises(ConfigError, match="core"):
        PriorityQP([("a", 1.0)], 1.0, -1.0, 1.0, core=3)  # type: ignore[arg-type]
    assert PriorityQP([("a", 1.0)], 1.0, -1.0, 1.0).core == "reference"
    assert PriorityQP([("a", 1.0)], 1.0, -1.0, 1.0, core=None).core == "compiled"


def test_compiled_qp_pickles_and_copies() -> None:
    """A PriorityQP on the compiled core goes to worker processes like the reference one:
    pickling rebuilds the C object from the problem data."""
    qp = PriorityQP.from_weights(1e30, 1e20, 1.0 / M**2, -8000.0, 4000.0, core="compiled")
    al, bl = [-1.0 / M, 1.0 / M, 5.0 / M], [1e3 / M, -3e3 / M, 1e4 / M]
    want = qp.solve_scalar(al, bl, (2, 1), None)
    for other in (pickle.loads(pickle.dumps(qp)), copy.deepcopy(qp)):
        assert other.core == "compiled" and other.solve_scalar(al, bl, (2, 1), None) == want


# --------------------------------------------------------------------- the reference input u_ref


def _u_ref(p: dict, x: float) -> float:
    """A reference input from x in [0, 1]: inside the box for x <= 0.5, else up to 10 box
    widths below or above it."""
    lo, hi = p["lo"], p["hi"]
    if x <= 0.5:
        return lo + (hi - lo) * 2.0 * x
    out = (hi - lo) * 10 ** (8.0 * (x - 0.5) - 3.0)
    return lo - out if x < 0.75 else hi + out


@settings(
    max_examples=500,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(p=problems(), x=st.floats(0.0, 1.0))
def test_compiled_agrees_with_reference_with_u_ref(p: dict, x: float) -> None:
    """Any u_ref (inside the box, far outside): the same results on both cores, ``traded``
    included; to the bit on x86-64."""
    u_ref = _u_ref(p, x)
    ref, comp = _qp(p, "reference"), _qp(p, "compiled")
    want = ref.solve(_rows(p), u_ref=u_ref)
    for got in (
        comp.solve(_rows(p), u_ref=u_ref),
        comp.solve_scalar(p["al"], p["bl"], p["counts"], None, u_ref),
        ref.solve_scalar(p["al"], p["bl"], p["counts"], None, u_ref),
    ):
        assert_agree(got, want)
        assert got.traded == want.traded
        if platform.machine() in ("x86_64", "AMD64"):
            assert got == want, (got, want)


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="bit identity: x86-64")
def test_bit_identical_with_u_ref_on_seeded_problems() -> None:
    """The seeded problems with a u_ref inside or outside the box, and with weights that
    compete with the input cost (so that groups are traded): every field to the bit."""
    rng = np.random.default_rng(41)
    fast = traded = outside = 0
    for i in range(2000):
        p = _seeded(rng)
        if i % 3 == 0:  # CBF-CLF-Helper's stability weight: comparable with H D^2
            p["weights"] = [1e30, *([0.01] * (len(p["weights"]) - 1))]
        u_ref = _u_ref(p, float(rng.uniform()))
        want = _qp(p, "reference").solve_scalar(p["al"], p["bl"], p["counts"], None, u_ref)
        got = _qp(p, "compiled").solve_scalar(p["al"], p["bl"], p["counts"], None, u_ref)
        assert got == want, (p, u_ref, got, want)
        assert np.float64(got.objective).tobytes() == np.float64(want.objective).tobytes()
        fast += got.fast_path
        traded += got.traded != 0
        outside += not p["lo"] <= u_ref <= p["hi"]
    assert fast > 100 and traded > 100 and outside > 500  # every path was exercised


def test_traded_beyond_64_groups_falls_back_to_reference() -> None:
    """70 groups in the input cost's level: the C mask has 64 bits, so the call goes to the
    reference, whose Python int holds every bit."""
    groups = [(f"g{j}", 1.0) for j in range(70)]
    al, bl, counts = [1.0] * 70, [0.5 + 1e-3 * j for j in range(70)], (1,) * 70
    comp = PriorityQP(groups, 1.0, -1.0, 1.0, core="compiled")
    ref = PriorityQP(groups, 1.0, -1.0, 1.0)
    assert CompiledScalar(comp._data).solve(al, bl, counts, 0.25) is None
    got = comp.solve_scalar(al, bl, counts, None, 0.25)
    assert got == ref.solve_scalar(al, bl, counts, None, 0.25)
    assert got.traded == (1 << 70) - 1


# --------------------------------------------------------------------- the plain C solver


_FIELDS = (
    "D0",
    "mid0",
    "has_mid",
    "lo0",
    "hi0",
    "h_scalar",
    "fast_threshold",
    "log_h_hi",
    "log_h_lo",
    "h_hi",
    "vh0",
    "log_2k",
    "weights",
)


def _bits(x: Any) -> Any:
    """A field's value with every float as its bytes (so -0.0, nan and ulps count)."""
    if isinstance(x, tuple):
        return tuple(_bits(v) for v in x)
    return x if isinstance(x, bool) else struct.pack("<d", float(x))


def _scaled(
    weights: tuple[float, ...], priorities: Any, lo: float, hi: float, H: float, rel: float
):
    groups = [(f"g{j}", w) for j, w in enumerate(weights)]
    return ScaledQP.build(
        groups, H, lo, hi, priorities=priorities, rel_accuracy=rel, stage_tol=2.0**-52
    )


_BUILDS = [
    (weights, priorities, lo, hi, H, rel)
    for weights, priorities in (
        ((1e30, 1e20), None),
        ((1e30, 1e25, 1e20), (0, 1, 2)),
        ((1e30, 1e25, 1e20), None),
        ((0.01, 3.0, 7e-300), (2, 0, 2)),
    )
    for lo, hi in ((-4855.95, 4855.95), (-1.0, 3.0), (-8000.0, 4000.0), (0.25, 0.2500001))
    for H in (1.0 / M**2, 2.5)
    for rel in (1e-7, 1e-3)
] + [
    ((1e30,), None, -1e200, 1e200, 1e300, 1e-7),  # D H D overflows: inf, as NumPy's
    ((1.0,), None, -1e-150, 1e-150, 1e-10, 0.5),  # D H D subnormal
]


@pytest.mark.parametrize(("weights", "priorities", "lo", "hi", "H", "rel"), _BUILDS)
@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning", "ignore:invalid:RuntimeWarning")
def test_c_build_fields_are_scaled_qp_build(
    weights: tuple[float, ...], priorities: Any, lo: float, hi: float, H: float, rel: float
) -> None:
    """lbsc_scalar_qp_build (scalar_qp.c) derives ScaledQP.build's m = 1 numbers bit for bit."""
    want = _scaled(weights, priorities, lo, hi, H, rel)
    got = _cscalar.build_fields(weights, priorities, lo, hi, H, rel)
    assert set(got) == set(_FIELDS)
    for name in _FIELDS:
        assert _bits(got[name]) == _bits(getattr(want, name)), (name, got[name], want)


_BAD_BUILDS = [
    ({"weights": (1.0, -1.0)}, "groups: "),
    ({"weights": (math.nan,)}, "groups: "),
    ({"weights": (math.inf, 1.0)}, "groups: "),
    ({"weights": (0.0,)}, "groups: "),
    ({"lo": math.nan}, "u_min and u_max must be finite"),
    ({"hi": math.inf}, "u_min and u_max must be finite"),
    ({"lo": 2.0, "hi": 2.0}, "u_min must be < u_max"),
    ({"lo": 3.0, "hi": -3.0}, "u_min must be < u_max"),
    ({"priorities": (0, -1)}, "priorities must be"),
    ({"priorities": (0,)}, "priorities must be"),
    ({"priorities": (0, True)}, "priorities must be"),
    ({"priorities": (0, 1.0)}, "priorities must be"),
    ({"rel": 0.0}, "rel_accuracy must be"),
    ({"rel": 1.0}, "rel_accuracy must be"),
    ({"rel": math.nan}, "rel_accuracy must be"),
    ({"H": 0.0}, "H must be positive definite"),
    ({"H": -2.0}, "H must be positive definite"),
    ({"H": 1e-320, "lo": -1e-10, "hi": 1e-10}, "H must be positive definite"),  # D H D = 0
    ({"H": math.nan}, "H must be finite"),
    ({"H": math.inf}, "H must be finite"),
]


@pytest.mark.parametrize(("bad", "prefix"), _BAD_BUILDS)
def test_c_build_bad_input_names_the_argument(bad: dict, prefix: str) -> None:
    """Bad input: NULL from lbsc_scalar_qp_build, its message naming the argument as
    config.py's checks do (the same first words), ConfigError from build_fields."""
    args = {"weights": (1e30, 1e20), "priorities": None, "lo": -1.0, "hi": 3.0, "H": 2.5}
    args |= {"rel": 1e-7, **bad}
    with pytest.raises(ConfigError) as want:
        _scaled(args["weights"], args["priorities"], args["lo"], args["hi"], args["H"], args["rel"])
    assert str(want.value).startswith(prefix), want.value
    with pytest.raises(ConfigError) as got:
        _cscalar.build_fields(
            args["weights"], args["priorities"], args["lo"], args["hi"], args["H"], args["rel"]
        )
    assert str(got.value).startswith(prefix), got.value


_NATIVE = Path(__file__).resolve().parent.parent / "lbsc_fmi" / "native"

_MAIN = r"""
#include <stdio.h>
#include "scalar_qp.h"

int main(void)
{
    const double w[2] = {1e30, 1e20}, al[3] = {-1.0 / 1650, 1.0 / 1650, 5.0 / 1650};
    const double bl[3] = {1e3 / 1650, -3e3 / 1650, -1e4 / 1650};
    const long counts[2] = {2, 1}, bad[2] = {2, -1};
    double slacks[2];
    char err[200];
    lbsc_scalar_result r;
    if (lbsc_scalar_qp_build(2, w, NULL, -8000.0, 4000.0, -1.0, 1e-7, err, sizeof err) != NULL)
        return 2;
    printf("%s\n", err);
    lbsc_scalar_qp *qp = lbsc_scalar_qp_build(2, w, NULL, -8000.0, 4000.0, 1.0 / (1650.0 * 1650.0),
                                              1e-7, err, sizeof err);
    if (qp == NULL || lbsc_scalar_qp_groups(qp) != 2) return 3;
    for (int i = 0; i < 2; i++) {
        int rc = lbsc_scalar_qp_solve(qp, al, bl, counts, i ? 5000.0 : 0.0, &r, slacks, err,
                                      sizeof err);
        if (rc != 0) return 4;
        printf("%a %a %a %a %d %d %llu\n", r.u, slacks[0], slacks[1], r.objective, r.n_levels,
               r.fast_path, r.traded);
    }
    printf("%d %s\n", lbsc_scalar_qp_solve(qp, al, bl, bad, 0.0, &r, slacks, err, sizeof err), err);
    lbsc_scalar_qp_free(qp);
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_plain_c_compiles_alone_and_solves_as_the_reference(tmp_path: Path) -> None:
    """scalar_qp.c and detmath.c are plain C99 (no Python headers): they compile alone with
    -std=c99 -Wall -Wextra -Werror, and a C program built from them gets the reference's
    results (to the bit on x86-64) and its error for a negative row count."""
    assert "Python.h" not in (_NATIVE / "scalar_qp.c").read_text()
    assert "Python.h" not in (_NATIVE / "scalar_qp.h").read_text()
    strict = ["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-O2"]
    objs = []
    for name in ("scalar_qp", "detmath"):
        obj = tmp_path / f"{name}.o"
        subprocess.run([*strict, "-c", str(_NATIVE / f"{name}.c"), "-o", str(obj)], check=True)
        objs.append(str(obj))
    (tmp_path / "main.c").write_text(_MAIN)
    exe = tmp_path / "main"
    subprocess.run(
        [*strict, f"-I{_NATIVE}", str(tmp_path / "main.c"), *objs, "-o", str(exe), "-lm"],
        check=True,
    )
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    first, *solved, last = lines.splitlines()
    assert first.startswith("H must be positive definite")
    assert last.startswith("-3 counts: ")
    qp = PriorityQP.from_weights(1e30, 1e20, 1.0 / M**2, -8000.0, 4000.0)
    al, bl = [-1.0 / M, 1.0 / M, 5.0 / M], [1e3 / M, -3e3 / M, -1e4 / M]
    for line, u_ref in zip(solved, (0.0, 5000.0), strict=True):
        u, s0, s1, J, n_levels, fast, traded = line.split()
        want = qp.solve_scalar(al, bl, (2, 1), None, u_ref)
        got = [float.fromhex(u), float.fromhex(s0), float.fromhex(s1), float.fromhex(J)]
        assert (int(n_levels), bool(int(fast)), int(traded)) == (
            want.n_levels,
            want.fast_path,
            want.traded,
        )
        expect = [float(want.u[0]), *want.slacks, want.objective]
        if platform.machine() in ("x86_64", "AMD64"):
            assert got == expect, (line, want)
        else:
            assert all(_close(x, y) for x, y in zip(got, expect, strict=True)), (line, want)
