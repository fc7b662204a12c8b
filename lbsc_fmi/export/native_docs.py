"""documentation/index.html of the native FMUs: what they need (libm), which platform's binary
they hold, how to build them for another, and how they run."""

from __future__ import annotations

import html
from collections.abc import Sequence

from lbsc_fmi.export.config import ControllerExport

__all__ = ["BUILD_COMMAND", "controller_documentation", "source_documentation"]

#: How to build a native FMU's binary from its sources/ (README, "The native controller FMU").
BUILD_COMMAND = (
    "cc -std=c99 -O2 -ffp-contract=off -shared -fPIC -fvisibility=hidden -I. *.c \\\n"
    "   -o ../binaries/&lt;platform&gt;/&lt;modelIdentifier&gt;.so -lm"
)


def _needs_and_build(platform: str, fmi_version: int) -> str:
    listed = "buildDescription.xml" if fmi_version == 3 else "modelDescription.xml's SourceFiles"
    return f"""<h2>What it needs</h2>
<p>Nothing but the C library and <b>libm</b>: a C99 binary, no Python, no libpython, no NumPy,
no BLAS, no environment variables. Any FMI {fmi_version}.0 co-simulation importer loads it
(FMPy, libcosim, the Reference FMUs' fmusim, commercial tools); two instances, or two such
FMUs, run side by side in one process.</p>
<p><b>Binaries it holds</b>: <code>binaries/{html.escape(platform)}/</code> (built by lbsc-fmi
on that platform).</p>
<h2>Building it for another platform</h2>
<p>The C sources are in <code>sources/</code> (listed in {listed}). With any C99 compiler, in
<code>sources/</code>:</p>
<pre>{BUILD_COMMAND}</pre>
<p>(<code>.dylib</code> on macOS; on Windows a <code>.dll</code> from the same files, e.g.
<code>cl /O2 /fp:precise /LD *.c</code>. <code>-ffp-contract=off</code> keeps the results the
same bits on every CPU.) The platform folder is FMI's: <code>linux64</code>,
<code>darwin64</code>, <code>win64</code> (FMI 2.0); <code>x86_64-linux</code>,
<code>aarch64-darwin</code>, <code>x86_64-windows</code> (FMI 3.0).</p>
"""


def controller_documentation(
    description: str, config: ControllerExport, platform: str, fmi_version: int
) -> str:
    ins = ", ".join((*config.measurements, *config.reference_inputs))
    outs = ", ".join((*config.inputs, *config.diagnostics))
    e = html.escape
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>lbsc-fmi native controller FMU</title></head>
<body>
<h1>lbsc-fmi native controller FMU</h1>
<p>{e(description)}</p>
{_needs_and_build(platform, fmi_version)}<h2>Running it</h2>
<ul>
<li><b>Step size.</b> The controller samples every {config.control_period} s; step it with that
communication step or a divisor of it. A larger step is an error.</li>
<li><b>Initialization.</b> The decision for the start time is made in initialization mode from
the measurements it was given (their start values are the exported scenario's initial plant
outputs), and taken again from scratch when a measurement that the plant computes from its
state alone changes there.</li>
<li><b>Parameters</b>: the controller design values <code>design.*</code>, fixed after
initialization. <code>resources/lbsc_native.txt</code> says what each sets in the
controller; one marked <code>fixed</code> there cannot take another value in this binary (the
FMU says so: export again with the new value).</li>
<li><b>Coupling.</b> Set <code>coupling_jacobi</code> in a Jacobi master (libcosim, FMPy's SSP
runner), which applies each decision one step later.</li>
<li><b>Data age.</b> The inputs are taken as fresh measurements.</li>
</ul>
<h2>Interface</h2>
<p><b>Inputs</b>: {e(ins)}</p>
<p><b>Outputs</b> (control inputs, then diagnostics): {e(outs)}</p>
</body></html>
"""


def source_documentation(
    scenario: str, names: Sequence[str], period: float, steps: int, platform: str, fmi_version: int
) -> str:
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>lbsc-fmi scenario source</title></head>
<body>
<h1>Scenario source: {html.escape(scenario)}</h1>
<p>Outputs {html.escape(", ".join(names))}, held constant over each {period} s step
({steps} steps; after the last, the last values).</p>
{_needs_and_build(platform, fmi_version)}</body></html>
"""
