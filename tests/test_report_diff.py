"""`lbsc-fmi report diff`: what changed between two campaigns; and the code provenance a
report carries (setuptools-scm's build-time record, or git in an editable checkout)."""

from __future__ import annotations

import copy
import json
import re
import sys
import tomllib
from pathlib import Path

import html5lib
import pytest
import tomli_w

import lbsc_fmi
from lbsc_fmi.cli import _parser, main
from lbsc_fmi.report.diff import diff_summaries, format_diff, render_diff
from lbsc_fmi.verification.results import provenance as prov

ROOT = Path(__file__).resolve().parent.parent
ACC = ROOT / "verification" / "acc"


def _requirement(rid: str, verdict: str, worst: float | None, upper: float | None) -> dict:
    return {
        "id": rid,
        "title": f"title of {rid}",
        "verdict": verdict,
        "n": 10,
        "violations": 0 if verdict == "PASS" else 3,
        "upper_bound": upper,
        "worst_margin": worst,
        "margin_unit": "m",
    }


def _cx(key: str, *failed: str) -> dict:
    return {
        "name": f"scenario-{key}",
        "key": key,
        "replay_command": f"lbsc-fmi replay {key}.toml",
        "failed_requirements": list(failed),
    }


OLD = {
    "title": "old campaign",
    "verdict": "FAIL",
    "requirements": [
        _requirement("SAF-H1", "PASS", 0.5, 0.01),
        _requirement("SAF-H2", "FAIL", -0.2, 0.4),
        _requirement("GONE", "PASS", 1.0, 0.01),
    ],
    "scenarios": {"total": 10, "passed": 8, "failed": 2, "errors": 0, "outside_envelope": 0},
    "counterexamples": [_cx("aaaa", "SAF-H2"), _cx("bbbb", "SAF-H2")],
    "provenance": {
        "code_version": "0.1.1.dev3+g1111111",
        "code": {"version": "0.1.1.dev3+g1111111", "commit": "1111111", "dirty": False},
        "fmu": {"file": "CCCPlant.fmu", "sha256": "a" * 64},
        "packages": {"numpy": "2.0.0", "scipy": "1.13.0"},
        "seeds": {"campaign": 1, "searches": None},
        "catalogue_sha256": "c" * 64,
        "date_utc": "2026-01-01T00:00:00+00:00",
        "machine": {"node": "one"},
    },
}


def _new() -> dict:
    new = copy.deepcopy(OLD)
    new["title"] = "new campaign"
    new["requirements"] = [
        _requirement("SAF-H1", "FAIL", -0.1, 0.3),  # flipped for the worse
        _requirement("SAF-H2", "FAIL", -0.3, 0.5),
        _requirement("ADDED", "INCONCLUSIVE", None, None),
    ]
    new["counterexamples"] = [_cx("bbbb", "SAF-H2"), _cx("cccc", "SAF-H1", "SAF-H2")]
    p = new["provenance"]
    p["fmu"]["sha256"] = "b" * 64
    p["packages"]["numpy"] = "2.1.0"
    p["code"]["commit"] = "2222222"
    p["date_utc"] = "2026-02-02T00:00:00+00:00"
    p["machine"]["node"] = "two"
    return new


def test_pure_diff_of_hand_made_summaries():
    diff = diff_summaries(OLD, _new(), old_label="A", new_label="B")
    by_id = {r.id: r for r in diff.requirements}
    assert [r.id for r in diff.requirements] == ["SAF-H1", "SAF-H2", "GONE", "ADDED"]
    flip = by_id["SAF-H1"]
    assert (flip.old_verdict, flip.new_verdict, flip.status) == ("PASS", "FAIL", "worse")
    assert flip.margin_shift == pytest.approx(-0.6)
    assert flip.upper_bound_shift == pytest.approx(0.29)
    assert by_id["SAF-H2"].status == "same" and by_id["SAF-H2"].margin_shift == pytest.approx(-0.1)
    assert by_id["GONE"].status == "removed" and by_id["GONE"].new_verdict is None
    assert by_id["ADDED"].status == "added" and by_id["ADDED"].margin_shift is None
    assert [r.id for r in diff.regressions] == ["SAF-H1"]
    assert {r.id for r in diff.verdict_changes} == {"SAF-H1", "GONE", "ADDED"}

    assert [c.key for c in diff.new_counterexamples] == ["cccc"]
    assert diff.new_counterexamples[0].failed_requirements == ("SAF-H1", "SAF-H2")
    assert [c.key for c in diff.vanished_counterexamples] == ["aaaa"]
    assert diff.kept_counterexamples == 1

    changes = {c.field: c for c in diff.provenance}
    assert changes["fmu.sha256"].old == "a" * 64 and changes["fmu.sha256"].new == "b" * 64
    assert changes["fmu.sha256"].evidence and changes["packages.numpy"].evidence
    assert changes["code.commit"].new == "2222222"
    assert not changes["machine.node"].evidence
    assert "date_utc" not in changes and "packages.scipy" not in changes
    assert [c.evidence for c in diff.provenance] == sorted(
        (c.evidence for c in diff.provenance), reverse=True
    )  # evidence first

    text = format_diff(diff)
    assert re.search(r"SAF-H1\s+PASS\s+FAIL\s+worse", text)
    assert "1 new, 1 vanished, 1 in both" in text
    assert "new      cccc" in text and "vanished aaaa" in text
    assert f"fmu.sha256: {'a' * 64} -> {'b' * 64}" in text


