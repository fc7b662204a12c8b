"""The problem registry and the binding's own rules: built-in names, installed entry points,
unknown names, a binding that contradicts itself."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from lbsc_fmi import ConfigError
from lbsc_fmi.binding import ControlInput, Measurement, available_problems, load_problem, registry


def test_builtin_problems_load_by_name_and_know_how_to_find_themselves_again():
    for name in ("ccc", "acc"):
        binding = load_problem(name)
        assert binding.name == name and binding.ref == name and binding.source.endswith(".py")
    assert load_problem(None).name == "ccc"  # the paper's benchmark is the default


def test_an_unknown_problem_is_a_clear_error():
    with pytest.raises(ConfigError, match=r"'cccc' is neither a known problem \(acc, ccc\)"):
        load_problem("cccc")
    with pytest.raises(ConfigError, match=r"problem: .*missing_problem\.py does not exist"):
        load_problem("missing_problem.py")


def test_an_installed_entry_point_is_a_problem(monkeypatch):
    acc = load_problem("acc")
    entry = SimpleNamespace(
        name="acc2",
        dist=SimpleNamespace(name="harbour-control"),
        load=lambda: lambda: acc.replace(name="acc2", title="ACC, installed"),
    )
    monkeypatch.setattr(registry, "entry_points", lambda group: [entry])
    registry._load.cache_clear()
    try:
        binding = load_problem("acc2")
        assert binding.title == "ACC, installed" and binding.ref == "acc2"
        listed = {info.name: info for info in available_problems()}
        assert listed["acc2"].origin == "entry point of harbour-control"
        assert set(listed) == {"ccc", "acc", "acc2"}
    finally:
        registry._load.cache_clear()


def test_a_binding_that_contradicts_itself_lists_every_problem():
    ccc = load_problem("ccc")
    broken = ccc.replace(inputs=(), tracked=ccc.tracked.__class__("speed", "a speed", "m/s"))
    found = broken.problems()
    assert any("a problem needs at least one controlled input" in p for p in found)
    assert any("plots: 'speed' is neither a measurement nor true_<barrier>" in p for p in found)
    doubled = ccc.replace(inputs=(*ccc.inputs, ControlInput("headway", "m")))
    assert "inputs: 'headway' is also in measurements" in doubled.problems()
    twice = ccc.replace(measurements=(*ccc.measurements, Measurement("v4", "m/s")))
    assert "measurements: 'v4' is also in measurements" in twice.problems()
