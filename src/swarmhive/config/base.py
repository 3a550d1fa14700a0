"""The building blocks every configuration model shares: strict frozen models, unit-bearing
number types and the one-line error the edges (files, CLI) report.

Numbers are finite and of their own type (issue 15): every float field of a `StrictModel`,
whatever its annotation (the shared types below, a plain `float`, a tuple's components),
refuses inf and nan, booleans and strings (an int is still a float); an int field refuses
booleans, strings and floats; a bool field takes only true or false. YAML reads `yes` and `on`
as true itself, and `.inf` as a float: the first is a boolean here, the second refused.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, GetCoreSchemaHandler, Strict
from pydantic_core import CoreSchema

FiniteFloat = Annotated[float, Strict(), Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Strict(), Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Strict(), Field(ge=0, allow_inf_nan=False)]
Probability = Annotated[float, Strict(), Field(ge=0, le=1, allow_inf_nan=False)]
Vector3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]

# Core-schema scalar types made strict in every StrictModel (pydantic's strict float still
# takes an int; strict int and bool take only their own type).
_STRICT_SCALARS = frozenset({"float", "int", "bool"})
# Keys of a core schema that hold values, not schemas: never rewritten.
_NOT_SCHEMAS = frozenset({"default", "metadata", "serialization", "json_schema_input_schema"})


def _strict_scalars(schema: Any) -> None:
    """Make every float, int and bool in a core schema strict (and floats finite), in place."""
    if isinstance(schema, dict):
        kind = schema.get("type")
        if kind in _STRICT_SCALARS:
            schema["strict"] = True
            if kind == "float":
                schema["allow_inf_nan"] = False
        for key, value in schema.items():
            if key not in _NOT_SCHEMAS:
                _strict_scalars(value)
    elif isinstance(schema, list | tuple):
        for item in schema:
            _strict_scalars(item)


class ScenarioError(ValueError):
    """A scenario (file, CLI override) is invalid. `str(err)` is one line naming the field."""


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @classmethod
    def __get_pydantic_core_schema__(cls, source: type[BaseModel],
                                     handler: GetCoreSchemaHandler) -> CoreSchema:
        schema = handler(source)
        _strict_scalars(schema)
        return schema


def check_range(name: str, value: float, low: float | None = None, high: float | None = None,
                unit: str = "", why: str = "") -> None:
    """Raise ValueError with one line, "NAME: must be from LOW to HIGH UNIT, got VALUE" (or "at
    least LOW" / "at most HIGH" with one bound), unless low <= value <= high. For a section's
    validator: the error formatter puts the section in front of NAME."""
    if (low is None or value >= low) and (high is None or value <= high):
        return
    units = f" {unit}" if unit else ""
    if low is not None and high is not None:
        bound = f"from {low:g} to {high:g}{units}"
    elif low is not None:
        bound = f"at least {low:g}{units}"
    else:
        bound = f"at most {high:g}{units}"
    reason = f" ({why})" if why else ""
    raise ValueError(f"{name}: must be {bound}{reason}, got {value:g}")
