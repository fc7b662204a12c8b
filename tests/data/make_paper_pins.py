"""Write tests/data/paper_compare_pinned.json: the pins tests/test_paper_pinned.py checks.

Run it only to re-baseline on purpose (``python tests/data/make_paper_pins.py``), and say why
in the commit. What it records, per controller of the paper scenario's comparison:

* the compiled core's run: per record column (compute times excepted) the SHA-256 of its
  float64 bytes and its values at 26 rows (every 4 s). The compiled core's results are
  the same bits on every x86-64 CPU (README, "Reproducibility"); ``platform`` says what they
  were made with;
* per column the tolerance the reference core is held to: ten times the largest difference,
  over every row, between the pinned run and the reference core run under each CPU emulation
  of ``EMULATIONS`` (OpenBLAS kernels, NumPy SIMD levels, glibc's non-FMA libm), each in a fresh
  process, plus 1e-12 of the column's scale.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

PINS = Path(__file__).with_name("paper_compare_pinned.json")
ROWS = [*range(0, 5000, 200), 4999]  # every 4 s of the 100-s episode, and its last row
#: The CPUs the reference core's spread is measured on (environment variables).
EMULATIONS = {
    "default": {},
    "OpenBLAS Haswell": {"OPENBLAS_CORETYPE": "Haswell"},
    "OpenBLAS Sandybridge": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "OpenBLAS Prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "NumPy x86-64-v2": {"NPY_DISABLE_CPU_FEATURES": "X86_V3,X86_V4,AVX512_ICL,AVX512_SPR"},
    "glibc without FMA": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA"},
}
TOLERANCE_FACTOR = 10.0


def run(core: str, out: Path) -> None:
    """The five controllers on the paper scenario with ``core``, columns saved to ``out``."""
    from lbsc_fmi.experiments import compare
    from lbsc_fmi.master import TIMING_COLUMNS
    from lbsc_fmi.problems.ccc import paper_scenario
    from lbsc_fmi.settings import RunSettings

    runs = compare(paper_scenario(), settings=RunSettings(core=core))
    arrays = {}
    for name, (result, _) in runs.items():
        trajectory = result.trajectory
        for column in trajectory.columns:
            if column not in TIMING_COLUMNS:
                arrays[f"{name}/{column}"] = np.ascontiguousarray(trajectory[column], np.float64)
    np.savez(out, **arrays)


def _in_fresh_process(core: str, env: dict[str, str], out: Path) -> dict[str, np.ndarray]:
    code = f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
    code += (
        f"import make_paper_pins as m; m.run({core!r}, __import__('pathlib').Path({str(out)!r}))"
    )
    subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1", **env},
        check=True,
    )
    with np.load(out) as data:
        return {k: data[k] for k in data.files}


def main() -> None:
    import fmpy

    from lbsc_fmi.verification.results.provenance import numerics_platform

    with tempfile.TemporaryDirectory() as tmp:
        pinned = _in_fresh_process("compiled", {}, Path(tmp) / "compiled.npz")
        spread = dict.fromkeys(pinned, 0.0)
        for label, env in EMULATIONS.items():
            ref = _in_fresh_process("reference", env, Path(tmp) / "reference.npz")
            for key, values in pinned.items():  # over every row, not only the pinned ones
                gap = np.abs(ref[key] - values)
                spread[key] = max(spread[key], float(np.nanmax(gap, initial=0.0)))
            print(f"{label}: reference core measured", flush=True)
    out: dict[str, object] = {
        "platform": {
            "machine": platform.machine(),
            "numpy": np.__version__,
            "fmpy": fmpy.__version__,
            "made_on": numerics_platform()["cpu"],
        },
        "rows": ROWS,
        "tolerance_rule": f"{TOLERANCE_FACTOR:g} x the reference core's largest difference "
        f"from the pins under {', '.join(EMULATIONS)}, + 1e-12 x the column's scale",
        "controllers": {},
    }
    for key, values in pinned.items():
        controller, column = key.split("/", 1)
        entry = out["controllers"].setdefault(controller, {"steps": len(values), "columns": {}})  # type: ignore[union-attr]
        scale = float(np.nanmax(np.abs(values), initial=0.0))
        entry["columns"][column] = {
            "sha256": hashlib.sha256(values.tobytes()).hexdigest()[:24],
            "samples": [None if np.isnan(v) else float(v) for v in values[ROWS]],
            "tolerance": TOLERANCE_FACTOR * spread[key] + 1e-12 * scale,
        }
    PINS.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {PINS}")


if __name__ == "__main__":
    main()