def test_verdict_kinds_rank_worse_better_or_changed():
    def status(old: str, new: str) -> str:
        a = {"requirements": [_requirement("R", old, None, None)]}
        b = {"requirements": [_requirement("R", new, None, None)]}
        return diff_summaries(a, b).requirements[0].status

    assert status("NO COUNTEREXAMPLE", "FAIL") == "worse"
    assert status("INCONCLUSIVE", "PASS") == "better"
    assert status("INCONCLUSIVE", "NO COUNTEREXAMPLE") == "changed"  # other mode, same strength
    assert status("PASS", "N/A") == "changed"


def test_identical_summaries_and_a_paper_style_summary():
    diff = diff_summaries(OLD, copy.deepcopy(OLD))
    assert not diff.verdict_changes and not diff.provenance
    assert not diff.new_counterexamples and not diff.vanished_counterexamples
    assert "provenance: identical" in format_diff(diff)
    empty = diff_summaries({}, {"provenance": {"seeds": {"gpas": 2}}})  # no requirements
    assert empty.requirements == () and [c.field for c in empty.provenance] == ["seeds.gpas"]


def test_html_page_is_self_contained_and_names_the_changes():
    page = render_diff(diff_summaries(OLD, _new(), old_label="A", new_label="B"))
    html5lib.HTMLParser(strict=False).parse(page)
    assert "<script" not in page and "<link" not in page and "http" not in page
    assert "cccc" in page and "aaaa" in page and "b" * 64 in page
    assert 'id="req-SAF-H1"' in page and "worse" in page
    assert page.count("<style>") == 1  # the shared stylesheet, inline


def _campaign(tmp_path: Path, name: str, *extra: str) -> Path:
    out = tmp_path / name
    args = ["verify", "--problem", "acc", "--controller", "lbsc", "--examples", "6"]
    args += ["--duration", "12", "--no-compare", "--no-progress", "--workers", "2"]
    main([*args, *extra, "--out", str(out)])  # its exit code is the verdict's: not tested here
    assert (out / "summary.json").is_file()
    return out


