"""``python -m sacrl --help``: sacrl's own page, built from the schema (``sacrl.schema``:
every key, its type), the defaults in conf/ for the chosen groups and the comment beside each
key there, so a key added to the schema shows up with no change here. ``app.main`` answers
``--help`` before Hydra runs (Hydra's ``hydra/help`` is a text template over the composed
config, which knows no schema); ``--hydra-help`` is Hydra's own page. No torch."""

from __future__ import annotations

import os
import re
import sys
import textwrap
import types
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union, get_args, get_origin

from sacrl.cli import compositions, defaults, groups, keys, model_in, schema_at, settings

if TYPE_CHECKING:
    from pydantic import BaseModel
    from pydantic.fields import FieldInfo

USAGE = """\
usage: python -m sacrl [group=choice ...] [key=value ...]    (the sacrl command is the same)

  python -m sacrl algo=td3 env=ant total_frames=300000   one run, in outputs/<date>/<time>_<pid>
  python -m sacrl -m algo=sac,td3 seed=0,1,2            a grid: a run per combination (grid.md)
  python -m sacrl resume=<run folder> total_frames=N    continue a run (resume=auto: the run's
                                                        own folder, if it did not finish)
  python -m sacrl branch=<run folder>[@<frames>] ...    a new run from another run's state
  python -m sacrl +experiment=<preset>                  a study's preset (group experiment)
  python -m sacrl.report <run or grid folder> ...       tables and plots over seeds
  python -m sacrl.evaluate <run folder> video=true      evaluate a trained policy
  python -m sacrl --cfg job                             print the composed config
  python -m sacrl --hydra-help                          Hydra's own help and options"""
GROUP_NOTES = {  # what a group's choice means beyond its files' names
    "experiment": "+experiment=<preset>, no default:",
    "logger": "beside metrics.csv (always written); several: logger=[tensorboard,wandb]:",
}
WIDTH = 34  # the key=default column


def kind(annotation: Any, metadata: list | tuple = ()) -> str:
    """A field's type in words: ``integer >= 0``, ``auto | true | false``."""
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is Annotated:
        return kind(args[0], [*args[1:], *metadata])
    if origin in (Union, types.UnionType):
        return " | ".join(kind(a) for a in args)
    if origin is Literal:
        return " | ".join(str(a).lower() if isinstance(a, bool) else str(a) for a in args)
    if origin is list:
        return f"[{kind(args[0]) if args else 'value'}, ...]"
    if origin is dict or model_in(annotation) is not None:
        return "mapping"
    words = {bool: "true | false", int: "integer", float: "number", str: "string"}
    bounds = []
    for item in metadata:
        for sub in getattr(item, "metadata", None) or [item]:  # a Field(...) inside Annotated
            for attr, sign in (("ge", ">="), ("gt", ">"), ("le", "<="), ("lt", "<")):
                if getattr(sub, attr, None) is not None:
                    bounds.append(f"{sign} {getattr(sub, attr)}")
    name = "null" if annotation is type(None) else words.get(annotation, str(annotation))
    return " ".join([name, " and ".join(bounds)]).strip()


# -- the help page -------------------------------------------------------------------------


def show(args: list[str], conf: Path) -> int:
    """Print the page (to a pager or ``head`` too, which may close the pipe early)."""
    try:
        print(help_page(args, conf), flush=True)
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
    return 0


def help_page(args: list[str], conf: Path, run: type[BaseModel] | None = None) -> str:
    """``python -m sacrl --help``: the usage, the groups and their choices, and every key of
    the schema with its default for the chosen groups (the command line's, else the defaults)
    and the words of its comment in conf/ (else its type)."""
    names = groups(conf)
    runs = compositions(args, set(names)) or [[]]
    data, picked = defaults(conf, runs[0]) or defaults(conf, [])
    words = comments(conf / "config.yaml")
    for group, choice in picked.items():
        path = conf / group / f"{choice}.yaml"
        if (
            isinstance(choice, str)
            and path.exists()
            and "@package _global_" not in path.read_text()
        ):
            words.update(comments(path, group))
    chosen = " ".join(f"{g}={picked[g]}" for g in names if picked.get(g) is not None)
    lines = [
        USAGE,
        "",
        "config groups (group=choice; conf/<group>/<choice>.yaml, * = the default):",
    ]
    for group, choices in names.items():
        marked = [f"{c}*" if c == picked.get(group) else c for c in choices]
        text = " ".join([*GROUP_NOTES.get(group, "").split(), ", ".join(marked)])
        lines += textwrap.wrap(
            text, 96, initial_indent=f"  {group:<12}", subsequent_indent=" " * 14
        )
    lines += ["", *textwrap.wrap(f"keys (key=default for {chosen}; another choice's defaults: "
              "python -m sacrl algo=td3 --help; +key=value adds a key that conf/ does not "
              "set):", 96)]  # fmt: skip
    lines += key_lines(data, words, set(names), run)
    lines += ["", "Hydra's own help (--cfg, --multirun, --info, tab completion): "
              "python -m sacrl --hydra-help"]  # fmt: skip
    return "\n".join(lines)


def key_lines(data: dict, words: dict, names: set[str], run=None) -> list[str]:
    """One line per key of the schema (``run``: sacrl.schema.run.Run): the top-level keys,
    then each section (``eval.``, ..., the groups' nodes) under a line of its own."""
    from sacrl.schema.run import Run

    run = run or Run
    top, sections = [], []
    for key, field in _fields(run, data):
        value = data.get(key, _UNSET)
        if key == "logger":
            chosen = value if isinstance(value, dict) else {}
            loggers = [n for n in chosen if settings(schema_at(["logger", n], data))]
            sections += [[f"logger.{n}"] for n in loggers]
        elif model_in(field.annotation) is not None or key in names:
            sections.append([key])
        else:
            top.append(_row(key, value, words.get(key) or kind(field.annotation, field.metadata)))
    sections.sort(key=lambda s: s[0].split(".")[0] in names)  # the groups' nodes last
    for [key] in sections:
        top += ["", f"{key}.*  {_sentence(words.get(key, ''))}".rstrip()]
        top += list(_section(key.split("."), _at(data, key), data, words, run))
    return top


