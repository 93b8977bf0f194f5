"""The command line before Hydra reads it: a misspelt key (``eval.everyy=100``,
``algo.lrr=1e-3``) gets one line with the key it meant, where Hydra would advise adding it
with ``+``. The check composes the defaults of the command line's group choices (Hydra's
compose API) and reads the keys the schema (``sacrl.schema``) knows there, so ``algo.`` keys
are the chosen algo's. No torch: a typo is answered within a second. ``cli_help`` builds the
``--help`` page from the same pieces."""

from __future__ import annotations

import difflib
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any, get_args, get_origin

from omegaconf import DictConfig, OmegaConf

if TYPE_CHECKING:
    from pydantic import BaseModel
    from pydantic.fields import FieldInfo

OWN_CONFIG = ("-cp", "--config-path", "-cn", "--config-name", "-cd", "--config-dir")


def groups(conf: Path) -> dict[str, list[str]]:
    """sacrl's config groups (conf/'s folders but hydra/) and their choices."""
    return {
        p.name: sorted(f.stem for f in p.glob("*.yaml"))
        for p in sorted(conf.iterdir())
        if p.is_dir() and p.name != "hydra"
    }


def compose(conf: Path, choices: list[str]) -> DictConfig:
    """The config Hydra composes for these group choices, with its ``hydra`` node."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        return hydra_compose("config", overrides=choices, return_hydra_config=True)


def defaults(conf: Path, choices: list[str]) -> tuple[dict, dict] | None:
    """The composed config as plain data (no ``hydra``), and the group choices it holds;
    None when Hydra refuses the choices (its own line names them)."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        cfg = compose(conf, choices)
    except (HydraException, OmegaConfBaseException):
        return None
    picked = {k: v for k, v in cfg.hydra.runtime.choices.items() if not k.startswith("hydra")}
    data = OmegaConf.to_container(cfg, resolve=False)
    data.pop("hydra", None)
    if isinstance(data.get("logger"), dict) and "logger" not in picked:  # a list of choices
        picked["logger"] = "[" + ",".join(data["logger"]) + "]"
    return data, picked


def _sweep(value: str) -> list[str]:
    """A comma list's values (``sac,td3``); brackets hold one value (``[tensorboard,wandb]``)."""
    values, depth, start = [], 0, 0
    for i, char in enumerate(value):
        depth += {"[": 1, "{": 1, "]": -1, "}": -1}.get(char, 0)
        if char == "," and depth == 0:
            values.append(value[start:i])
            start = i + 1
    return [*values, value[start:]]


def compositions(args: list[str], names: set[str]) -> list[list[str]] | None:
    """The command line's group choices, one list per config to check: each value of a swept
    group (``algo=sac,td3``) in turn, the other groups at their first. None for a sweep
    function (``choice(...)``), which Hydra checks itself."""
    fixed, swept = [], []
    for arg in args:
        key, sep, value = arg.partition("=")
        if key.lstrip("+~").split("@")[0] not in names:
            continue
        if not sep:
            fixed.append(arg)  # ~group
        elif "(" in value:
            return None
        elif len(values := _sweep(value)) == 1:
            fixed.append(arg)
        else:
            swept.append([f"{key}={v}" for v in values])
    first = [s[0] for s in swept]
    out = [fixed + first]
    for i, choices in enumerate(swept):
        out += [fixed + first[:i] + [alt] + first[i + 1 :] for alt in choices[1:]]
    return out


# -- a misspelt key ------------------------------------------------------------------------


