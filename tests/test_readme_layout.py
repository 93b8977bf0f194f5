"""The README's layout tree names only paths that exist, and names every package of sacrl.

The tree is the fenced block under "## Layout". Each line is names, then two or more
spaces, then a description: a name ending in "/" is a folder, any other a file; an
indented line's names are inside the first folder of the nearest line above it that is
indented less."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def tree_lines(readme: str) -> list[str]:
    section = readme.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"^```\n(.*?)^```$", section, re.S | re.M)
    assert block, "no fenced block under ## Layout"
    return [line for line in block.group(1).splitlines() if line.strip()]


def named_paths(lines: list[str]) -> list[str]:
    parents: list[tuple[int, str]] = []  # (indent, folder) of the lines above, outermost first
    paths = []
    for line in lines:
        indent = len(line) - len(line.lstrip(" "))
        names = re.split(r" {2,}", line.strip(), maxsplit=1)[0].split()
        while parents and parents[-1][0] >= indent:
            parents.pop()
        base = parents[-1][1] if parents else ""
        paths += [base + name for name in names]
        folders = [name for name in names if name.endswith("/")]
        if folders:
            parents.append((indent, base + folders[0]))
    return paths


def missing(paths: list[str]) -> list[str]:
    """The named paths that are not a folder (a name ending in "/") or a file of the repo."""
    exists = {True: Path.is_dir, False: Path.is_file}
    return [p for p in paths if not exists[p.endswith("/")](ROOT / p)]


PATHS = named_paths(tree_lines((ROOT / "README.md").read_text()))


def test_the_tree_names_paths():
    assert len(PATHS) > 10 and "src/sacrl/" in PATHS


def test_every_path_the_tree_names_exists():
    assert not missing(PATHS), f"the README's layout names what does not exist: {missing(PATHS)}"


def test_every_package_of_sacrl_is_in_the_tree():
    packages = [f"src/sacrl/{d.name}/" for d in sorted((ROOT / "src" / "sacrl").iterdir())
                if d.is_dir() and any(d.glob("*.py"))]  # fmt: skip
    left_out = [p for p in packages if p not in PATHS]
    assert packages and not left_out, f"not in the README's layout: {left_out}"


def test_the_parser_nests_and_the_check_rejects():
    lines = ["src/        x", "  sacrl/ README.md   y", "    run.py  z", "  nope/     w"]
    paths = named_paths(lines)
    assert paths == ["src/", "src/sacrl/", "src/README.md", "src/sacrl/run.py", "src/nope/"]
    assert missing(paths) == ["src/README.md", "src/nope/"]
