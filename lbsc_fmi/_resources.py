"""Where the package's data lives: ``fmus/`` (plant C sources) and ``verification/`` (scenarios,
requirement catalogue, campaigns).

In a source checkout (editable install, tests) these are the repository folders; in an installed
wheel they are the packages ``lbsc_fmi.data.fmus`` and ``lbsc_fmi.data.verification`` that
pyproject.toml maps onto the same folders.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

__all__ = ["fmu_sources_dir", "verification_dir"]

_REPO = Path(__file__).resolve().parent.parent


def _data_dir(folder: str) -> Path:
    in_checkout = _REPO / folder
    if in_checkout.is_dir() and (_REPO / "pyproject.toml").is_file():
        return in_checkout
    # The data folders are namespace packages (no __init__.py): take their one search location.
    spec = importlib.util.find_spec(f"lbsc_fmi.data.{folder}")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(f"lbsc-fmi is installed without its {folder}/ data")
    return Path(next(iter(spec.submodule_search_locations)))


def fmu_sources_dir() -> Path:
    return _data_dir("fmus")


def verification_dir() -> Path:
    return _data_dir("verification")
