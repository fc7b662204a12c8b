"""Text that is safe to put into HTML, SVG and XML: control characters removed, markup escaped."""

from __future__ import annotations

import re

__all__ = ["clean_text", "xml_escape"]

# XML 1.0 allows only tab, newline and carriage return below U+0020; html5lib's strict parser
# also rejects C1 controls and noncharacters. Error texts (ANSI colours, NUL) do contain them.
_FORBIDDEN = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f\ufdd0-\ufdef\ufffe\uffff]")


_ANSI = re.compile(r"\x1b\[[0-9;?]*[ -/]*[@-~]")


def clean_text(text: str) -> str:
    """``text`` without terminal colour codes, and with every other character that XML 1.0 or
    HTML forbids replaced by U+FFFD."""
    return _FORBIDDEN.sub("\ufffd", _ANSI.sub("", text))


def xml_escape(text: object) -> str:
    """``str(text)`` cleaned and escaped for element content and double- or single-quoted
    attribute values."""
    return (
        clean_text(str(text))
        .replace("&", "&amp;")
        .replace("<", "&lt;")
        .replace(">", "&gt;")
        .replace('"', "&quot;")
        .replace("'", "&#39;")
    )
