"""The compiled GP window's result codes, named once in ``window_codes.h`` (read here at import;
``_cwindow.c`` includes it): :data:`UpdateResult`, what ``Window.update`` returns, and
:data:`RefitFlag`, why ``observe_all`` asks a channel to refit."""

from __future__ import annotations

from enum import IntEnum, IntFlag
from typing import Any

from lbsc_fmi._c_codes import c_codes

__all__ = ["RefitFlag", "UpdateResult"]

#: ACCEPTED, REJECTED (non-finite, skipped), REFIT_DUE (accepted, not factorized)
UpdateResult: Any = c_codes("UpdateResult", __name__, "window_codes.h", "LBSC_GP_UPDATES", IntEnum)
#: FIRST_FULL, SURPRISE, SCHEDULE_DUE (bits)
RefitFlag: Any = c_codes("RefitFlag", __name__, "window_codes.h", "LBSC_GP_REFIT_FLAGS", IntFlag)
