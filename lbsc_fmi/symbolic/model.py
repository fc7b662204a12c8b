"""A control-affine problem written once, as SymPy expressions: :class:`SymbolicModel`.

The user states the measured outputs y, the state x as expressions of y, the drift f(x) and
input column g(x), the learned channels (each a column of the error basis B and its GP
features, expressions of t and x whose first is t), the measured derivative x'(y), the
barriers h(x) with their relative degree and class-K gains, the CLF V(x) and its rate, the
input bounds and cost, and named parameters. Everything a controller needs beyond that is
derived here, symbolically (:class:`Derived`): the Jacobian of f, each barrier's gradient and
(relative degree 2) Hessian, the CLF's gradient. Nothing is written twice: the NumPy reference
(:mod:`lbsc_fmi.symbolic.numeric`) and the generated C (:mod:`lbsc_fmi.symbolic.codegen`) are
both made from these expressions.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy

from lbsc_fmi.errors import ConfigError

__all__ = ["Derived", "SymbolicBarrier", "SymbolicChannel", "SymbolicClf", "SymbolicModel"]


@dataclass(frozen=True)
class SymbolicBarrier:
    """The safe set ``h(x) >= 0``; relative degree 1 or 2 (h must not see u or d directly)."""

    name: str
    h: Any  # a SymPy expression of the states and parameters
    relative_degree: int = 1
    alpha1: float = 1.0
    alpha2: float = 1.0


@dataclass(frozen=True)
class SymbolicClf:
    """The ES-CLF ``V(x)`` with decay rate ``rate``."""

    name: str
    V: Any
    rate: float


@dataclass(frozen=True)
class SymbolicChannel:
    """A learned channel: its column of the error basis B and its GP features (the first is
    time)."""

    name: str
    column: Sequence[float]
    features: Sequence[Any]


@dataclass(frozen=True)
class SymbolicModel:
    """The problem as expressions. ``states`` maps each state symbol to its expression in the
    outputs; ``f``, ``g`` are in the states (and ``parameters``); ``derivative`` (x' as
    measured) is in the outputs; ``parameters`` are named values the generated C reads from
    its constant vector (so an exported FMU can take another value of one)."""

    outputs: Sequence[Any]
    states: Sequence[tuple[Any, Any]]
    time: Any
    f: Sequence[Any]
    g: Sequence[Any]
    derivative: Sequence[Any]
    channels: Sequence[SymbolicChannel]
    barriers: Sequence[SymbolicBarrier]
    clf: SymbolicClf
    input_name: str
    u_min: float
    u_max: float
    H: float
    parameters: Mapping[Any, float] = field(default_factory=dict)
    disturbance_basis: Sequence[Sequence[float]] | None = None  # n x r
    disturbance_bound: Sequence[float] | None = None  # r

    @property
    def x(self) -> list[Any]:
        return [s for s, _ in self.states]

    def key(self) -> _ModelKey:
        """A hashable value that equals another model's when the models are equal."""
        return _ModelKey(self)

    @property
    def n(self) -> int:
        return len(self.states)


class _ModelKey:
    """A model by value: its fields as tuples (SymPy expressions hash by structure)."""

    def __init__(self, model: SymbolicModel) -> None:
        self.model = model
        self.value = (
            tuple(model.outputs),
            tuple(tuple(pair) for pair in model.states),
            model.time,
            tuple(model.f),
            tuple(model.g),
            tuple(model.derivative),
            tuple((c.name, tuple(c.column), tuple(c.features)) for c in model.channels),
            tuple(model.barriers),
            model.clf,
            model.input_name,
            model.u_min,
            model.u_max,
            model.H,
            tuple(sorted(model.parameters.items(), key=lambda item: str(item[0]))),
            None if model.disturbance_basis is None else tuple(map(tuple, model.disturbance_basis)),
            None if model.disturbance_bound is None else tuple(model.disturbance_bound),
        )

    def __hash__(self) -> int:
        return hash(self.value)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _ModelKey) and self.value == other.value


@functools.lru_cache(maxsize=64)
def _derived(key: _ModelKey) -> Derived:
    return Derived._of(key.model)


def _symbols(values: Sequence[Any], label: str) -> list[Any]:
    out = list(values)
    if not out or not all(isinstance(s, sympy.Symbol) for s in out):
        raise ConfigError(f"{label}: expected a non-empty sequence of SymPy symbols, got {out!r}")
    if len(set(out)) != len(out):
        raise ConfigError(f"{label}: a symbol occurs twice in {out!r}")
    return out


def _checked_symbols(model: SymbolicModel) -> tuple[list[Any], list[Any], list[Any], Any]:
    """(outputs, states, parameters, time), each checked."""
    y = _symbols(model.outputs, "outputs")
    x = _symbols([s for s, _ in model.states], "states")
    p = _symbols(list(model.parameters), "parameters") if model.parameters else []
    shared = sorted(str(s) for s in set(x) & (set(y) | set(p)))
    if shared:
        raise ConfigError(
            f"states: {shared} are also outputs or parameters; give each its own symbol "
            "(a state that is an output is stated as (x, y))"
        )
    if not isinstance(model.time, sympy.Symbol):
        raise ConfigError(f"time: expected a SymPy symbol, got {model.time!r}")
    return y, x, p, model.time


