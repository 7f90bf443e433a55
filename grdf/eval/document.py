"""A report as a list of blocks, written as Markdown and as one self-contained HTML file.

The same blocks give ``REPORT.md`` (images linked by relative path) and ``report.html``
(images embedded as data URIs, so the file can be mailed or archived alone).  Inline
markup in text: ``code`` and **bold**, nothing else.
"""

from __future__ import annotations

import base64
import html
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple


class Heading(NamedTuple):
    """A section title."""

    level: int
    text: str


class Para(NamedTuple):
    """A paragraph of text (``code`` and **bold** allowed)."""

    text: str


class Table(NamedTuple):
    """A table: header cells and rows of cells."""

    header: Sequence[str]
    rows: Sequence[Sequence[str]]


class Image(NamedTuple):
    """A picture (PNG or GIF file) with its caption."""

    path: Path
    caption: str


Block = Heading | Para | Table | Image
_MIME = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml"}


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: Sequence[Block], base: Path) -> str:
    """The blocks as Markdown; image paths relative to ``base`` (the file's directory)."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"{'#' * b.level} {b.text}")
        elif isinstance(b, Para):
            out.append(b.text)
        elif isinstance(b, Table):
            out.append("| " + " | ".join(map(_md_cell, b.header)) + " |")
            out.append("|" + "---|" * len(b.header))
            out += ["| " + " | ".join(map(_md_cell, r)) + " |" for r in b.rows]
        else:
            rel = Path(os.path.relpath(b.path, base)).as_posix()
            out.append(f"![{b.caption}]({rel})\n\n*{b.caption}*")
        out.append("")
    return "\n".join(out)


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


def _data_uri(path: Path) -> str:
    mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
         "table{border-collapse:collapse;margin:1em 0;font-size:90%}"
         "td,th{border:1px solid #ccc;padding:3px 6px;text-align:left}"
         "th{background:#f0f0f0}img{max-width:100%}figure{margin:1em 0}"
         "figcaption{font-size:85%;color:#444}code{background:#f4f4f4}")


def to_html(blocks: Sequence[Block], title: str) -> str:
    """The blocks as one self-contained HTML page (images embedded)."""
    out = ["<!DOCTYPE html>", "<html><head><meta charset='utf-8'>",
           f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>"]
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"<h{b.level}>{_inline(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            out.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
            rows = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>"
                           for r in b.rows)
            out.append(f"<table><tr>{head}</tr>{rows}</table>")
        else:
            out.append(f"<figure><img src='{_data_uri(b.path)}' alt='{html.escape(b.caption)}'>"
                       f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out)
