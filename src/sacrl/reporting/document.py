"""A report written twice: as Markdown and as one HTML page, section by section."""

from __future__ import annotations

import html
from pathlib import Path


def md_table(head: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return out + ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]


def html_table(head: list[str], rows: list[list[str]]) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    trs = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><tr>{th}</tr>{trs}</table>"


class Document:
    """The report's sections, written out as Markdown and as one HTML page."""

    def __init__(self, title: str):
        self.md = [f"# {title}", ""]
        self.html = [f"<h1>{html.escape(title)}</h1>"]

    def heading(self, text: str) -> None:
        self.md += [f"## {text}", ""]
        self.html.append(f"<h2>{html.escape(text)}</h2>")

    def text(self, text: str) -> None:
        self.md += [text, ""]
        self.html.append(f"<p>{html.escape(text)}</p>")

    def table(self, head, rows) -> None:
        self.md += md_table(head, rows) + [""]
        self.html.append(html_table(head, rows))

    def image(self, name: str, alt: str) -> None:
        self.md += [f"![{alt}]({name})", ""]
        self.html.append(f'<img src="{html.escape(name)}" alt="{html.escape(alt)}">')

    def write(self, out: Path) -> None:
        (out / "report.md").write_text("\n".join(self.md))
        style = "body{font-family:sans-serif;max-width:60em;margin:auto}td,th{padding:2px 8px}"
        page = f"<!doctype html><meta charset=utf-8><style>{style}</style>" + "".join(self.html)
        (out / "report.html").write_text(page)
