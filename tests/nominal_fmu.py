"""The nominal controller of tests/data/nominal/ (a cruise control, pythonfmu), built."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

SOURCE = Path(__file__).parent / "data" / "nominal" / "speed_controller.py"


def build_nominal(dest: Path) -> Path:
    """``SpeedController.fmu`` built by pythonfmu in ``dest`` (which must exist)."""
    shutil.copy(SOURCE, dest)
    built = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", SOURCE.name, "-d", "."],
        cwd=dest,
        capture_output=True,
        text=True,
    )
    assert built.returncode == 0, built.stdout + built.stderr
    return dest / "SpeedController.fmu"