def _features(model: SymbolicModel, n: int, allowed: set[Any], t: Any) -> list[list[Any]]:
    if not model.channels:
        raise ConfigError("channels: at least one learned channel")
    out = []
    for ch in model.channels:
        if len(ch.column) != n:
            raise ConfigError(
                f"channels.{ch.name}.column: expected {n} numbers, got {len(ch.column)}"
            )
        exprs = [_expression(e, f"channels.{ch.name}.features", allowed) for e in ch.features]
        if not exprs or exprs[0] != t:
            raise ConfigError(
                f"channels.{ch.name}.features: the first feature must be the time {t}"
            )
        out.append(exprs)
    return out


def _barriers(
    model: SymbolicModel, x: list[Any], allowed: set[Any]
) -> tuple[list[Any], list[list[Any]], list[list[list[Any]] | None]]:
    """Each barrier's h, gradient and (relative degree 2) Hessian."""
    if not model.barriers:
        raise ConfigError("barriers: at least one barrier")
    h, grad_h, hess_h = [], [], []
    for b in model.barriers:
        if b.relative_degree not in (1, 2):
            raise ConfigError(
                f"barriers.{b.name}.relative_degree: 1 or 2, got {b.relative_degree!r}"
            )
        expr = _expression(b.h, f"barriers.{b.name}.h", allowed)
        h.append(expr)
        grad_h.append([sympy.diff(expr, xi) for xi in x])
        hess_h.append(
            [[sympy.diff(expr, a, c) for c in x] for a in x] if b.relative_degree == 2 else None
        )
    return h, grad_h, hess_h


def _check_relative_degrees(model: SymbolicModel, g: list[Any], grad_h: list[list[Any]]) -> None:
    """A barrier declared of relative degree 2: neither u nor a learned error enters h'."""
    for b, grad in zip(model.barriers, grad_h, strict=True):
        if b.relative_degree != 2:
            continue
        columns = [("g", g), *((f"channel {ch.name}", list(ch.column)) for ch in model.channels)]
        for what, column in columns:
            leak = sympy.simplify(sum(gi * ci for gi, ci in zip(grad, column, strict=True)))
            if leak != 0:
                raise ConfigError(
                    f"barriers.{b.name}: declared relative degree 2, but grad h . {what} = "
                    f"{leak} (the input or the model error enters h' directly)"
                )


def _expression(value: Any, label: str, allowed: set[Any]) -> Any:
    try:
        expr = sympy.sympify(value)
    except (sympy.SympifyError, TypeError) as exc:
        raise ConfigError(f"{label}: not an expression ({exc})") from None
    stray = sorted(str(s) for s in expr.free_symbols - allowed)
    if stray:
        raise ConfigError(f"{label}: depends on {stray}, which are not among its symbols")
    return expr


@dataclass(frozen=True)
class Derived:
    """What the controllers need, derived from a :class:`SymbolicModel` (checked)."""

    model: SymbolicModel
    y: list[Any]
    x: list[Any]
    p: list[Any]
    state_of: list[Any]  # x_i in y
    f: list[Any]
    g: list[Any]
    jacobian: list[list[Any]]  # df_i/dx_j
    derivative: list[Any]  # in y
    features: list[list[Any]]  # per channel, in t and x
    h: list[Any]
    grad_h: list[list[Any]]
    hess_h: list[list[list[Any]] | None]  # relative degree 2 only
    V: Any
    grad_V: list[Any]

    @classmethod
    def of(cls, model: SymbolicModel) -> Derived:
        """The derivation of ``model`` (once per process for an equal model: a campaign
        builds the problem for every scenario)."""
        return _derived(model.key())

    @classmethod
    def _of(cls, model: SymbolicModel) -> Derived:
        y, x, p, t = _checked_symbols(model)
        n = len(x)
        in_y, in_x = set(y) | set(p), set(x) | set(p)
        state_of = [_expression(e, f"states[{s}]", in_y) for s, e in model.states]
        for label, values in (("f", model.f), ("g", model.g), ("derivative", model.derivative)):
            if len(values) != n:
                raise ConfigError(
                    f"{label}: expected {n} expressions (one per state), got {len(values)}"
                )
        f = [_expression(e, f"f[{i}]", in_x) for i, e in enumerate(model.f)]
        g = [_expression(e, f"g[{i}]", in_x) for i, e in enumerate(model.g)]
        derivative = [
            _expression(e, f"derivative[{i}]", in_y) for i, e in enumerate(model.derivative)
        ]
        features = _features(model, n, in_x | {t}, t)
        h, grad_h, hess_h = _barriers(model, x, in_x)
        _check_relative_degrees(model, g, grad_h)
        V = _expression(model.clf.V, f"clf.{model.clf.name}.V", in_x)
        return cls(
            model=model,
            y=y,
            x=x,
            p=p,
            state_of=state_of,
            f=f,
            g=g,
            jacobian=[[sympy.diff(fi, xj) for xj in x] for fi in f],
            derivative=derivative,
            features=features,
            h=h,
            grad_h=grad_h,
            hess_h=hess_h,
            V=V,
            grad_V=[sympy.diff(V, xi) for xi in x],
        )
