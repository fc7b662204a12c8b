"""Provenance of a report: which code, FMU, packages, seeds, date and machine produced it."""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

import lbsc_fmi

__all__ = ["code_version", "provenance"]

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


def code_version() -> str:
    """``git describe`` of the source checkout when there is one, else the package version."""
    repo = Path(lbsc_fmi.__file__).resolve().parent.parent
    if (repo / ".git").exists():
        try:
            described = subprocess.run(
                ["git", "-C", str(repo), "describe", "--always", "--dirty", "--tags"],
                capture_output=True, text=True, timeout=10, check=True,
            ).stdout.strip()  # fmt: skip
            return f"{lbsc_fmi.__version__} (git {described})"
        except (OSError, subprocess.SubprocessError):
            pass
    return lbsc_fmi.__version__


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for name in _PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _fmus(fmi_version: int) -> dict[str, Any]:
    from lbsc_fmi.plant.build import fmu_path
    from lbsc_fmi.plant.fmu import open_fmu

    info = open_fmu(fmu_path(fmi_version))
    return {
        "file": info.path.name,
        "fmi_version": info.fmi_version,
        "model_identifier": info.model_identifier,
        "sha256": info.sha256,
        "instantiation_token": info.token,
    }


def provenance(
    *, seeds: dict[str, Any], extra: dict[str, Any] | None = None, fmi_version: int = 2
) -> dict[str, Any]:
    return {
        "code_version": code_version(),
        "fmu": _fmus(fmi_version),
        "packages": _versions(),
        "seeds": seeds,
        "date_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": {
            "node": platform.node(),
            "platform": platform.platform(),
            "processor": platform.machine(),
            "cpus": os.cpu_count(),
        },
        "command": " ".join(["lbsc-fmi", *sys.argv[1:]])
        if sys.argv and sys.argv[0].endswith("lbsc-fmi")
        else " ".join(sys.argv),
        **(extra or {}),
    }