@pytest.mark.slow
def test_diff_of_two_real_campaigns(tmp_path, capsys):
    # old: a catalogue that claims SAF-H only at 90 % (PASS on 6 scenarios), seed 7
    catalogue = tomllib.loads((ACC / "requirements.toml").read_text())
    for r in catalogue["requirement"]:
        if r["id"] == "SAF-H":
            r["target"] = 0.9
    lax = tmp_path / "lax.toml"
    lax.write_text(tomli_w.dumps(catalogue))
    old = _campaign(tmp_path, "old", "--catalogue", str(lax), "--seed", "7")
    # new: the default catalogue and a ten times more aggressive barrier gain, seed 8
    acc = tmp_path / "acc"
    (acc / "scenarios").mkdir(parents=True)
    (acc / "campaigns").mkdir()
    base = (ACC / "scenarios" / "ames2014.toml").read_text()
    assert "\ncbf_alpha1 = 5.0\n" in base
    (acc / "scenarios" / "ames2014.toml").write_text(
        base.replace("\ncbf_alpha1 = 5.0\n", "\ncbf_alpha1 = 50.0\n")
    )
    campaign = (ACC / "campaigns" / "default.toml").read_text()
    (acc / "campaigns" / "default.toml").write_text(campaign)
    new = _campaign(tmp_path, "new", "--campaign", str(acc / "campaigns" / "default.toml"))
    capsys.readouterr()

    assert main(["report", "diff", str(old), str(new), "--out", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    old_req = {r["id"]: r for r in json.loads((old / "summary.json").read_text())["requirements"]}
    assert old_req["SAF-H"]["verdict"] == "PASS"
    assert re.search(r"SAF-H\s+PASS\s+INCONCLUSIVE\s+worse", out)
    assert "catalogue_sha256: " in out and "seeds.campaign: 7 -> 20261215" in out
    shift = re.search(r"SAF-H .* \(([-+][0-9.e-]+)\)", out)
    assert shift and float(shift.group(1)) != 0.0  # the barrier gain moved the worst margin
    page = (tmp_path / "d" / "diff.html").read_text()
    assert "catalogue_sha256" in page and (tmp_path / "d" / "diff.txt").read_text() in out


def test_a_directory_without_summary_is_exit_2_naming_it(tmp_path, capsys):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "summary.json").write_text(json.dumps(OLD))
    missing = tmp_path / "not-a-campaign"
    missing.mkdir()
    assert main(["report", "diff", str(tmp_path / "a"), str(missing)]) == 2
    assert str(missing) in capsys.readouterr().err


def test_report_keeps_its_paper_form():
    args = _parser().parse_args(["report", "--paper", "--out", "X"])
    assert args.out == "X" and args.report_command is None and args.paper
    args = _parser().parse_args(["report", "diff", "A", "B"])
    assert (args.old, args.new, args.out, args.report_command) == ("A", "B", None, "diff")
    with pytest.raises(SystemExit) as exc:
        main(["report", "--paper"])
    assert exc.value.code == 2


def test_code_record_editable_checkout_asks_git():
    record = prov.code_record()
    if prov._dev_checkout() is None:
        pytest.skip("not an editable or source checkout")
    assert record["source"].startswith("git at run time")
    assert re.fullmatch(r"[0-9a-f]{40}", record["commit"]) and isinstance(record["dirty"], bool)
    assert record["commit"][:12] in prov.code_version(record)


def test_code_record_of_a_normal_install(monkeypatch):
    monkeypatch.setattr(prov, "_dev_checkout", lambda: None)
    record = prov.code_record()
    try:
        from lbsc_fmi import _version
    except ImportError:
        pytest.skip("no build-time version file (never built)")
    assert record["source"] == "build: setuptools-scm version file"
    assert record["commit"] == (_version.commit or "g")[1:] or record["commit"] is None
    assert record["version"] == lbsc_fmi.__version__ == _version.version


def test_code_record_from_the_version_string_alone(monkeypatch):
    monkeypatch.setattr(prov, "_dev_checkout", lambda: None)
    monkeypatch.setitem(sys.modules, "lbsc_fmi._version", None)  # the import fails
    monkeypatch.delattr(lbsc_fmi, "_version", raising=False)
    monkeypatch.setattr(lbsc_fmi, "__version__", "0.1.1.dev3+gabc1234f.d20261215")
    record = prov.code_record()
    assert (record["commit"], record["dirty"]) == ("abc1234f", True)
    monkeypatch.setattr(lbsc_fmi, "__version__", "0.1.0")
    assert prov.code_record()["commit"] is None
    assert prov.code_version(prov.code_record()) == "0.1.0"


def _req(rid: str, verdict: str, k: int, n: int, worst: float | None) -> dict:
    return {**_requirement(rid, verdict, worst, 0.3), "violations": k, "n": n}


def test_new_in_envelope_violations_are_worse_even_with_the_same_verdict():
    # issue 22: COMF-JERK 0/37 -> 1/36 (margin +0.076 -> -0.048), COMF-ACCEL 0/36 -> 3/36
    old = {
        "requirements": [
            _req("COMF-JERK", "INCONCLUSIVE", 0, 37, 0.076),
            _req("COMF-ACCEL", "INCONCLUSIVE", 0, 36, 0.2),
            _req("GROW", "FAIL", 2, 40, -0.1),  # the rate grows: 2/40 -> 3/30
            _req("FALL", "FAIL", 3, 30, -0.1),  # the rate falls: 3/30 -> 3/40
            _req("CROSS", "PASS", 0, 40, 0.01),  # the margin alone goes below 0
            _req("HEAL", "INCONCLUSIVE", 2, 36, -0.3),  # violations vanish, margin >= 0
            _req("MIXED", "FAIL", 1, 10, -0.1),  # more violations, margin back >= 0
            _req("STILL", "FAIL", 3, 30, -0.1),  # nothing but the margin moves
            _req("RANK", "FAIL", 1, 10, -0.1),  # FAIL -> INCONCLUSIVE: the verdict decides
            _req("NA", "N/A", 0, 0, None),
        ]
    }
    new = {
        "requirements": [
            _req("COMF-JERK", "INCONCLUSIVE", 1, 36, -0.048),
            _req("COMF-ACCEL", "INCONCLUSIVE", 3, 36, 0.1),
            _req("GROW", "FAIL", 3, 30, -0.1),
            _req("FALL", "FAIL", 3, 40, -0.1),
            _req("CROSS", "PASS", 0, 40, -0.01),
            _req("HEAL", "INCONCLUSIVE", 0, 36, 0.1),
            _req("MIXED", "FAIL", 2, 10, 0.1),
            _req("STILL", "FAIL", 3, 30, -0.5),
            _req("RANK", "INCONCLUSIVE", 5, 10, -0.2),
            _req("NA", "N/A", 0, 0, None),
        ]
    }
    diff = diff_summaries(old, new)
    status = {r.id: r.status for r in diff.requirements}
    assert status == {
        "COMF-JERK": "worse",
        "COMF-ACCEL": "worse",
        "GROW": "worse",
        "FALL": "better",
        "CROSS": "worse",
        "HEAL": "better",
        "MIXED": "worse",
        "STILL": "same",
        "RANK": "better",
        "NA": "same",
    }
    by_id = {r.id: r for r in diff.requirements}
    jerk = by_id["COMF-JERK"].reasons
    assert any("violations appear: 0/37 -> 1/36" in why for why in jerk)
    assert any("worst margin" in why and "below 0" in why for why in jerk)
    assert by_id["STILL"].reasons == () and by_id["RANK"].reasons == ()
    assert {r.id for r in diff.regressions} == {"COMF-JERK", "COMF-ACCEL", "GROW", "CROSS", "MIXED"}

    text = format_diff(diff)
    assert re.search(r"COMF-JERK\s+INCONCLUSIVE\s+INCONCLUSIVE\s+worse", text)
    assert re.search(r"COMF-ACCEL\s+INCONCLUSIVE\s+INCONCLUSIVE\s+worse", text)
    assert "worse: in-envelope violations appear: 0/36 -> 3/36" in text
    assert "worse / better: " in text and "from 0 or above to below 0" in text
    page = render_diff(diff)
    html5lib.HTMLParser(strict=False).parse(page)
    assert 'id="change-rule"' in page and "in-envelope violations appear" in page
    assert "5 for the worse" in page


def test_provenance_names_the_controller_problem_catalogue_engine_and_core():
    def summary(controller: str, **prov: object) -> dict:
        base = copy.deepcopy(OLD)
        base["controller"] = controller
        base["mode"] = "statistical"
        base["provenance"].update(
            problem="acc",
            core="compiled",
            engine="native",
            engine_emulation=None,
            numerics={"blas": [{"library": "a.so"}, {"library": "b.so"}]},
        )
        base["provenance"].update(prov)
        return base

    same = diff_summaries(summary("lbsc"), summary("lbsc"))
    assert same.provenance == ()
    # the order the BLAS libraries were loaded in is no difference
    shuffled = summary("lbsc", numerics={"blas": [{"library": "b.so"}, {"library": "a.so"}]})
    assert diff_summaries(summary("lbsc"), shuffled).provenance == ()

    diff = diff_summaries(
        summary("lbsc"),
        summary(
            "lbsc-paper",
            problem="ccc",
            catalogue_sha256="d" * 64,
            core="reference",
            engine="libcosim",
            engine_emulation="libcosim",
            workers=4,
        ),
    )
    changes = {c.field: c for c in diff.provenance}
    assert (changes["controller"].old, changes["controller"].new) == ("lbsc", "lbsc-paper")
    for field in (
        "controller",
        "problem",
        "catalogue_sha256",
        "core",
        "engine",
        "engine_emulation",
    ):
        assert changes[field].evidence, field
    assert not changes["workers"].evidence
    assert "mode" not in changes  # equal on both sides
    page = render_diff(diff)
    assert "6 evidence provenance difference(s)" in page
    assert "controller: lbsc -> lbsc-paper" in format_diff(diff)
    # a summary whose provenance lacks the coupling: the top level's, else gauss-seidel
    old = {"controller": "lbsc", "coupling": "jacobi", "provenance": {}}
    assert [c.field for c in diff_summaries(old, {"controller": "lbsc"}).provenance] == ["coupling"]


@pytest.mark.slow
def test_diff_of_two_controllers_names_the_controller(tmp_path, capsys):
    a = _campaign(tmp_path, "a")
    b = tmp_path / "b"
    args = ["verify", "--problem", "acc", "--controller", "lbsc-paper", "--examples", "6"]
    args += ["--duration", "12", "--no-compare", "--no-progress", "--workers", "2"]
    main([*args, "--out", str(b)])
    capsys.readouterr()
    assert main(["report", "diff", str(a), str(b), "--out", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert "  controller: lbsc -> lbsc-paper" in out
    assert "numerics.blas" not in out  # the same machine
    page = (tmp_path / "d" / "diff.html").read_text()
    match = re.search(r"(\d+) evidence provenance difference", page)
    assert match and int(match.group(1)) >= 1
