"""The architecture the README's Layout section draws, held against the code: every import
of lbsc_fmi by lbsc_fmi (at module level, in a function or under TYPE_CHECKING alike) goes
down the layers or within one, none between the master and the exported FMUs, no import
cycle, and no module over 400 lines (README, "Development")."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "lbsc_fmi"
MAX_LINES = 400

#: The layers, bottom up: a module may import its own layer and those below, never above.
LAYERS: tuple[tuple[str, ...], ...] = (
    (
        "lbsc_fmi",  # the package's face: the exceptions and the version, nothing else
        "lbsc_fmi.errors",
        "lbsc_fmi._files",
        "lbsc_fmi._resources",
        "lbsc_fmi._blas",
        "lbsc_fmi._c_codes",
        "lbsc_fmi._version",
        "lbsc_fmi.numerics",
        "lbsc_fmi.schema",
        "lbsc_fmi.native",  # C sources only (the compiled core's and the native FMU's)
    ),
    ("lbsc_fmi.plant",),
    ("lbsc_fmi.scenario",),
    ("lbsc_fmi.control",),
    ("lbsc_fmi.symbolic",),
    ("lbsc_fmi.binding", "lbsc_fmi.settings", "lbsc_fmi.record"),
    ("lbsc_fmi.master", "lbsc_fmi.export"),
    ("lbsc_fmi.engines",),
    ("lbsc_fmi.verification.requirements",),
    ("lbsc_fmi.verification.results",),
    ("lbsc_fmi.verification.campaign", "lbsc_fmi.verification"),
    ("lbsc_fmi.report",),
    ("lbsc_fmi.problems",),
    ("lbsc_fmi.experiments", "lbsc_fmi.bench"),
    ("lbsc_fmi.cli_checks", "lbsc_fmi.cli_replay", "lbsc_fmi.cli_report"),
    ("lbsc_fmi.cli_export", "lbsc_fmi.cli_fmu", "lbsc_fmi.cli_bench"),
    ("lbsc_fmi.cli",),
)
#: Pairs of the same layer that must not import each other, in either direction.
APART = (("lbsc_fmi.master", "lbsc_fmi.export"),)


@cache
def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _extension(name: str) -> bool:
    """A compiled extension module (built from a .c file beside it)."""
    path = ROOT.joinpath(*name.split("."))
    return path.with_suffix(".c").is_file()


def _targets(module: str, node: ast.Import | ast.ImportFrom, package: bool) -> Iterator[str]:
    known = modules()
    names: list[str] = []
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = node.module or ""
        if node.level:
            parts = module.split(".") if package else module.split(".")[:-1]
            parts = parts[: len(parts) - node.level + 1]
            base = ".".join([*parts, base] if base else parts)
        for alias in node.names:
            full = f"{base}.{alias.name}"
            if not _extension(full):
                names.append(full if full in known else base)
    for name in names:
        if not name.startswith("lbsc_fmi") or _extension(name):
            continue
        while name not in known and "." in name:
            name = name.rsplit(".", 1)[0]
        if name in known and name != module:
            yield name


@cache
def imports() -> dict[str, frozenset[str]]:
    out = {}
    for module, path in modules().items():
        tree = ast.parse(path.read_text(), str(path))
        package = path.name == "__init__.py"
        found = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                found.update(_targets(module, node, package))
        out[module] = frozenset(found)
    return out


def layer(module: str) -> int:
    best, level = -1, -1
    for i, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            inside = module == prefix or (prefix != "lbsc_fmi" and module.startswith(prefix + "."))
            if inside and len(prefix) > best:
                best, level = len(prefix), i
    assert level >= 0, f"{module} is in no layer: add it to LAYERS (and the README's Layout)"
    return level


def test_every_import_goes_down_the_layers():
    upward = [
        f"{a} (layer {layer(a)}) imports {b} (layer {layer(b)})"
        for a, targets in imports().items()
        for b in targets
        if layer(b) > layer(a)
    ]
    assert upward == []


@pytest.mark.parametrize(("one", "other"), APART)
def test_layers_kept_apart_do_not_import_each_other(one, other):
    def inside(module: str, prefix: str) -> bool:
        return module == prefix or module.startswith(prefix + ".")

    crossing = [
        f"{a} imports {b}"
        for a, targets in imports().items()
        for b in targets
        if (inside(a, one) and inside(b, other)) or (inside(a, other) and inside(b, one))
    ]
    assert crossing == []


def _cycles(graph: dict[str, frozenset[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle():
    assert _cycles(imports()) == []


def test_the_cycle_finder_finds_one():
    graph = {"a": frozenset({"b"}), "b": frozenset({"c"}), "c": frozenset({"a"}), "d": frozenset()}
    assert _cycles(graph) == [["a", "b", "c"]]


def test_no_module_is_longer_than_it_can_be_read():
    long = {
        str(path.relative_to(ROOT)): n
        for path in modules().values()
        if (n := len(path.read_text().splitlines())) > MAX_LINES
    }
    assert long == {}
