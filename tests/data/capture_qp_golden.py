"""Write tests/data/qp_golden.npz: the QP solver's outputs on tests/test_qp.py's
golden_cases(). Run it only to re-baseline on purpose (python tests/data/capture_qp_golden.py):
test_golden_outputs_are_unchanged guards that a change to the solver leaves them as they are
(bit for bit in closed form, to rounding where quadprog solves)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from test_qp import GOLDEN, golden_results

if __name__ == "__main__":
    results = golden_results()
    np.savez_compressed(GOLDEN, **results)
    print(f"{GOLDEN}: {len(results['status'])} results")
