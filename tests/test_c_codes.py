"""Codes named once, in a C header: the Python enums read the header the C extensions were
compiled from (``lbsc_fmi/_c_codes.py``), agree with what the extensions report, and a header
the parser does not fully understand fails at once, naming what is wrong."""

from __future__ import annotations

import sys
from enum import IntEnum, IntFlag
from importlib.resources import files
from pathlib import Path
from typing import Any

import pytest

from lbsc_fmi._c_codes import CHeaderError, c_codes, parse_codes
from lbsc_fmi.control.gp.codes import RefitFlag, UpdateResult
from lbsc_fmi.plant.fast_io import StepError

HEADERS = [
    # (enum, package, header, macro, prefix of the compiled module's constants)
    (StepError, "lbsc_fmi.plant", "step_errors.h", "LBSC_STEP_ERRORS", "E_"),
    (UpdateResult, "lbsc_fmi.control.gp", "window_codes.h", "LBSC_GP_UPDATES", "UPDATE_"),
    (RefitFlag, "lbsc_fmi.control.gp", "window_codes.h", "LBSC_GP_REFIT_FLAGS", "REFIT_"),
]


def _header(package: str, header: str) -> str:
    return files(package).joinpath(header).read_text(encoding="utf-8")


def _compiled(package: str) -> object:
    name = "lbsc_fmi.plant._cstep" if package == "lbsc_fmi.plant" else f"{package}._cwindow"
    return pytest.importorskip(name, reason="the C extension is not built")


@pytest.mark.parametrize(("codes", "package", "header", "macro", "prefix"), HEADERS)
def test_the_enum_is_the_header_and_the_compiled_module(codes, package, header, macro, prefix):
    entries = parse_codes(_header(package, header), macro, flags=issubclass(codes, IntFlag))
    assert [(m.name, m.value, m.description) for m in codes] == entries
    module = _compiled(package)
    compiled = {k[len(prefix) :]: getattr(module, k) for k in dir(module) if k.startswith(prefix)}
    assert compiled == {m.name: m.value for m in codes}


def test_the_known_codes():
    """What the Python side uses exists (a header renaming one fails here, not mid-run)."""
    assert issubclass(StepError, IntEnum) and issubclass(RefitFlag, IntFlag)
    assert {"CLOSED", "SET_EXO", "GET_Y", "NONFINITE", "SET_U", "DO_STEP", "BAD_EXO", "BAD_U"} == {
        m.name for m in StepError
    }
    assert {m.name for m in UpdateResult} == {"ACCEPTED", "REJECTED", "REFIT_DUE"}
    assert {m.name for m in RefitFlag} == {"FIRST_FULL", "SURPRISE", "SCHEDULE_DUE"}


def test_observe_all_reports_the_flags_by_name():
    """The C core's flags, as observe_all returns them, are RefitFlag's: the first full window
    is FIRST_FULL, a due schedule SCHEDULE_DUE."""
    _cwindow: Any = _compiled("lbsc_fmi.control.gp")
    observe = _cwindow.observe_all
    mu, sigma = [0.0], [0.0]
    window = _cwindow.Window(1, 3)
    seen = [observe((window,), [(float(t),)], [0.1 * t], 1e9, False, mu, sigma) for t in range(4)]
    assert seen == [None, None, (RefitFlag.FIRST_FULL,), None]
    due = _cwindow.Window(1, 3, 2, 2)
    seen = [observe((due,), [(float(t),)], [0.1 * t], 1e9, False, mu, sigma) for t in range(2)]
    assert seen == [None, (RefitFlag.SCHEDULE_DUE,)]
    assert due.update((5.0,), float("nan")) == UpdateResult.REJECTED


GOOD = """
/* a comment, X(NOT, 9, "an entry") */
#define LBSC_T(X)          \\
    X(A, 1, "one")  /* c */ \\
    X(B, 0x2, "two")        \\
    X(C, 4, "four")
"""


def test_a_header_is_parsed_in_order_with_comments_and_hex():
    expected = [("A", 1, "one"), ("B", 2, "two"), ("C", 4, "four")]
    assert parse_codes(GOOD, "LBSC_T", flags=True) == expected


@pytest.mark.parametrize(
    ("text", "flags", "says"),
    [
        (GOOD, False, "expected one '#define LBSC_U(X)', found 0"),
        (GOOD + GOOD, False, "found 2"),
        (GOOD.replace('X(B, 0x2, "two")', 'X(B, 1, "two")'), False, "value repeated: 1"),
        (GOOD.replace("X(C, 4", "X(A, 4"), False, "name repeated: A"),
        (GOOD.replace('X(C, 4, "four")', "X(C, 4)"), False, "not an X(NAME"),
        (GOOD.replace('X(B, 0x2, "two")', 'X(B, two, "two")'), False, "not an X(NAME"),
        (GOOD.replace("        \\\n    X(C", "\n    X(C"), False, "outside any #define"),
        (GOOD.replace('X(C, 4, "four")', 'X(C, 3, "three")'), True, "single bit: C"),
        (GOOD.replace('X(A, 1, "one")', 'X(A, 0, "none")'), True, "single bit: A"),
        ("#define LBSC_T(X)\n", False, "no entries"),
    ],
)
def test_a_wrong_header_fails_loudly(text, flags, says):
    macro = "LBSC_U" if "LBSC_U" in says else "LBSC_T"
    with pytest.raises(CHeaderError, match=r"\b" + macro) as caught:
        parse_codes(text, macro, flags=flags)
    assert says in str(caught.value)


def test_c_codes_reads_the_header_of_a_package(tmp_path: Path, monkeypatch):
    package = tmp_path / "codes_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "t.h").write_text(GOOD)
    monkeypatch.syspath_prepend(str(tmp_path))
    codes = c_codes("T", "codes_pkg.mod", "t.h", "LBSC_T", IntFlag)
    assert codes.B == 2 and codes.B.description == "two" and codes.__module__ == "codes_pkg.mod"
    assert codes.A | codes.C == 5
    (package / "t.h").write_text(GOOD.replace('X(C, 4, "four")', 'X(C, 3, "three")'))
    with pytest.raises(CHeaderError, match="single bit"):
        c_codes("T", "codes_pkg.mod", "t.h", "LBSC_T", IntFlag)
    sys.modules.pop("codes_pkg", None)
