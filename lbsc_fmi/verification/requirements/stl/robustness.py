"""The quantitative (robustness) semantics of an STL tree on a recorded run, vectorized.

Discrete time on the record's samples ``t_k = k h``: a bound [a, b] s is the samples
[a/h, b/h] (each a whole number of periods, else an error). The semantics are RTAMT's offline
discrete-time ones, sample for sample (``tests/test_stl.py`` holds this evaluator to RTAMT's
own on random formulas and signals): a comparison ``x >= c`` is ``x - c``, ``not`` negates,
``and``/``or`` are min/max, ``implies`` is ``max(-l, r)``; ``always[a:b] f`` at sample k is the
least of f over the samples k+a..k+b that the run has (+inf when none), ``eventually`` the
greatest (-inf when none); ``historically``/``once`` likewise over k-b..k-a; ``until`` and
``since`` as RTAMT's. The robustness of ``always (h >= 0)`` at t = 0 is the least h over the
run: the barrier monitor's margin. One reading differs from RTAMT's, on purpose: an unbounded
``always`` over an operand that looks H ahead (``always (brake implies eventually[0:10]
recovered)``) judges the samples up to T - H only, those the record decides; RTAMT would also
judge the last H seconds on windows cut off by the end of the record, failing a run for an
event it did not record. A formula that looks further ahead than the run lasts does not apply
to it (the monitor's margin is None).

RTAMT's own evaluator runs per sample in Python (a 10-s bounded response formula on a 100-s
record at 50 Hz: 0.5 s, longer than the episode); this one runs the same semantics as array
operations (scipy's running min/max filters), so monitoring costs little next to the run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from fractions import Fraction

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from lbsc_fmi.verification.requirements.stl.syntax import (
    Binary,
    Bounds,
    Const,
    Node,
    Signal,
    StlError,
    Unary,
    Until,
    Window,
    children,
)

__all__ = ["Robustness"]

FloatArray = NDArray[np.float64]
INF = math.inf

_COMPARE: dict[str, Callable[[FloatArray, FloatArray], FloatArray]] = {
    ">=": lambda a, b: a - b,
    ">": lambda a, b: a - b,
    "<=": lambda a, b: b - a,
    "<": lambda a, b: b - a,
    "==": lambda a, b: -np.abs(a - b),
    "!=": lambda a, b: np.abs(a - b),
}
_ARITH: dict[str, Callable[[FloatArray, FloatArray], FloatArray]] = {
    "+": np.add,
    "-": np.subtract,
    "*": np.multiply,
    "/": np.divide,
    "pow": np.power,
}


def _forward(x: FloatArray, lo: int, hi: int, least: bool) -> FloatArray:
    """At k, the least (or greatest) of x over samples k+lo..k+hi that exist (+-inf: none)."""
    n, width = len(x), hi - lo + 1
    pad = INF if least else -INF
    window = minimum_filter1d if least else maximum_filter1d
    running = window(x, size=width, mode="constant", cval=pad, origin=-(width // 2))
    out = np.full(n, pad)
    if lo < n:
        out[: n - lo] = running[lo:]
    return out


def _backward(x: FloatArray, lo: int, hi: int, least: bool) -> FloatArray:
    """At k, over samples k-hi..k-lo that exist."""
    return _forward(x[::-1], lo, hi, least)[::-1]


class Robustness:
    """A tree's robustness signal on one run: ``signal(node)`` at every sample, ``at_start``
    (the requirement's margin) and ``decided_at`` (the sample that decides it)."""

    def __init__(
        self, tree: Node, signals: Mapping[str, FloatArray], period: float, n: int
    ) -> None:
        self.tree = tree
        self._signals = signals
        self._period = Fraction(repr(float(period)))
        self.n = n
        self._values: dict[Node, FloatArray] = {}

    # -- the signal -------------------------------------------------------------------------

    def samples(self, bounds: Bounds) -> tuple[int, int]:
        lo, hi = bounds.lo / self._period, bounds.hi / self._period
        if lo.denominator != 1 or hi.denominator != 1:
            raise StlError(
                f"bounds {bounds} s are not whole numbers of the record's period "
                f"{float(self._period):g} s"
            )
        return int(lo), int(hi)

    def ahead(self, node: Node | None = None) -> int:
        """How many samples past a sample the robustness of ``node`` reads (an unbounded
        ``always`` is judged only where its operand's look-ahead fits in the record)."""
        node = self.tree if node is None else node
        look = max((self.ahead(child) for child in children(node)), default=0)
        if isinstance(node, Window | Until) and node.op in ("always", "eventually", "until"):
            return look if node.bounds is None else self.samples(node.bounds)[1] + look
        return look + 1 if isinstance(node, Unary) and node.op == "next" else look

    def signal(self, node: Node) -> FloatArray:
        if node not in self._values:
            self._values[node] = self._compute(node)
        return self._values[node]

    def _compute(self, node: Node) -> FloatArray:
        if isinstance(node, Signal):
            return np.asarray(self._signals[node.name], dtype=float)
        if isinstance(node, Const):
            return np.full(self.n, node.value)
        if isinstance(node, Binary):
            return self._binary(node)
        if isinstance(node, Unary):
            return self._unary(node)
        if isinstance(node, Window):
            return self._window(node)
        return self._until(node)

    def _binary(self, node: Binary) -> FloatArray:
        a, b = self.signal(node.left), self.signal(node.right)
        with np.errstate(all="ignore"):  # inf - inf is NaN, as in RTAMT's float arithmetic
            return self._combine(node.op, a, b)

    @staticmethod
    def _combine(op: str, a: FloatArray, b: FloatArray) -> FloatArray:
        if op in _COMPARE:
            return _COMPARE[op](a, b)
        if op in _ARITH:
            return _ARITH[op](a, b)
        if op == "and":
            return np.minimum(a, b)
        if op == "or":
            return np.maximum(a, b)
        if op == "implies":
            return np.maximum(-a, b)
        if op == "iff":
            return -np.abs(a - b)
        return np.abs(a - b)  # xor

    def _unary(self, node: Unary) -> FloatArray:
        x = self.signal(node.child)
        if node.op == "not":
            return -x
        if node.op in ("abs", "sqrt", "exp"):
            with np.errstate(all="ignore"):
                return {"abs": np.abs, "sqrt": np.sqrt, "exp": np.exp}[node.op](x)
        if node.op == "prev":
            return np.concatenate(([INF], x[:-1]))
        if node.op == "next":
            return np.concatenate((x[1:], [INF]))
        if node.op == "rise":
            return np.minimum(-np.concatenate(([-INF], x[:-1])), x)
        return np.minimum(np.concatenate(([INF], x[:-1])), -x)  # fall

    def _window(self, node: Window) -> FloatArray:
        x = self.signal(node.child)
        least = node.op in ("always", "historically")
        acc = np.minimum if least else np.maximum
        if node.bounds is None:
            if node.op in ("always", "eventually"):
                # only the samples whose operand the record decides: its look-ahead fits
                decided = max(self.n - self.ahead(node.child), 0)
                out = np.full(self.n, INF if least else -INF)
                out[:decided] = acc.accumulate(x[:decided][::-1])[::-1]
                return out
            return acc.accumulate(x)
        lo, hi = self.samples(node.bounds)
        if node.op in ("always", "eventually"):
            return _forward(x, lo, hi, least)
        return _backward(x, lo, hi, least)

    def _until(self, node: Until) -> FloatArray:
        left, right = self.signal(node.left), self.signal(node.right)
        n = self.n
        if node.bounds is None:  # since (an unbounded until is refused at parse time)
            out, previous = np.empty(n), -INF
            for k, (lk, rk) in enumerate(zip(left.tolist(), right.tolist(), strict=True)):
                previous = max(rk, min(lk, previous))
                out[k] = previous
            return out
        lo, hi = self.samples(node.bounds)
        future = node.op == "until"
        if not future:
            left, right = left[::-1], right[::-1]
        out = np.full(n, -INF)
        guard = np.full(n, INF)  # at k: the least of left over k..k+m-1
        for m in range(min(hi, n - 1) + 1):  # right beyond the record: -inf, no candidate
            if m >= lo:
                shifted = np.full(n, -INF)
                shifted[: n - m] = right[m:]
                np.maximum(out, np.minimum(shifted, guard), out=out)
            shifted = np.full(n, INF)
            shifted[: n - m] = left[m:]
            np.minimum(guard, shifted, out=guard)
        return out if future else out[::-1]

    # -- the margin and when it is decided ---------------------------------------------------

    @property
    def at_start(self) -> float:
        return float(self.signal(self.tree)[0])

    def decided_at(self, node: Node | None = None, k: int = 0) -> int:
        """The sample whose value the robustness of ``node`` at sample k comes from (for a
        min or a max, the child and the sample that attain it)."""
        node = self.tree if node is None else node
        if isinstance(node, Signal | Const):
            return k
        if isinstance(node, Unary):
            return self._decided_unary(node, k)
        if isinstance(node, Binary):
            return self._decided_binary(node, k)
        if isinstance(node, Window):
            return self._decided_window(node, k)
        return self._decided_until(node, k)

    def _decided_unary(self, node: Unary, k: int) -> int:
        if node.op in ("not", "abs", "sqrt", "exp"):
            return self.decided_at(node.child, k)
        if node.op == "prev":
            return self.decided_at(node.child, k - 1) if k > 0 else k
        if node.op == "next":
            return self.decided_at(node.child, k + 1) if k + 1 < self.n else k
        return self.decided_at(node.child, k)  # rise, fall: the sample itself

    def _decided_binary(self, node: Binary, k: int) -> int:
        if node.op not in ("and", "or", "implies"):
            return k
        a, b = self.signal(node.left)[k], self.signal(node.right)[k]
        if node.op == "implies":
            a = -a
        pick_left = a <= b if node.op == "and" else a >= b
        return self.decided_at(node.left if pick_left else node.right, k)

    def _window_range(self, node: Window | Until, k: int) -> range:
        if node.bounds is None:
            if node.op in ("always", "eventually", "until"):
                assert isinstance(node, Window)  # an unbounded until is refused at parse
                return range(k, max(self.n - self.ahead(node.child), k))
            return range(0, k + 1)
        lo, hi = self.samples(node.bounds)
        if node.op in ("always", "eventually", "until"):
            return range(k + lo, min(k + hi, self.n - 1) + 1)
        return range(max(k - hi, 0), k - lo + 1)

    def _decided_window(self, node: Window, k: int) -> int:
        span = self._window_range(node, k)
        if len(span) == 0:
            return k
        values = self.signal(node.child)[span.start : span.stop]
        least = node.op in ("always", "historically")
        j = span.start + int(np.argmin(values) if least else np.argmax(values))
        return self.decided_at(node.child, j)

    def _decided_until(self, node: Until, k: int) -> int:
        span = self._window_range(node, k)
        if len(span) == 0:
            return k
        left, right = self.signal(node.left), self.signal(node.right)
        best, where = -INF, k
        for j in span:
            guard = left[k:j] if node.op == "until" else left[j + 1 : k + 1]
            value = min(right[j], float(guard.min()) if len(guard) else INF)
            if value > best:
                best, where = value, j
        guard = left[k:where] if node.op == "until" else left[where + 1 : k + 1]
        if len(guard) and float(guard.min()) < right[where]:
            start = k if node.op == "until" else where + 1
            return self.decided_at(node.left, start + int(np.argmin(guard)))
        return self.decided_at(node.right, where)
