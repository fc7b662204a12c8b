"""Units as a reader writes them: exponents raised (m2/s2 -> m²/s²), and a bare "1" or dash
(a dimensionless number) said in words."""

from __future__ import annotations

import re

__all__ = ["pretty_axis", "pretty_unit"]

_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
_DIMENSIONLESS = {"1", "-", "\u2013", "\u2014", "none", "dimensionless"}


def pretty_unit(unit: str | None, dimensionless: str = "dimensionless") -> str:
    """``m2/s2`` -> ``m²/s²``; ``1`` (or a dash) -> ``dimensionless`` (or the word given)."""
    if not unit:
        return ""
    unit = unit.strip()
    if unit.lower() in _DIMENSIONLESS:
        return dimensionless
    return re.sub(
        r"(?<=[A-Za-z\u00b5\u03bc)])(\^?)(-?\d+)",
        lambda m: m.group(2).translate(_SUPERSCRIPT),
        unit,
    )


def pretty_axis(label: str) -> str:
    """An axis label ``name [unit]`` with its unit made readable."""
    if "[" not in label or not label.endswith("]"):
        return label
    head, unit = label[: label.rfind("[")], label[label.rfind("[") + 1 : -1]
    return f"{head}[{pretty_unit(unit)}]"
