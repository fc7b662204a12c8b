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


# After load: every table no wider than its container, the page no wider than the window.
_FIT_SCRIPT = """<script>
window.addEventListener("load", () => {
  const out = [];
  document.querySelectorAll("table").forEach((t, i) => {
    const box = t.parentElement;
    if (t.scrollWidth > box.clientWidth + 1) {
      out.push(`table ${i} (${t.id || t.className}) ${t.scrollWidth} > ${box.clientWidth}`);
    }
  });
  const page = document.documentElement;
  if (page.scrollWidth > window.innerWidth + 1) {
    out.push(`page ${page.scrollWidth} > ${window.innerWidth}`);
  }
  const pre = document.createElement("pre");
  pre.id = "fit-result";
  pre.textContent = "FIT:" + JSON.stringify({width: window.innerWidth, overflow: out});
  document.body.appendChild(pre);
});
</script>"""


def _probe(html: Path, script: str, tag: str, width: int) -> str:
    """Lay ``html`` out ``width`` px wide with ``script`` injected (it appends a <pre> with
    ``tag:`` and a JSON value) and return that JSON text."""
    probe = html.with_name(f"{html.stem}-{tag.lower()}.html")
    probe.write_text(html.read_text().replace("</body>", script + "</body>"))
    assert CHROMIUM is not None
    proc = subprocess.run(
        [
            CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
            f"--window-size={width},2000", "--dump-dom", probe.resolve().as_uri(),
        ],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    match = re.search(tag + r":([\[{].*?[\]}])</pre>", proc.stdout.replace("&gt;", ">"))
    assert match, proc.stdout[-2000:] + proc.stderr[-2000:]
    return match.group(1).replace("&amp;", "&")


def _overflow(html: Path, width: int = 1400) -> list[str]:
    """What overflows its box when ``html`` is laid out ``width`` px wide (empty: all fits)."""
    result = json.loads(_probe(html, _FIT_SCRIPT, "FIT", width))
    assert result["width"] == width
    return list(result["overflow"])


def _wide_summary(controller: str, k: int, margin: float, upper: float) -> dict:
    """A summary with what made the diff overflow (issue 22): long titles, verdict badges,
    units, hashes and commands."""
    requirements = [
        {
            "id": f"COMF-LONG-ID-{i}",
            "title": "Ride comfort: windowed acceleration within ISO 15622's limits",
            "verdict": "INCONCLUSIVE",
            "n": 37,
            "violations": k,
            "worst_margin": margin - 0.01 * i,
            "margin_unit": "m/s3",
            "upper_bound": upper,
        }
        for i in range(6)
    ]
    counterexamples = [
        {
            "name": f"scenario-{i:05d}",
            "key": f"{i:020x}",
            "failed_requirements": ["COMF-LONG-ID-0", "COMF-LONG-ID-1"],
            "replay_command": f"lbsc-fmi replay /a/long/path/counterexamples/{controller}-"
            f"{i:040x}.toml",
        }
        for i in range(k)
    ]
    command = f"lbsc-fmi verify --problem acc --controller {controller}"
    command += " --examples 37 --duration 20 --no-compare --no-progress --out /a/long/dir" * 2
    return {
        "title": f"lbsc-fmi verification of {controller} on acc (statistical, 37 scenarios)",
        "controller": controller,
        "verdict": "INCONCLUSIVE",
        "requirements": requirements,
        "scenarios": {"total": 40, "passed": 37 - k, "failed": k},
        "counterexamples": counterexamples,
        "provenance": {
            "problem": "acc",
            "catalogue_sha256": controller[0] * 64 if k else "c" * 64,
            "command": command,
        },
    }


def test_diff_report_fits_its_box_on_screen_and_in_print(out: Path) -> None:
    dirs = []
    for name, summary in (
        ("old", _wide_summary("lbsc", 0, 0.07576, 0.0777)),
        ("new", _wide_summary("lbsc-paper", 3, -0.04821, 0.2345)),
    ):
        (out / name).mkdir()
        (out / name / "summary.json").write_text(json.dumps(summary))
        dirs.append(str(out / name))
    proc = _cli("report", "diff", *dirs, "--out", str(out / "diff"))
    assert re.search(r"COMF-LONG-ID-0\s+INCONCLUSIVE\s+INCONCLUSIVE\s+worse", proc.stdout)
    html = out / "diff" / "diff.html"
    assert _overflow(html, 1400) == []
    text, pages = _print(html)
    assert 1 <= pages <= 10
    flat = " ".join(text.split())
    for header in ("Requirement", "Verdict", "Change", "Violations", "Worst", "Upper", "bound"):
        assert header in flat, header
    assert flat.count("Shift") >= 2  # both shift columns, the upper bound's the last
    assert flat.count("+0.157") == 6  # every row's last cell: the upper bound's shift
    assert "controller" in flat and "lbsc-paper" in flat


# After load (issue 22, the reports' figures): every element no wider than its container, and
# every SVG text inside its plot's viewBox (by the browser's own font metrics: a title cut at
# the right shows here).
_CUT_SCRIPT = """<script>
window.addEventListener("load", () => {
  const out = [];
  document.querySelectorAll("body *").forEach((e) => {
    const box = e.parentElement;
    if (e instanceof SVGElement && !(e instanceof SVGSVGElement)) return;
    // its widest fragment: a table flowing over columns is several boxes side by side
    const width = Math.max(0, ...Array.from(e.getClientRects(), (r) => r.width));
    if (box && box.clientWidth && width > box.clientWidth + 1) {
      out.push(`${e.tagName}.${e.getAttribute("class")} wider than its container`);
    }
  });
  document.querySelectorAll("svg.plot").forEach((svg) => {
    const r = svg.getBoundingClientRect();
    svg.querySelectorAll("text").forEach((t) => {
      const b = t.getBoundingClientRect();
      if (b.left < r.left - 1 || b.right > r.right + 1) out.push(`SVG text cut: ${t.textContent}`);
    });
  });
  const pre = document.createElement("pre");
  pre.textContent = "CUT:" + JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def _cut(html: Path, width: int = 1400) -> list[str]:
    """What is wider than its container, or cut off a plot, at ``width`` px (empty: none)."""
    return list(json.loads(_probe(html, _CUT_SCRIPT, "CUT", width)))


def _figures(html: str) -> list[tuple[str, str, str]]:
    """(title, svg, caption) of each figure of a report with one plot."""
    out = []
    for fig in re.findall(r"<figure.*?</figure>", html, re.S):
        svg = re.search(r"<svg.*?</svg>", fig, re.S)
        title = re.search(r"<title>(.*?)</title>", fig, re.S)
        caption = re.search(r"<figcaption[^>]*>(.*?)</figcaption>", fig, re.S)
        if svg and title and fig.count("<svg") == 1:
            out.append((title.group(1), svg.group(0), caption.group(1) if caption else ""))
    return out


def _ticks(svg: str, axis: str) -> list[str]:
    return re.findall(rf'<g class="{axis}-tick"><text [^>]*>([^<]*)</text>', svg)


def _rows(svg: str) -> dict[str, list[tuple[float, float]]]:
    """Each violation row's run and intervals (data units)."""
    rows = re.findall(r'class="violation-row" data-run="([^"]*)" data-intervals="([^"]*)"', svg)
    return {
        run: [(float(a), float(b)) for a, b in (p.split("/") for p in spans.split(";"))]
        for run, spans in rows
    }


def _number(label: str) -> float:
    return float(label.replace("\u2212", "-"))


def test_acc_report_figures_zooms_and_violation_bars(out: Path) -> None:
    proc = _cli("report", "--problem", "acc", "--out", str(out / "acc"))
    # The command line's table states lbsc's smallest h with significant digits, as the
    # report does (not "0.00").
    line = next(x for x in proc.stdout.splitlines() if x.startswith("lbsc "))
    assert " 0.00 " not in line and "0.00112" in line, line
    path = out / "acc" / "report.html"
    html = path.read_text()
    figures = _figures(html)
    main = [f for f in figures if f[0] == "Barrier h (true state) against its bounds"]
    zooms = [f for f in figures if "zoom around the worst margin" in f[0]]
    assert len(main) == 1 and len(zooms) >= 3
    # Main plot: one violation row per controller that leaves the safe set, each labelled
    # (no merged shading), on an axis that shows every worst violation.
    violators = _rows(main[0][1])
    assert {"lbsc-n", "cbf-clf-qp", "gpas"} <= set(violators)
    assert "lbsc" not in violators and "lbsc-paper" not in violators
    assert 'fill-opacity="0.10"' not in main[0][1]  # the old merged tint over the plot
    assert "symmetric-log" in main[0][2]
    y = [_number(t) for t in _ticks(main[0][1], "y")]
    assert min(y) <= -100 and any(-1 < t < 0 for t in y)  # -120 m and -0.1 m both on it
    for title, svg, caption in zooms:
        # The caption states the axes' ranges as drawn (first and last tick labels).
        xs, ys = _ticks(svg, "x"), _ticks(svg, "y")
        m = re.match(r"Zoom of the plot above: (\S+)\u2013(\S+) s, (\S+)\u2013(\S+) m;", caption)
        assert m, caption
        assert m.groups() == (xs[0], xs[-1], ys[0], ys[-1]), (title, caption, xs, ys)
        # Every controller that leaves the safe set inside the zoom's window has its bar.
        x0, x1 = _number(xs[0]), _number(xs[-1])
        expected = {
            run for run, spans in violators.items() if any(b >= x0 and a <= x1 for a, b in spans)
        }
        assert set(_rows(svg)) == expected, title
    # Nothing wider than its box at 1400 px, no SVG title cut at the right; in print every
    # zoom title whole.
    assert _cut(path, 1400) == []
    text, pages = _print(path)
    flat = " ".join(text.split())
    for title, _svg, _caption in zooms:
        assert title.replace("&#39;", "'") in flat, title
    # Sections flow in print: the short claims table and the scenario inputs share a page
    # (a page per section printed 12 half-empty pages).
    first = text.split("\f")[0]
    assert "Claims" in first and "Scenario inputs" in first, first[:400]
    assert pages <= 10, pages


def test_paper_report_magnitudes_units_and_page_breaks(out: Path) -> None:
    path = out / "paper-figures" / "report.html"
    _cli("report", "--paper", "--out", str(path.parent))
    figures = _figures(path.read_text())
    bode = [f for f in figures if "|G_i(j\u03c9)| at" in f[0]]
    assert len(bode) == 1  # the operating points' curves coincide: one panel, not copies
    assert "the same to" in bode[0][0]
    assert _number(_ticks(bode[0][1], "y")[0]) == 0  # a magnitude's axis starts at 0
    gp = [f for f in figures if "GP mean" in f[0]]
    assert gp and all("model error d [m/s\u00b2]" in svg for _t, svg, _c in gp)
    assert "channel units" not in path.read_text()
    text, _ = _print(path)
    pages = text.split("\f")
    # The claims table (a small table) is not split: one page holds all its rows.
    claims = [p for p in pages if "Evidence (this run)" in p]
    assert len(claims) == 1
    n = len(json.loads((path.parent / "summary.json").read_text())["claims"])
    assert len(re.findall(r"REPRODUCED|MEASURED", claims[0])) == n  # one badge per row


# After load: each requirement mark of each plot (its case, the plot's title, the ids it
# marks) and whether it lies whole inside its plot.
_MARK_SCRIPT = """<script>
window.addEventListener("load", () => {
  const out = [];
  document.querySelectorAll("svg.plot").forEach((svg) => {
    const r = svg.getBoundingClientRect();
    const title = svg.querySelector("title").textContent;
    const article = svg.closest("article");
    svg.querySelectorAll("g.requirement-mark").forEach((g) => {
      const b = g.getBoundingClientRect();
      const inside = b.width > 0 && b.left >= r.left - 1 && b.right <= r.right + 1
        && b.top >= r.top - 1 && b.bottom <= r.bottom + 1;
      out.push({case: article ? article.id : "", title: title,
                ids: g.dataset.requirement.split(" "), inside: inside});
    });
  });
  const pre = document.createElement("pre");
  pre.textContent = "MARKS:" + JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""
QUICK = Path(__file__).parent / "data" / "quick_campaign.toml"
#: the printable width of an A4 page at 96 px/inch: 210 mm less the 2 x 12 mm margins
PRINT_WIDTH = 703


def _print_layout(html: Path) -> Path:
    """A copy of ``html`` whose print rules apply on screen: laid out PRINT_WIDTH px wide, it
    is what a page holds."""
    copy = html.with_name(f"{html.stem}-as-printed.html")
    copy.write_text(html.read_text().replace("@media print", "@media all"))
    return copy


def _judged_titles(failed: list[str]) -> dict[str, str]:
    """Requirement id -> the title of the plot its violation is to be marked on (those with
    a plot in a cbf-clf-qp case: no GP plot)."""
    from lbsc_fmi.problems.ccc import binding, paper_scenario
    from lbsc_fmi.report.judged import GP_PLOTS, judged_column
    from lbsc_fmi.report.layout import report_layout
    from lbsc_fmi.verification.requirements.catalogue import load_catalogue

    layout = report_layout(binding(), paper_scenario())
    titles = {spec.column: spec.title for spec in layout.traced}
    reqs = {r.id: r for r in load_catalogue(None, binding()).requirement}
    judged = {rid: judged_column(reqs[rid], layout) for rid in failed}
    return {rid: titles[c] for rid, c in judged.items() if c is not None and c != GP_PLOTS}


@pytest.fixture(scope="module")
def ccc_pages(out: Path) -> tuple[Path, Path, dict, str]:
    """A small ccc campaign of cbf-clf-qp (it violates the CLF decay and the wheel force's
    comfort) and the page of its first counterexample, replayed: (report, case page, its
    summary, the replay's output)."""
    d = out / "ccc"
    _cli(
        "verify", "--controller", "cbf-clf-qp", "--campaign", str(QUICK), "--examples", "6",
        "--duration", "20", "--no-compare", "--no-progress", "--workers", "1", "--out", str(d),
        ok=(1,),
    )  # fmt: skip
    summary = json.loads((d / "summary.json").read_text())
    first = summary["counterexamples"][0]["replay_file"]
    proc = _cli("replay", str(d / first), "--out", str(d / "case"), ok=(1,))
    return d / "report.html", d / "case" / "case.html", summary, proc.stdout


def test_campaign_pages_fit_on_screen_and_in_print(ccc_pages: tuple) -> None:
    report, case, _summary, _ = ccc_pages
    for html in (report, case):
        assert _cut(html, 1400) == [], html.name
        assert _cut(_print_layout(html), PRINT_WIDTH) == [], html.name


def test_each_violation_is_marked_on_its_plot_in_the_browser(ccc_pages: tuple) -> None:
    report, case, summary, replay = ccc_pages
    failed = dict(re.findall(r"^\s+(\S+)\s+(fail)\s+margin", replay, re.M))
    marks = json.loads(_probe(case, _MARK_SCRIPT, "MARKS", 1400))
    expected = _judged_titles(list(failed))
    assert {"STB-CLF", "COMF-CHATTER"} & set(expected), expected  # not only barriers
    for rid, title in expected.items():
        on = [m for m in marks if rid in m["ids"]]
        assert [m["title"] for m in on] == [title] and on[0]["inside"], (rid, on)
    # the campaign report: every traced counterexample's violations, each on its plot
    marks = json.loads(_probe(report, _MARK_SCRIPT, "MARKS", 1400))
    number = {c["key"]: i for i, c in enumerate(summary["traced"], start=1)}
    checked = 0
    for c in summary["counterexamples"]:
        if c["key"] not in number:
            continue
        mine = [m for m in marks if m["case"] == f"case-{number[c['key']]}"]
        for rid, title in _judged_titles(c["failed_requirements"]).items():
            on = [m for m in mine if rid in m["ids"]]
            assert [m["title"] for m in on] == [title] and on[0]["inside"], (c["name"], rid)
            checked += 1
    assert checked >= 2


def test_printed_case_carries_its_scenario_and_pages_stay_few(ccc_pages: tuple) -> None:
    import tomllib

    from lbsc_fmi.report.html import _scalar

    report, case, summary, _ = ccc_pages
    text, pages = _print(case)
    flat = " ".join(text.split())
    scenario = tomllib.loads(
        (case.parent.parent / summary["counterexamples"][0]["replay_file"]).read_text()
    )
    assert "Scenario data" in flat and "(collapsed" not in flat
    assert f"plant \u203a M {_scalar(scenario['plant']['M'])}" in flat  # 1486, not 1486.18...
    # Bound: its margins, 5 trajectory plots (headway with its zoom), 3 STL requirements with
    # 7 plots and its data (metrics and scenario, in three columns) hold in 6 pages.
    assert 3 <= pages <= 6, pages
    text, pages = _print(report)
    # Bound: the title and the requirements (15 long rows) take 5 pages, the outcomes,
    # provenance and notes 3, each traced case (about 8 plots, its margins and data) 3.5 as
    # its plots flow and its data fills three columns: 22 for this campaign's 4 cases, where the
    # old print (every section and case on a page of its own, data tables unbroken) took 26.
    traced = len(summary["traced"])
    assert pages <= 8 + 3.5 * traced, (pages, traced)
    flat = " ".join(text.split())
    assert "The worst case of each requirement violated inside its envelope" in flat
    assert scenario["name"] in flat
