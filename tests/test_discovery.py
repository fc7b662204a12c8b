"""A new built-in problem is a new package, a new plant a new folder: the lists of problems,
plant models and compiled extension modules are found, not written (README, "Development")."""

from __future__ import annotations

import importlib.util
import runpy
import sys
from pathlib import Path
from typing import Any

from lbsc_fmi.binding import load_problem, registry
from lbsc_fmi.binding.model import BuiltinFmu
from lbsc_fmi.control import core
from lbsc_fmi.plant import fmu_sources

ROOT = Path(__file__).resolve().parent.parent


def test_the_built_in_problems_are_the_packages_under_problems():
    packages = sorted(p.parent.name for p in (ROOT / "lbsc_fmi" / "problems").glob("*/__init__.py"))
    assert sorted(registry.BUILTIN_PROBLEMS) == packages
    assert next(iter(registry.BUILTIN_PROBLEMS)) == registry.DEFAULT_PROBLEM
    for name in packages:
        binding = load_problem(name)
        assert binding.name == name
        assert (
            isinstance(binding.fmu, BuiltinFmu) and binding.fmu.model in fmu_sources.BUILTIN_MODELS
        )
        assert binding.catalogue.is_file() and binding.campaign.is_file()


def test_a_new_problem_package_is_found(tmp_path, monkeypatch):
    (tmp_path / "ccc").mkdir()
    (tmp_path / "ccc" / "__init__.py").write_text("")
    (tmp_path / "tank").mkdir()
    (tmp_path / "tank" / "__init__.py").write_text("")
    (tmp_path / "notes").mkdir()  # no __init__.py: not a package
    real = importlib.util.find_spec

    def find_spec(name: str, *args: Any) -> Any:
        spec = real(name, *args)
        if name == "lbsc_fmi.problems" and spec is not None:
            spec.submodule_search_locations = [str(tmp_path)]
        return spec

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    assert registry._builtin_problems() == {
        "ccc": "lbsc_fmi.problems.ccc",
        "tank": "lbsc_fmi.problems.tank",
    }


def test_the_plant_models_are_the_folders_with_a_model(tmp_path, monkeypatch):
    folders = sorted(p.parent.parent.name for p in (ROOT / "fmus").glob("*/sources/model.c"))
    assert sorted(fmu_sources.BUILTIN_MODELS) == folders
    assert fmu_sources.BUILTIN_MODELS[0] == fmu_sources.MODEL_IDENTIFIER
    for model in ("TankPlant", "CCCPlant"):
        (tmp_path / model / "sources").mkdir(parents=True)
        (tmp_path / model / "sources" / "model.c").write_text("")
    (tmp_path / "common" / "sources").mkdir(parents=True)  # no model.c: not a model
    monkeypatch.setattr(fmu_sources, "fmu_sources_dir", lambda: tmp_path)
    assert fmu_sources._builtin_models() == ("CCCPlant", "TankPlant")


def test_the_build_and_the_compiled_core_name_the_same_extensions(monkeypatch):
    """setup.py builds what the compiled core imports: each problem's kernel found by its
    file in both."""
    seen: dict[str, Any] = {}
    import setuptools

    monkeypatch.setattr(setuptools, "setup", lambda **kw: seen.update(kw))
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "argv", ["setup.py"])
    runpy.run_path(str(ROOT / "setup.py"), run_name="__main__")
    built = {ext.name for ext in seen["ext_modules"]}
    assert built == {*core.EXTENSIONS, "lbsc_fmi._cdetmath"}
    kernels = {f"lbsc_fmi.problems.{p}._ckernel" for p in registry.BUILTIN_PROBLEMS}
    assert kernels <= built
    packages = set(seen["packages"])
    on_disk = {
        ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "lbsc_fmi").rglob("__init__.py")
    }
    assert on_disk <= packages
