"""An STL formula as a typed tree, parsed by RTAMT (the field's reference implementation).

RTAMT's ANTLR grammar parses the formula; :func:`parse_formula` turns RTAMT's syntax tree into
the small frozen tree below (picklable, so a campaign's workers get it with the catalogue) and
refuses what the record cannot judge, each in one line: a syntax error with its line and
column, a signal the run does not have (listing those it has), an unbounded ``eventually`` or
``until`` (no finite run shows that something never happens later), a malformed bound.

Time bounds are in seconds unless they carry a unit (``[0:500ms]``).
"""

from __future__ import annotations

import logging
import re
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from typing import Any, Literal

__all__ = [
    "Bounds",
    "Const",
    "Node",
    "Signal",
    "StlError",
    "children",
    "parse_formula",
    "signals_of",
]

_UNIT_SECONDS = {"": Fraction(1), "s": Fraction(1), "ms": Fraction(1, 1000)}
_UNIT_SECONDS.update({"us": Fraction(1, 10**6), "ns": Fraction(1, 10**9)})


class StlError(ValueError):
    """What is wrong with a formula, in one line (the caller names the requirement)."""


@dataclass(frozen=True)
class Bounds:
    """A temporal operator's interval [lo, hi] in seconds (exact fractions)."""

    lo: Fraction
    hi: Fraction

    def __str__(self) -> str:
        return f"[{float(self.lo):g}:{float(self.hi):g}]"


@dataclass(frozen=True)
class Signal:
    name: str


@dataclass(frozen=True)
class Const:
    value: float


Arith = Literal["+", "-", "*", "/", "pow"]
Compare = Literal["<", "<=", ">", ">=", "==", "!="]
Logic = Literal["and", "or", "implies", "iff", "xor"]
Temporal = Literal["always", "eventually", "historically", "once"]
Step = Literal["prev", "next", "rise", "fall"]
Function = Literal["abs", "sqrt", "exp", "not"]


@dataclass(frozen=True)
class Binary:
    op: Arith | Compare | Logic
    left: Node
    right: Node


@dataclass(frozen=True)
class Unary:
    op: Function | Step
    child: Node


@dataclass(frozen=True)
class Window:
    """``always``/``eventually`` (future) or ``historically``/``once`` (past) over ``bounds``
    (None: to the end, or from the start, of the run)."""

    op: Temporal
    bounds: Bounds | None
    child: Node


@dataclass(frozen=True)
class Until:
    """``left until[a:b] right`` (future) or ``left since[a:b] right`` (past)."""

    op: Literal["until", "since"]
    bounds: Bounds | None
    left: Node
    right: Node


Node = Signal | Const | Binary | Unary | Window | Until

# by value: RTAMT has two comparison enums (EQ / EQUAL) with the same values
_COMPARE: dict[int, Compare] = {0: "<", 1: "<=", 2: "==", 3: "!=", 4: ">", 5: ">="}

_BINARY: dict[str, Arith | Logic] = {
    "Addition": "+",
    "Subtraction": "-",
    "Multiplication": "*",
    "Division": "/",
    "Pow": "pow",
    "Conjunction": "and",
    "Disjunction": "or",
    "Implies": "implies",
    "Iff": "iff",
    "Xor": "xor",
}
_UNARY: dict[str, Function | Step] = {
    "Abs": "abs",
    "Sqrt": "sqrt",
    "Exp": "exp",
    "Neg": "not",
    "Previous": "prev",
    "Next": "next",
    "Rise": "rise",
    "Fall": "fall",
}
_WINDOW: dict[str, tuple[Temporal, bool]] = {
    "Always": ("always", False),
    "TimedAlways": ("always", True),
    "Eventually": ("eventually", False),
    "TimedEventually": ("eventually", True),
    "Historically": ("historically", False),
    "TimedHistorically": ("historically", True),
    "Once": ("once", False),
    "TimedOnce": ("once", True),
}
_UNTIL: dict[str, tuple[Literal["until", "since"], bool]] = {
    "Until": ("until", False),
    "TimedUntil": ("until", True),
    "Since": ("since", False),
    "TimedSince": ("since", True),
}


def _seconds(value: Any, unit: str, default_unit: str) -> Fraction:
    factor = _UNIT_SECONDS.get(unit or default_unit)
    if factor is None:
        raise StlError(f"unknown time unit {unit!r}")
    return Fraction(value) * factor


