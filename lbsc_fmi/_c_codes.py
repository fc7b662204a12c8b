"""Named integer codes shared by C and Python, defined once in a C header.

A header lists each set as an X-macro, one ``X(NAME, value, "description")`` per entry::

    #define LBSC_STEP_ERRORS(X) \\
        X(CLOSED, 0, "the FMU instance is closed") \\
        X(SET_EXO, 1, "setting the exogenous inputs failed")

The C source expands the macro into its enum; :func:`c_codes` reads the same header (shipped
as package data) at import and builds the Python ``IntEnum`` / ``IntFlag``, so neither side
holds a number the other could disagree with. A header the parser does not understand
entirely raises :class:`CHeaderError` at import rather than giving a partial set.
"""

from __future__ import annotations

import enum
import re
from importlib.resources import files
from typing import Any

from lbsc_fmi.errors import LbscError

__all__ = ["CHeaderError", "c_codes", "parse_codes"]


class CHeaderError(LbscError, RuntimeError):
    """A header's X-macro list is missing, malformed or inconsistent."""


_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)
_ENTRY = re.compile(r'X\(\s*([A-Z][A-Z0-9_]*)\s*,\s*(0[xX][0-9A-Fa-f]+|\d+)\s*,\s*"([^"\\]+)"\s*\)')


def parse_codes(text: str, macro: str, *, flags: bool = False) -> list[tuple[str, int, str]]:
    """The ``(name, value, description)`` entries of ``#define macro(X) ...`` in ``text``, in
    order. Names and values are unique; with ``flags`` every value is a single bit."""
    logical = _COMMENT.sub(" ", text).replace("\\\n", " ")
    stray = re.search(r"^[ \t]*X\(.*$", logical, re.M)
    if stray:  # an entry line that no #define continues to: a lost backslash
        raise CHeaderError(f"{macro}: an X(...) entry outside any #define: {stray[0].strip()!r}")
    bodies = re.findall(rf"^[ \t]*#[ \t]*define[ \t]+{re.escape(macro)}\(X\)(.*)$", logical, re.M)
    if len(bodies) != 1:
        raise CHeaderError(f"{macro}: expected one '#define {macro}(X)', found {len(bodies)}")
    body = bodies[0]
    entries = [(m[1], int(m[2], 0), m[3]) for m in _ENTRY.finditer(body)]
    rest = _ENTRY.sub("", body).strip()
    if rest:
        raise CHeaderError(f'{macro}: not an X(NAME, value, "description") entry: {rest!r}')
    if not entries:
        raise CHeaderError(f"{macro}: no entries")
    for i, label in ((0, "name"), (1, "value")):
        seen = [e[i] for e in entries]
        repeated = sorted({str(v) for v in seen if seen.count(v) > 1})
        if repeated:
            raise CHeaderError(f"{macro}: {label} repeated: {', '.join(repeated)}")
    if flags:
        bad = [name for name, value, _ in entries if value <= 0 or value & (value - 1)]
        if bad:
            raise CHeaderError(f"{macro}: a flag must be a single bit: {', '.join(bad)}")
    return entries


def c_codes(
    name: str, module: str, header: str, macro: str, kind: type[enum.IntEnum | enum.IntFlag]
) -> Any:
    """The enum ``name`` (``kind``: IntEnum or IntFlag) of ``module`` built from ``macro`` in
    ``header``, a file of ``module``'s package. Each member's ``description`` is the header's
    text for it.

    Typed Any: its members come from the header's text, which a type checker does not read.
    """
    package = module.rpartition(".")[0]
    text = files(package).joinpath(header).read_text(encoding="utf-8")
    entries = parse_codes(text, macro, flags=issubclass(kind, enum.IntFlag))
    make: Any = kind  # the functional API, which typeshed types as the value constructor
    codes = make(name, [(n, v) for n, v, _ in entries], module=module)
    for n, _, description in entries:
        codes[n].description = description
    return codes
