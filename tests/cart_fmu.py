"""The cart of ``tests/data/cart/``, built: a copy of that directory with ``Cart.fmu`` (FMI
2.0, pythonfmu) and ``Cart3.fmu`` (FMI 3.0, pythonfmu3) made in it from ``cart.py`` and
``cart3.py``. The FMU's initial state is the start values of its outputs ``x`` and ``v``
(initial="exact"); it outputs no acceleration."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

DATA = Path(__file__).parent / "data" / "cart"


def build_cart(dest: Path) -> Path:
    """``dest`` (created) with the cart problem's files and both FMUs built; its problem
    file is ``dest / "problem.py"``."""
    shutil.copytree(DATA, dest, ignore=shutil.ignore_patterns("*.fmu", "__pycache__"))
    for tool, source, fmu in (
        ("pythonfmu", "cart.py", "Cart.fmu"),
        ("pythonfmu3", "cart3.py", "Cart3.fmu"),
    ):
        built = subprocess.run(
            [sys.executable, "-m", tool, "build", "-f", source, "-d", "."],
            cwd=dest,
            capture_output=True,
            text=True,
        )
        assert built.returncode == 0 and (dest / fmu).is_file(), built.stdout + built.stderr
    return dest
