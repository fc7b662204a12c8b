"""The certification campaign is sized for the safety targets: its draws hold enough
in-envelope scenarios for a violation-free run to PASS SAF-H1/H2 at the catalogue's 1e-3
(counted on the sampling and the envelope alone: no episode is run). And `bench campaign`
measures both cores side by side."""

from __future__ import annotations

from pathlib import Path

import pytest

from lbsc_fmi.binding.session import initial_outputs
from lbsc_fmi.control.core import compiled_available
from lbsc_fmi.scenario.draw import sample_scenario
from lbsc_fmi.verification.campaign.evaluate import _slave, envelope_violations
from lbsc_fmi.verification.campaign.options import CampaignOptions
from lbsc_fmi.verification.campaign.plan import resolve_plan
from lbsc_fmi.verification.requirements.envelope import EnvelopeContext
from lbsc_fmi.verification.results.stats import scenarios_to_pass

ROOT = Path(__file__).resolve().parents[1]
CERTIFY = ROOT / "verification" / "ccc" / "campaigns" / "certify.toml"
DEFAULT = ROOT / "verification" / "ccc" / "campaigns" / "default.toml"


def _plan(campaign: Path, tmp_path: Path):
    return resolve_plan(CampaignOptions(controller="lbsc", out=tmp_path, campaign=campaign))


def test_certify_is_the_default_campaigns_space_with_its_own_seed(tmp_path):
    certify, default = _plan(CERTIFY, tmp_path), _plan(DEFAULT, tmp_path)
    assert certify.name == "certify" and certify.space == default.space
    assert certify.base == default.base and certify.seed != default.seed


def test_certify_draws_enough_in_envelope_scenarios_for_the_safety_targets(tmp_path):
    plan = _plan(CERTIFY, tmp_path)
    safety = [r for r in plan.catalogue.requirement if r.id in ("SAF-H1", "SAF-H2")]
    assert {r.target for r in safety} == {0.001}
    needed = scenarios_to_pass(0, 0.001, plan.catalogue.confidence)
    assert needed == 3688 >= 3000  # two-sided 95 %: more than the one-sided 2995
    binding = plan.binding
    slave = _slave(binding, plan.fmi_version)
    inside = dict.fromkeys((r.id for r in safety), 0)
    for i in range(plan.examples):
        scenario = sample_scenario(binding.generator, plan.space, plan.base, plan.seed, i)
        context = EnvelopeContext(
            binding, scenario, lambda s=scenario: initial_outputs(binding, s, slave)
        )
        outside = envelope_violations(plan.catalogue, context)
        for r in safety:
            inside[r.id] += not any(a in outside for a in r.assumptions)
    assert min(inside.values()) >= needed, inside
    assert inside["SAF-H1"] == 3889  # the count certify.toml states


def test_bench_campaign_measures_both_cores_on_the_same_work():
    from lbsc_fmi.bench.campaign import bench_campaign

    figures = bench_campaign(repeats=1, n_episodes=2, duration=2.0)
    cores = ("compiled", "reference") if compiled_available() else ("reference",)
    assert figures["compiled_built"] == float(compiled_available())
    for core in cores:
        for workers in ("1_worker", "2_workers"):
            assert figures[f"{core}_episodes_per_minute_{workers}"] > 0
            assert f"{core}_errors_{workers}" not in figures
        assert figures[f"{core}_scaling_2_vs_1"] == pytest.approx(
            figures[f"{core}_episodes_per_minute_2_workers"]
            / figures[f"{core}_episodes_per_minute_1_worker"]
        )
    if compiled_available():
        assert figures["compiled_vs_reference_1_worker"] == pytest.approx(
            figures["compiled_episodes_per_minute_1_worker"]
            / figures["reference_episodes_per_minute_1_worker"]
        )
    assert (
        figures["episodes_per_minute_1_worker"]
        == figures[f"{cores[0]}_episodes_per_minute_1_worker"]
    )
