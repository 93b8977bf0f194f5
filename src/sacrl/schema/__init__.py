"""The config schema: every key's type and range, and the rules between keys, as pydantic
models (``run``, ``algos``, ``envs``); defaults stay in ``conf/``. ``validate(cfg)`` is the
whole check: the first broken rule becomes one ``ConfigError`` line that names the key, the
value and what is allowed, with "did you mean" for an unknown key. It imports neither torch
nor TorchRL, so a bad value stops a run within a second."""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from typing import Any

from omegaconf import DictConfig, OmegaConf
from pydantic import BaseModel, ValidationError

from sacrl.errors import ConfigError
from sacrl.schema.algos import model_for
from sacrl.schema.envs import KWARGS
from sacrl.schema.moved import moved_line
from sacrl.schema.run import LOGGERS, Logger, Run

__all__ = ["validate"]


def validate(cfg: DictConfig | Mapping[str, Any]) -> None:
    """Raise ``ConfigError`` on the first impossible value of a composed config."""
    data = _plain(cfg)
    algo_node = data.get("algo")
    if not isinstance(algo_node, dict):
        raise ConfigError(f"algo={algo_node!r} is invalid: choose one of conf/algo (algo=sac)")
    algo = _checked(model_for(algo_node), algo_node, ("algo",))
    env = data.get("env")
    if isinstance(env, dict) and isinstance(env.get("kwargs"), dict) and env.get("id") in KWARGS:
        _checked(KWARGS[env["id"]], env["kwargs"], ("env", "kwargs"))
    for name, node in (data.get("logger") or {}).items():
        if isinstance(node, dict):
            _checked(LOGGERS.get(name, Logger), node, ("logger", name))
    _checked(Run, data, (), context={"algo": algo})


def _plain(cfg: DictConfig | Mapping[str, Any]) -> dict[str, Any]:
    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_container(cfg, resolve=True)
    data = dict(cfg)
    data.pop("hydra", None)
    return data


def _checked(model: type[BaseModel], data: Any, at: tuple, context: dict | None = None):
    try:
        return model.model_validate(data, context=context)
    except ValidationError as err:
        raise ConfigError(_line(err.errors(), model, data, at)) from None


def _line(errors: list[dict], model: type[BaseModel], data: Any, at: tuple) -> str:
    """One line for the first pydantic error: ``key=value is invalid: rule``. A value that
    fits no member of a union gets the members joined ("'auto' or a number")."""
    error = errors[0]
    loc = [p for p in error["loc"] if not _is_union_tag(p)]
    union = [e for e in errors if [p for p in e["loc"] if not _is_union_tag(p)] == loc]
    if error["type"] == "sacrl_rule":  # a rule between keys names its key itself
        ctx = error["ctx"]
        key = ".".join(str(p) for p in (*at, *loc, ctx["key"]) if p != "")  # "": the node
        return f"{key}={ctx['value']!r} is invalid: {ctx['rule']}"
    names = [p for p in loc if isinstance(p, str)]
    field = [*at, *names[: _field_depth(loc)]]
    key = ".".join(map(str, field))
    if error["type"] == "extra_forbidden":
        return unknown_line(key, error["input"], _known_keys(model, names[:-1]))
    if error["type"] == "missing":
        return f"{key} is missing: every key needs a value (the defaults are in conf/)"
    value = _value_at(data, loc[: _field_depth(loc)])
    rule = _rule(error) if len(union) < 2 else "it must be " + " or ".join(map(_noun, union))
    where = [p for p in loc[_field_depth(loc) :] if isinstance(p, int)]
    if where:
        rule = f"entry {where[0]}: {rule}"
    return f"{key}={value!r} is invalid: {rule}"


def _is_union_tag(part: Any) -> bool:
    """Pydantic puts the member of a union it tried into the location ("literal['auto']",
    "bool", "function-after[...]"); the key is the rest."""
    return isinstance(part, str) and (
        part in ("bool", "int", "float", "str", "none") or "[" in part
    )


def _field_depth(loc: list) -> int:
    """How many leading parts of ``loc`` are keys (the rest index into a list)."""
    for i, part in enumerate(loc):
        if isinstance(part, int):
            return i
    return len(loc)


def _value_at(data: Any, path: list) -> Any:
    for part in path:
        if not isinstance(data, Mapping) or part not in data:
            return None
        data = data[part]
    return data


def _rule(error: dict) -> str:
    ctx, kind = error.get("ctx") or {}, error["type"]
    words = {
        "greater_than": "it must be > {gt}",
        "greater_than_equal": "it must be >= {ge}",
        "less_than": "it must be < {lt}",
        "less_than_equal": "it must be <= {le}",
        "int_type": "it must be an integer",
        "int_from_float": "it must be an integer",
        "float_type": "it must be a number",
        "bool_type": "it must be true or false",
        "string_type": "it must be a string",
        "list_type": "it must be a list",
        "dict_type": "it must be a mapping of keys to values",
        "model_type": "it must be a mapping of keys to values",
        "literal_error": "use one of {expected}",
        "finite_number": "it must be a finite number",
        "too_short": "it needs at least {min_length} entries",
        "too_long": "it takes at most {max_length} entries",
    }
    if kind in words:
        return words[kind].format(**{k: _number(v) for k, v in ctx.items()})
    message = error["msg"]
    return message.removeprefix("Value error, ")


def _number(value: Any) -> Any:
    return int(value) if isinstance(value, float) and value.is_integer() else value


def _noun(error: dict) -> str:
    """A union member's rule as a noun phrase: 'auto', a number, true or false."""
    nouns = {"float_type": "a number", "int_type": "an integer", "bool_type": "true or false"}
    if error["type"] == "literal_error":
        return error["ctx"]["expected"]
    return nouns.get(error["type"], _rule(error))


def _model_at(model: type[BaseModel], path: list[str]) -> type[BaseModel] | None:
    """The nested model that ``path`` leads into (None where it leads into no model)."""
    for name in path:
        field = _field(model, name)
        model = _model_in(field.annotation) if field is not None else None
        if model is None:
            return None
    return model


def _keys(model: type[BaseModel] | None) -> list[str]:
    return [f.alias or name for name, f in model.model_fields.items()] if model else []


def _known_keys(model: type[BaseModel], path: list[str]) -> list[str]:
    """The keys accepted at ``path``, and those one level below it as ``node.key`` (so a key
    given at the wrong level, ``+batch_size=``, is found under ``offpolicy.``)."""
    node = _model_at(model, path)
    below = [f"{name}.{k}" for name in _keys(node) for k in _keys(_model_at(node, [name]))]
    return _keys(node) + below


def _field(model: type[BaseModel], key: str):
    for name, field in model.model_fields.items():
        if key in (name, field.alias):
            return field
    return None


def _model_in(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def unknown_line(key: str, value: Any, known: list[str]) -> str:
    """The line for a key sacrl's config lacks: where it moved, or the nearest known key."""
    moved = moved_line(key, value)
    if moved is not None:
        return moved
    parent, _, name = key.rpartition(".")
    below = [k for k in known if k.endswith("." + name)]  # the same key one level down
    near = below or difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    line = f"{key}={value!r} is invalid: {key} is not a key of sacrl's config"
    if near:
        return line + f"; did you mean {parent + '.' if parent else ''}{near[0]}?"
    if known:
        shown = ", ".join(sorted(k for k in known if not k.startswith("_") and "." not in k))
        return line + f" (the keys{' of ' + parent if parent else ''}: {shown})"
    return line
