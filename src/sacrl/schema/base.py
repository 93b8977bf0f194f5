"""The building blocks of the config schema: a strict model, the usual ranges, and the
cross-key rule error that names its key. Nothing here imports torch, TorchRL or gymnasium:
the schema runs before them."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field
from pydantic_core import PydanticCustomError

# A config is typed by YAML and the command line already (OmegaConf parses `1e-3` as a float
# and `true` as a bool), so the schema converts nothing: 1.5 is no integer, "yes" no bool.
# Integers are numbers. inf and nan are no value of any key.
STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, populate_by_name=True)


class Strict(BaseModel):
    """A config node: every key typed, none unknown, no conversion."""

    model_config = STRICT


class Open(BaseModel):
    """A node whose keys are another library's (a TorchRL loss's arguments, say): a mapping
    whose keys that library checks itself."""

    model_config = ConfigDict(extra="allow", strict=True, allow_inf_nan=False)


PositiveInt = Annotated[int, Field(ge=1)]
Count = Annotated[int, Field(ge=0)]  # a count or a period of frames; 0 = never, where a period
Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Fraction = Annotated[float, Field(gt=0, le=1)]  # (0, 1]
Layers = Annotated[list[PositiveInt], Field(min_length=1)]  # hidden layer widths
Target = Annotated[str, Field(alias="_target_", min_length=1)]  # a Hydra constructor path
Partial = Annotated[bool, Field(alias="_partial_")]


def bad(key: str, value: Any, rule: str) -> PydanticCustomError:
    """A rule over several keys broken: the message names ``key`` (relative to the node the
    rule belongs to, "" for the node itself; the report prefixes the node's path)."""
    return PydanticCustomError("sacrl_rule", "{rule}", {"key": key, "value": value, "rule": rule})
