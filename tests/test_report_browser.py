"""The three reports rendered by a real browser: headless Chromium prints each to PDF (no
console error, a sane page count) and the PDF's text carries the verdicts, the symbols that
tell them apart in black and white, and the evidence no collapsed section may hide.

Skipped only when Chromium is not installed (CI installs it, see .ci/run)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CHROMIUM = next((c for c in ("chromium", "chromium-browser") if shutil.which(c)), None)
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed"),
]
CONSOLE_ERRORS = re.compile(r"Uncaught|ERROR:CONSOLE|CONSOLE\(\d+\)\].*(?:Error|error)")


def _cli(*args: str, ok: tuple[int, ...] = (0,)) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [sys.executable, "-m", "lbsc_fmi.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    assert proc.returncode in ok, proc.stdout[-2000:] + proc.stderr[-2000:]
    return proc


def _print(html: Path) -> tuple[str, int]:
    """``html`` printed to PDF by Chromium: (the PDF's text, its page count)."""
    for tool in ("pdftotext", "pdfinfo"):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} is missing: install poppler-utils (CI does, see .ci/run)")
    pdf = html.with_suffix(".pdf")
    assert CHROMIUM is not None
    proc = subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-logging=stderr",
            "--v=0",
            "--no-pdf-header-footer",
            f"--print-to-pdf={pdf}",
            html.resolve().as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    errors = [line for line in proc.stderr.splitlines() if CONSOLE_ERRORS.search(line)]
    assert not errors, errors
    assert pdf.is_file() and pdf.read_bytes()[:5] == b"%PDF-", proc.stderr[-2000:]
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True)
    pages = int(re.search(r"^Pages:\s+(\d+)", info.stdout, re.M).group(1))  # type: ignore[union-attr]
    text = subprocess.run(
        ["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True
    ).stdout
    return text, pages


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("browser")


def test_paper_report_prints(out: Path) -> None:
    proc = _cli("report", "--paper", "--out", str(out / "paper"))
    summary_line = proc.stdout.strip().splitlines()[-1]
    assert re.fullmatch(r"\d+ of \d+ claims reproduced.*", summary_line), summary_line
    text, pages = _print(out / "paper" / "report.html")
    assert 4 <= pages <= 40
    flat = " ".join(text.split())
    assert summary_line in flat  # the report opens with the console's last line
    assert "✓ REPRODUCED" in flat
    if "NOT REPRODUCED" in flat:
        assert "✗ NOT REPRODUCED" in flat and "Why not:" in flat
    assert "not recorded" in flat or "null" not in flat
    assert "worst margin" in flat.lower()
    assert "zoom around the worst margin" in flat  # CBF-CLF-QP's headway dips below 25 m


def test_passing_campaign_prints(out: Path) -> None:
    d = out / "lbsc"
    _cli(
        "verify", "--problem", "acc", "--controller", "lbsc", "--examples", "3",
        "--duration", "8", "--no-compare", "--no-progress", "--out", str(d), ok=(0, 3),
    )  # fmt: skip
    summary = json.loads((d / "summary.json").read_text())
    assert summary["verdict"] != "FAIL"
    text, pages = _print(d / "report.html")
    assert 3 <= pages <= 40
    flat = " ".join(text.split())
    assert summary["verdict"] in flat
    for r in summary["requirements"]:
        assert r["verdict"] in flat
    assert "Metrics of this run" in flat and "Scenario data" in flat  # printed, not collapsed
    assert "✗" not in flat


def test_failing_campaign_prints(out: Path) -> None:
    d = out / "cbf"
    _cli(
        "verify", "--problem", "acc", "--controller", "cbf-clf-qp", "--examples", "3",
        "--no-compare", "--no-progress", "--out", str(d), ok=(1,),
    )  # fmt: skip
    summary = json.loads((d / "summary.json").read_text())
    text, pages = _print(d / "report.html")
    assert 3 <= pages <= 40
    flat = " ".join(text.split())
    assert summary["verdict"] in flat
    for r in summary["requirements"]:
        assert r["verdict"] in flat
    assert "✗ failed" in flat  # the failing scenario's status, marked for black and white
    assert "Metrics of this run" in flat and "safety violation steps" in flat
    assert "null" not in flat
