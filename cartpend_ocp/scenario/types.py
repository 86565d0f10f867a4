"""The number types of scenario files: finite, within a sane magnitude, in SI units."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field

from cartpend_ocp.scenario.errors import show

MAGNITUDE = 1.0e6
"""Largest magnitude of any number in a scenario file (SI units): beyond it a value is a typo."""


PositiveFloat = Annotated[float, Field(gt=0, le=MAGNITUDE, allow_inf_nan=False, strict=True)]


NonNegativeFloat = Annotated[float, Field(ge=0, le=MAGNITUDE, allow_inf_nan=False, strict=True)]


FiniteFloat = Annotated[float, Field(ge=-MAGNITUDE, le=MAGNITUDE, allow_inf_nan=False, strict=True)]


def sane(low: float, high: float, unit: str) -> AfterValidator:
    """Refuse a value outside ``[low, high]``, the range a cart-pendulum rig can have."""

    def check(value: float) -> float:
        if not low <= value <= high:
            where = f"[{low:g}, {high:g}]" + (f" {unit}" if unit else "")
            raise ValueError(f"must lie in {where}, got {value:g}")
        return value

    return AfterValidator(check)


Mass = Annotated[PositiveFloat, sane(1e-3, 1e3, "kg")]


Length = Annotated[PositiveFloat, sane(1e-3, 100.0, "m")]


def _as_pair(value: Any) -> Any:
    """Accept a YAML list of two entries for a ``(min, max)`` or ``(x, y)`` pair."""
    if isinstance(value, list | tuple):
        if len(value) != 2:
            raise ValueError(f"expected a list of 2 numbers, got {len(value)} entries")
        return tuple(value)
    raise ValueError(f"expected a list of 2 numbers, got {show(value)}")


Pair = Annotated[tuple[FiniteFloat, FiniteFloat], BeforeValidator(_as_pair)]


class Strict(BaseModel):
    """A scenario section: unknown keys refused, frozen once made."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)