_UNSET = object()


def _at(data: dict, key: str) -> Any:
    for name in key.split("."):
        data = data.get(name, _UNSET) if isinstance(data, dict) else _UNSET
    return data


def _fields(model: type[BaseModel], node: Any) -> list[tuple[str, FieldInfo]]:
    """A model's keys, in the order of the config's node (then the schema's)."""
    order = list(node) if isinstance(node, dict) else []
    fields = [(f.alias or n, f) for n, f in model.model_fields.items()]
    fields = [(k, f) for k, f in fields if not k.startswith("_")]
    return sorted(fields, key=lambda kf: order.index(kf[0]) if kf[0] in order else len(order))


def _section(path: list[str], node: Any, data: dict, words: dict, run) -> Iterator[str]:
    """A node's lines: the schema's keys; the keys of a node another library checks (a TorchRL
    loss's arguments); under ``env.kwargs``, those conf/ sets, then the names of the rest."""
    model = schema_at(path, data, run)
    node = node if isinstance(node, dict) else {}
    prefix = ".".join(path)
    fields = dict(_fields(model, node)) if model is not None else {}
    kwargs = path == ["env", "kwargs"]
    for key, field in fields.items():
        full, value = f"{prefix}.{key}", node.get(key, _UNSET)
        if kwargs and value is _UNSET:
            continue
        if (key == "kwargs" and path == ["env"]) or (
            schema_at([*path, key], data, run) is not None and value is not None
        ):
            target = value.get("_target_") if isinstance(value, dict) else None
            about = words.get(full) or (f"the arguments of {target}" if target else "")
            yield f"  {full}.*  {_sentence(about)}".rstrip()
            yield from _section([*path, key], value, data, words, run)
        else:
            yield _row(full, value, words.get(full) or kind(field.annotation, field.metadata))
    for key in [k for k in node if k not in fields and not str(k).startswith("_")]:
        yield _row(f"{prefix}.{key}", node[key], words.get(f"{prefix}.{key}", ""))
    others = [k for k in keys(model) if k not in node]
    if kwargs and (others or model is None):
        env_id = (data.get("env") or {}).get("id")
        text = f"{env_id}'s other arguments: {', '.join(others)}" if others else ""
        yield _row(f"+{prefix}.<name>", _UNSET, text or "the env constructor's own arguments")


def _row(key: str, value: Any, text: str) -> str:
    if value is _UNSET and not key.startswith("+"):
        key = f"+{key}"  # conf/ does not set it
    shown = key if value is _UNSET else f"{key}={_show(value)}"
    text = _sentence(text)
    return f"  {shown:<{WIDTH}} {text}".rstrip() if len(shown) < WIDTH else f"  {shown}  {text}"


def _show(value: Any) -> str:
    if value is None or isinstance(value, bool):
        return {None: "null", True: "true", False: "false"}[value]
    if isinstance(value, list):
        return "[" + ",".join(_show(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_show(v)}" for k, v in value.items()) + "}"
    return str(value)


def _sentence(text: str) -> str:
    """A file's description: its first sentence."""
    return re.split(r"(?<=[a-z0-9)\]])\.\s+(?=[A-Z])", text, maxsplit=1)[0]


# -- the words: comments in conf/ ----------------------------------------------------------

KEY = re.compile(r"^(\s*)([\w-]+):")


def comments(path: Path, prefix: str = "") -> dict[str, str]:
    """The comment of each key of a YAML file (``prefix.key.sub``): the one on its line, with
    the comment lines right below it (and those that start with more spaces, ``#   ...``)
    that go on with it; else the comment lines right above it. A group file's first block
    describes the file (``prefix``)."""
    out: dict[str, str] = {}
    stack: list[tuple[int, str]] = []
    above: list[str] = []
    last: str | None = None  # the key whose comment a comment line goes on with
    first = bool(prefix)
    for line in path.read_text().splitlines():
        code, note = _code_and_note(line)
        if not code.strip():
            if note is not None and last is not None:
                out[last] += " " + note.strip()
            elif note is not None:
                above.append(note.strip())
            else:  # a blank line ends a block
                if first and above:
                    out[prefix] = " ".join(above)
                first, above, last = first and not above, [], None
            continue
        match = KEY.match(code)
        if first and above:
            out[prefix], above = " ".join(above), []
        first = False
        if match is None:  # a list item, a value's continuation
            above, last = [], None
            continue
        indent = len(match.group(1))
        stack = [(i, k) for i, k in stack if i < indent] + [(indent, match.group(2))]
        key = ".".join([*([prefix] if prefix else []), *(k for _, k in stack)])
        if note is not None and last is not None and note.startswith("  "):
            out[last] += " " + note.strip()  # ``key: value  #   ...`` goes on with it
            note = None
        elif note is not None:
            last = key
        else:
            last = None
        text = note.strip() if note is not None else " ".join(above)
        if text:
            out[key] = text
        above = []
    return out


def _code_and_note(line: str) -> tuple[str, str | None]:
    """A YAML line's code and its comment (None: none); a ``#`` after a space starts it."""
    match = re.search(r"(^|\s)#", line)
    if match is None:
        return line, None
    return line[: match.start()], line[match.end() :]
