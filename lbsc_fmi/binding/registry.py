"""Where problems come from: the built-in ones, installed packages (entry point group
``lbsc_fmi.problems``) and Python files (``--problem path/to/problem.py``).

A problem module or file defines ``binding() -> ProblemBinding``. :func:`load_problem` finds
it by name or path (cached per process), sets ``ref`` so worker processes can find it again,
and :func:`plant_fmu` resolves its FMU and checks the binding against the modelDescription
once per file: at load for a user's FMU files, on first use for a built-in FMU.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import pkgutil
import sys
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from types import ModuleType

from lbsc_fmi.binding.check import check_binding
from lbsc_fmi.binding.model import FmuFiles, ProblemBinding
from lbsc_fmi.errors import ConfigError

__all__ = [
    "BUILTIN_PROBLEMS",
    "DEFAULT_PROBLEM",
    "ENTRY_POINT_GROUP",
    "ProblemInfo",
    "available_problems",
    "load_problem",
    "plant_fmu",
]

DEFAULT_PROBLEM = "ccc"
ENTRY_POINT_GROUP = "lbsc_fmi.problems"
_PROBLEMS_PACKAGE = "lbsc_fmi.problems"


def _builtin_problems() -> dict[str, str]:
    """Every package under ``lbsc_fmi/problems/`` (its ``binding()`` in its ``__init__``), by
    its folder's name, the default first: a new problem is a new package, not a new entry."""
    spec = importlib.util.find_spec(_PROBLEMS_PACKAGE)  # found, not imported
    where = list(spec.submodule_search_locations or ()) if spec is not None else []
    names = sorted(m.name for m in pkgutil.iter_modules(where) if m.ispkg)
    names.sort(key=lambda name: name != DEFAULT_PROBLEM)
    return {name: f"{_PROBLEMS_PACKAGE}.{name}" for name in names}


#: The built-in problems (``ccc`` and ``acc`` today), name -> module, found in the package.
BUILTIN_PROBLEMS = _builtin_problems()


@dataclass(frozen=True)
class ProblemInfo:
    name: str
    title: str
    origin: str  # "built-in", "entry point <dist>", or the file
    fmu: str


def _is_path(ref: str) -> bool:
    return ref.endswith(".py") or "/" in ref or "\\" in ref


def _from_module(module: ModuleType, where: str) -> ProblemBinding:
    factory = getattr(module, "binding", None)
    if not callable(factory):
        raise ConfigError(f"problem {where}: defines no function binding() -> ProblemBinding")
    binding = factory()
    if not isinstance(binding, ProblemBinding):
        raise ConfigError(
            f"problem {where}: binding() returned {type(binding).__name__}, not a ProblemBinding"
        )
    return binding


def _load_file(path: Path) -> ProblemBinding:
    if not path.is_file():
        raise ConfigError(f"problem: {path} does not exist")
    # A unique module name per file: two problems whose files share a name must not collide.
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:12]
    name = f"lbsc_fmi_problem_{path.stem}_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ConfigError(f"problem: {path} is not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except ConfigError:
        raise
    except Exception as exc:
        del sys.modules[name]
        raise ConfigError(
            f"problem {path}: importing it failed: {type(exc).__name__}: {exc}"
        ) from exc
    binding = _from_module(module, str(path))
    return binding.replace(ref=str(path), source=binding.source or str(path))


def _entry_points() -> dict[str, object]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


@functools.cache
def _load(ref: str) -> ProblemBinding:
    if ref in BUILTIN_PROBLEMS:
        module = importlib.import_module(BUILTIN_PROBLEMS[ref])
        binding = _from_module(module, ref)
        return binding.replace(ref=ref, source=binding.source or module.__file__ or ref)
    if _is_path(ref):
        return _load_file(Path(ref).expanduser().resolve())
    eps = _entry_points()
    if ref in eps:
        loaded = eps[ref].load()  # type: ignore[attr-defined]
        binding = loaded() if callable(loaded) else loaded
        if not isinstance(binding, ProblemBinding):
            raise ConfigError(f"problem {ref!r}: its entry point gives no ProblemBinding")
        return binding.replace(ref=ref, source=binding.source or f"entry point {ref}")
    known = sorted({*BUILTIN_PROBLEMS, *eps})
    raise ConfigError(
        f"problem: {ref!r} is neither a known problem ({', '.join(known)}) nor a .py file"
    )


def load_problem(ref: str | ProblemBinding | None = None) -> ProblemBinding:
    """A problem by name (built-in or entry point) or Python file; the binding as it is."""
    if isinstance(ref, ProblemBinding):
        return ref
    binding = _load(ref or DEFAULT_PROBLEM)
    found = binding.problems()
    if found:
        raise ConfigError(f"problem {binding.name!r} ({binding.source}): " + "; ".join(found))
    if isinstance(binding.fmu, FmuFiles):
        # a user's FMU is checked against the binding at load, before any scenario file is
        # read against the binding (a built-in one is built, and checked, on first use)
        for version, path in sorted(binding.fmu.paths.items()):
            if Path(path).is_file():
                plant_fmu(binding, version)
    return binding


_CHECKED: set[tuple[str, str]] = set()


def plant_fmu(binding: ProblemBinding, fmi_version: int = 2) -> Path:
    """The problem's plant FMU for ``fmi_version`` (built on first use), checked against the
    binding once per file and process."""
    path = binding.fmu.path(fmi_version)
    key = (binding.ref or binding.name, str(path))
    if key not in _CHECKED:
        check_binding(binding, path)
        _CHECKED.add(key)
    return path


def available_problems() -> list[ProblemInfo]:
    out = []
    for name in BUILTIN_PROBLEMS:
        b = load_problem(name)
        out.append(ProblemInfo(name, b.title, "built-in", b.fmu.describe()))
    for name, ep in sorted(_entry_points().items()):
        try:
            b = load_problem(name)
        except ConfigError as exc:
            out.append(ProblemInfo(name, f"(cannot load: {exc})", "entry point", "?"))
            continue
        dist = getattr(getattr(ep, "dist", None), "name", "?")
        out.append(ProblemInfo(name, b.title, f"entry point of {dist}", b.fmu.describe()))
    return out