def unknown_key(args: list[str], conf: Path) -> str | None:
    """The line for an override (``eval.everyy=100``, ``algo.lrr=1e-3``) of a key that the
    composed config lacks: the key it meant, or those it has; for a key the schema knows but
    conf/ does not set, how to add it. A resume or a branch checks top-level keys only (its
    other keys are the saved run's, checked against that config)."""
    if any(a.split("=")[0] in OWN_CONFIG for a in args):
        return None
    names = set(groups(conf))
    plain = [
        (key, value)
        for key, sep, value in (a.partition("=") for a in args)
        if sep and key and not key.startswith(("+", "~", "-", "hydra"))
        and not re.search(r"[/@]", key) and key not in names
    ]  # fmt: skip
    top = {str(k) for k in OmegaConf.load(conf / "config.yaml")} | names
    if all(key in top for key, _ in plain):
        return None  # top-level keys only, all known: nothing to compose
    depth = 1 if any(key in ("resume", "branch") for key, _ in plain) else None
    runs = compositions(args, names) if plain else None
    for choices in runs or []:
        composed = defaults(conf, choices)
        if composed is None:
            return None
        for key, value in plain:
            line = _missing(key, value, *composed, depth=depth)
            if line is not None:
                return line
    return None


def _missing(key: str, value: str, data: dict, picked: dict, depth: int | None) -> str | None:
    parts, node = key.split("."), data
    for i, name in enumerate(parts[:depth]):
        if not isinstance(node, dict):
            return None  # a list index, a null node: Hydra's own check
        if name not in node:
            return _unknown(key, value, parts, i, node, data, picked)
        node = node[name]
    return None


def _unknown(key, value, parts, i, node, data, picked) -> str:
    path, name = parts[:i], parts[i]
    model = schema_at(path, data)
    head = path[0] if path else None
    where = f"{head}={picked[head]}" if head in picked else "sacrl's config"
    field = ".".join([*path, name])
    if name in keys(model):
        return f"{key}={value}: {where} does not set {field}; add it with +{key}={value}"
    known = [k for k in dict.fromkeys([*node, *settings(model)]) if not str(k).startswith("_")]
    near = difflib.get_close_matches(name, sorted(set(known)), n=1)
    line = f"{key}={value} is invalid: {field} is not a key of {where}"
    if near:
        return line + f"; did you mean {'.'.join([*path, near[0], *parts[i + 1 :]])}?"
    if model is None or model.model_config.get("extra") == "allow":  # another library's keys
        return line + f"; add it with +{key}={value}"
    return line + f" (the keys{' of ' + '.'.join(path) if path else ''}: {', '.join(known)})"


# -- the schema's keys ---------------------------------------------------------------------


def schema_at(path: list[str], data: dict, run: type[BaseModel] | None = None):
    """The schema model of the node at ``path`` of the composed config ``data`` (None where
    no model checks it): the chosen algo's model under ``algo``, the env id's under
    ``env.kwargs``, a logger's under ``logger.<name>``."""
    from sacrl.schema.algos import model_for
    from sacrl.schema.envs import KWARGS
    from sacrl.schema.run import LOGGERS, Logger, Run

    model, rest = run or Run, list(path)
    if path[:1] == ["algo"]:
        model, rest = model_for(data.get("algo")), path[1:]
    elif path[:2] == ["env", "kwargs"]:
        model, rest = KWARGS.get((data.get("env") or {}).get("id")), path[2:]
    elif path[:1] == ["logger"] and len(path) > 1:
        model, rest = LOGGERS.get(path[1], Logger), path[2:]
    for name in rest:
        field = field_of(model, name) if model is not None else None
        model = model_in(field.annotation) if field is not None else None
    return model


def keys(model: type[BaseModel] | None) -> list[str]:
    return [f.alias or name for name, f in model.model_fields.items()] if model else []


def settings(model: type[BaseModel] | None) -> list[str]:
    """The keys a user sets (not Hydra's ``_target_`` and ``_partial_``)."""
    return [k for k in keys(model) if not k.startswith("_")]


def field_of(model: type[BaseModel], key: str) -> FieldInfo | None:
    for name, field in model.model_fields.items():
        if key in (name, field.alias):
            return field
    return None


def model_in(annotation: Any) -> type[BaseModel] | None:
    """The model of a node (``Eval``, ``DisableAt | None``); None for a value, a list or a
    mapping of names to nodes."""
    from pydantic import BaseModel

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if get_origin(annotation) in (dict, list):
        return None
    for arg in get_args(annotation):
        found = model_in(arg)
        if found is not None:
            return found
    return None
