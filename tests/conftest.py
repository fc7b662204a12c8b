"""Test-suite settings. Under CI (the ``CI`` environment variable is set), hypothesis draws
its examples deterministically, so a CI run is reproducible: a property that fails there
fails again on the same examples. Local runs keep drawing new examples (and keep the ones that
failed in the example database), which is how new counterexamples are found."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