def _bounds(node: Any) -> Bounds:
    # RTAMT: a unit on the upper bound alone applies to both
    begin_unit = node.begin_unit or node.end_unit
    lo = _seconds(node.begin, begin_unit, "s")
    hi = _seconds(node.end, node.end_unit, "s")
    if lo < 0 or hi < lo:
        raise StlError(f"bounds [{float(lo):g}:{float(hi):g}] s: need 0 <= lower <= upper")
    return Bounds(lo, hi)


def _convert(node: Any) -> Node:
    """RTAMT's syntax tree (its node classes, by name) as ours."""
    kind = type(node).__name__
    c = node.children  # RTAMT's arithmetic nodes may list their two children twice
    if kind == "Variable":
        if node.field:
            raise StlError(f"signal {node.var}.{node.field}: signals have no fields")
        return Signal(node.var)
    if kind == "Constant":
        return Const(float(node.val))
    if kind == "Predicate":
        return Binary(_COMPARE[node.operator.value], _convert(c[0]), _convert(c[1]))
    if kind in _BINARY:
        return Binary(_BINARY[kind], _convert(c[0]), _convert(c[1]))
    if kind in _UNARY:
        return Unary(_UNARY[kind], _convert(c[0]))
    if kind in _WINDOW:
        op, timed = _WINDOW[kind]
        return Window(op, _bounds(node) if timed else None, _convert(c[0]))
    if kind in _UNTIL:
        op2, timed = _UNTIL[kind]
        return Until(op2, _bounds(node) if timed else None, _convert(c[0]), _convert(c[1]))
    raise StlError(f"operator {kind} is not supported on a recorded run")


def children(node: Node) -> Iterator[Node]:
    """The node's operands, left to right."""
    if isinstance(node, Binary | Until):
        yield node.left
        yield node.right
    elif isinstance(node, Unary | Window):
        yield node.child


def _walk(node: Node) -> Iterator[Node]:
    yield node
    for child in children(node):
        yield from _walk(child)


def signals_of(node: Node) -> tuple[str, ...]:
    """The signals the formula reads, in order of first use."""
    return tuple(dict.fromkeys(n.name for n in _walk(node) if isinstance(n, Signal)))


_SYNTAX = re.compile(r"(\d+):(\d+): Syntax ERROR, (.*)$", re.S)


def _syntax_message(text: str) -> str:
    m = _SYNTAX.search(text)
    if not m:
        return text
    line, column, what = m.groups()
    what = re.sub(r" expecting \{.*\}$", "", what.strip())  # ANTLR's token list: noise
    return f"syntax error at line {line}, column {int(column) + 1}: {what}"


@lru_cache(maxsize=256)
def parse_formula(formula: str, signals: Sequence[str]) -> Node:
    """``formula`` over ``signals`` (the names the run records) as a tree; StlError says what
    is wrong."""
    with warnings.catch_warnings():  # antlr4 4.7 imports typing.io (deprecated)
        warnings.simplefilter("ignore", DeprecationWarning)
        import rtamt  # imported here: a catalogue without STL never loads ANTLR

    if not formula.strip():
        raise StlError("the formula is empty")
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in signals:
        spec.declare_var(name, "float")
    spec.spec = formula
    quiet = logging.getLogger()
    level = quiet.level
    quiet.setLevel(logging.ERROR)  # RTAMT warns through the root logger before it fails
    try:
        spec.parse()
    except KeyError as exc:
        raise StlError(
            f"unknown signal {exc.args[0]!r}; the run has: {', '.join(sorted(signals))}"
        ) from None
    except Exception as exc:  # RTAMTException, ANTLR's own
        raise StlError(_syntax_message(str(exc))) from None
    finally:
        quiet.setLevel(level)
    if len(spec.ast.specs) != 1:
        raise StlError("one formula per requirement")
    tree = _convert(spec.ast.specs[0])
    for node in _walk(tree):
        if (
            isinstance(node, Window | Until)
            and node.bounds is None
            and node.op in ("eventually", "until")
        ):
            raise StlError(
                f"unbounded '{node.op}' cannot be decided on a finite run (nothing recorded "
                f"shows that it never happens later): give it bounds, e.g. {node.op}[0:10]"
            )
    return tree
