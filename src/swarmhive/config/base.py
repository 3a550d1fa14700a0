"""The building blocks every configuration model shares: strict frozen models, unit-bearing
number types and the one-line error the edges (files, CLI) report."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
Vector3 = tuple[float, float, float]


class ScenarioError(ValueError):
    """A scenario (file, CLI override) is invalid. `str(err)` is one line naming the field."""


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

