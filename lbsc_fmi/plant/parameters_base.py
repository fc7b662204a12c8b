"""What the plant parameter dataclasses of the problems share.

Their field names are the plant FMU's parameter names, so the fields are a start-value map,
and the wheel force a car applies is saturated to ``[-c_d m g, c_a m g]``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, ClassVar, Self

__all__ = ["FmuParameters"]


class FmuParameters:
    """Base of a frozen dataclass of FMU parameters with the fields ``c_a``, ``c_d``, ``g``
    and a mass (the subclass names its field in :attr:`mass`)."""

    if TYPE_CHECKING:
        __dataclass_fields__: ClassVar[dict[str, dataclasses.Field[Any]]]
        c_a: float
        c_d: float
        g: float

    @property
    def mass(self) -> float:
        raise NotImplementedError

    @property
    def u_min(self) -> float:
        """The lowest applied wheel force, -c_d m g [N]."""
        return -self.c_d * self.mass * self.g

    @property
    def u_max(self) -> float:
        """The highest applied wheel force, c_a m g [N]."""
        return self.c_a * self.mass * self.g

    def start_values(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    def replace(self, **changes: float) -> Self:
        return dataclasses.replace(self, **changes)

    def nonfinite(self) -> list[str]:
        """One message per field whose value is not a finite number."""
        out = []
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not math.isfinite(value):
                out.append(f"{field.name} must be finite, got {value!r}")
        return out
