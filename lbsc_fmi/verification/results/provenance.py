"""Provenance of a report: which code, FMU, packages, seeds, date and machine produced it."""

from __future__ import annotations

import datetime
import importlib
import importlib.metadata
import os
import platform
import re
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import lbsc_fmi

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding

__all__ = ["code_record", "code_version", "numerics_platform", "provenance"]

_PACKAGES = (
    "lbsc-fmi",
    "fmpy",
    "numpy",
    "scipy",
    "scikit-learn",
    "quadprog",
    "control",
    "hypothesis",
    "jinja2",
)

_BUILD_SOURCE = "build: setuptools-scm version file"
_METADATA_SOURCE = "build: the installed version string"
# setuptools-scm's local part: +g<hash>, with .d<date> when the tree was dirty
_LOCAL = re.compile(r"\+(?:.*\.)?g(?P<node>[0-9a-f]{7,40})(?P<dirty>\.d\d{8})?")


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(repo), *args], capture_output=True, text=True, timeout=10, check=True
    ).stdout.strip()


def _dev_checkout() -> Path | None:
    """The git work tree the package is imported from (an editable install or a source
    checkout on the path), else None (a normal install: site-packages)."""
    repo = Path(lbsc_fmi.__file__).resolve().parent.parent
    return repo if (repo / ".git").exists() and (repo / "pyproject.toml").is_file() else None


def code_record() -> dict[str, Any]:
    """Version, commit, dirty flag and where the commit came from.

    A normal install (``pip install .``) carries what setuptools-scm recorded when it was built
    (lbsc_fmi/_version.py); only an editable or source checkout asks git now, since its
    build-time record goes stale with every commit."""
    version = lbsc_fmi.__version__
    repo = _dev_checkout()
    if repo is not None:
        try:
            commit = _git(repo, "rev-parse", "HEAD")
            dirty = bool(_git(repo, "status", "--porcelain", "--untracked-files=no"))
            return {
                "version": version,
                "commit": commit,
                "dirty": dirty,
                "source": f"git at run time (editable checkout {repo})",
            }
        except (OSError, subprocess.SubprocessError):
            pass
    try:
        from lbsc_fmi import _version

        node = _version.commit
        return {
            "version": version,
            "commit": node[1:] if node and node.startswith("g") else node,
            "dirty": bool(_version.dirty),
            "source": _BUILD_SOURCE,
        }
    except (ImportError, AttributeError):
        pass
    match = _LOCAL.search(version)
    if match:
        return {
            "version": version,
            "commit": match["node"],
            "dirty": match["dirty"] is not None,
            "source": _METADATA_SOURCE,
        }
    return {"version": version, "commit": None, "dirty": None, "source": "unknown"}


def code_version(record: dict[str, Any] | None = None) -> str:
    """One line: the version and, when known, the commit (``+dirty``: uncommitted changes)."""
    rec = record if record is not None else code_record()
    if not rec["commit"]:
        return str(rec["version"])
    return f"{rec['version']} (git {rec['commit'][:12]}{'+dirty' if rec['dirty'] else ''})"


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for name in _PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _plant_fmu(fmi_version: int, problem: str | ProblemBinding | None) -> Path:
    """The problem's plant FMU (the default problem's when none is named)."""
    from lbsc_fmi.binding import load_problem, plant_fmu

    return plant_fmu(load_problem(problem), fmi_version)


def _fmus(fmi_version: int, problem: str | ProblemBinding | None = None) -> dict[str, Any]:
    from lbsc_fmi.plant.fmu import open_fmu

    info = open_fmu(_plant_fmu(fmi_version, problem))
    return {
        "file": info.path.name,
        "fmi_version": info.fmi_version,
        "model_identifier": info.model_identifier,
        "sha256": info.sha256,
        "instantiation_token": info.token,
    }


#: Environment variables that change which kernels NumPy, OpenBLAS and glibc's libm run.
_NUMERICS_ENV = (
    "OPENBLAS_CORETYPE",
    "OPENBLAS_NUM_THREADS",
    "OMP_NUM_THREADS",
    "NPY_DISABLE_CPU_FEATURES",
    "NPY_ENABLE_CPU_FEATURES",
    "GLIBC_TUNABLES",
)


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def numerics_platform() -> dict[str, Any]:
    """What decides the last bits of a NumPy / SciPy computation on this machine: the CPU,
    the OpenBLAS kernels each library picked (and its threads), NumPy's SIMD dispatch, the
    environment variables that change them (README, "Reproducibility")."""
    import numpy as np
    from threadpoolctl import threadpool_info

    from lbsc_fmi._blas import load_every_blas

    load_every_blas()

    try:
        umath = importlib.import_module("numpy._core._multiarray_umath")
    except ImportError:  # NumPy < 2
        umath = importlib.import_module("numpy.core._multiarray_umath")
    features = getattr(umath, "__cpu_features__", {})
    blas = [
        {
            "library": Path(str(info.get("filepath", ""))).name,
            "version": info.get("version"),
            "architecture": info.get("architecture"),
            "threads": info.get("num_threads"),
        }
        for info in threadpool_info()
        if info.get("user_api") == "blas"
    ]
    return {
        "cpu": _cpu_model(),
        "machine": platform.machine(),
        "system": platform.platform(),
        "numpy": np.__version__,
        "numpy_simd": [f for f in getattr(umath, "__cpu_dispatch__", ()) if features.get(f)],
        "blas": blas,
        "env": {k: os.environ[k] for k in _NUMERICS_ENV if k in os.environ},
    }


def provenance(
    *,
    seeds: dict[str, Any],
    extra: dict[str, Any] | None = None,
    fmi_version: int = 2,
    problem: str | ProblemBinding | None = None,
) -> dict[str, Any]:
    """``problem`` (a binding, name or file; default: ``extra["problem"]``) names the plant FMU
    whose SHA-256 is recorded."""
    if problem is None and extra:
        problem = extra.get("problem")
    code = code_record()
    return {
        "code_version": code_version(code),
        "code": code,
        "fmu": _fmus(fmi_version, problem),
        "packages": _versions(),
        "seeds": seeds,
        "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": {
            "node": platform.node(),
            "platform": platform.platform(),
            "processor": platform.machine(),
            "cpus": os.cpu_count(),
        },
        "numerics": numerics_platform(),
        "command": " ".join(["lbsc-fmi", *sys.argv[1:]])
        if sys.argv and sys.argv[0].endswith("lbsc-fmi")
        else " ".join(sys.argv),
        **(extra or {}),
    }
