"""A small document model, rendered as Markdown and as self-contained HTML.

A report is a sequence of blocks (:class:`Heading`, :class:`Paragraph`,
:class:`Items`, :class:`Table`, :class:`Code`, :class:`Image`), built once
from the results and rendered by :func:`render_markdown` and
:func:`render_html`, so both files say the same. The HTML has its style
inline and its images embedded as ``data:`` URIs: it needs no other file and
names no external URL.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

__all__ = ["Block", "Code", "Heading", "Image", "Items", "Paragraph", "Table", "render_html",
           "render_markdown"]


@dataclass(frozen=True)
class Heading:
    """A section title; ``level`` 1 is the document title."""

    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    """A paragraph of plain text (``strong`` renders it bold)."""

    text: str
    strong: bool = False


@dataclass(frozen=True)
class Items:
    """A bulleted list of plain-text items."""

    items: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    """A table of plain-text cells."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Code:
    """Preformatted text (commands, file listings)."""

    text: str


@dataclass(frozen=True)
class Image:
    """A figure: ``path`` relative to the report, and its caption."""

    path: str
    caption: str


Block = Heading | Paragraph | Items | Table | Code | Image


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: Sequence[Block]) -> str:
    """Render ``blocks`` as GitHub-flavoured Markdown; images link to their files.

    Examples
    --------
    >>> print(render_markdown([Heading("Run", 1), Table(("a", "b"), (("1", "x|y"),))]))
    # Run
    <BLANKLINE>
    | a | b |
    |---|---|
    | 1 | x\\|y |
    <BLANKLINE>
    """
    out: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            out += ["#" * block.level + " " + block.text, ""]
        elif isinstance(block, Paragraph):
            out += [f"**{block.text}**" if block.strong else block.text, ""]
        elif isinstance(block, Items):
            out += [f"- {item}" for item in block.items] + [""]
        elif isinstance(block, Table):
            out.append("| " + " | ".join(_md_cell(h) for h in block.header) + " |")
            out.append("|" + "---|" * len(block.header))
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in block.rows]
            out.append("")
        elif isinstance(block, Code):
            out += ["```", block.text, "```", ""]
        elif isinstance(block, Image) and block.path.endswith(".pdf"):
            # Markdown viewers show PNG and SVG images, not PDF: link to it.
            out += [f"[{block.caption} (PDF)]({block.path})", ""]
        elif isinstance(block, Image):
            out += [f"![{block.caption}]({block.path})", "", f"*{block.caption}*", ""]
        else:  # pragma: no cover - the Block union is closed
            raise TypeError(f"not a report block: {block!r}")
    return "\n".join(out)


_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 62rem;
       margin: 2rem auto; padding: 0 1rem; color: #1b1b1b; line-height: 1.45; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2rem;
     border-bottom: 1px solid #ccc; } h3 { font-size: 1.05rem; }
table { border-collapse: collapse; margin: 0.6rem 0 1rem; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; text-align: left;
         vertical-align: top; }
th { background: #f2f2f2; }
pre { background: #f6f6f6; padding: 0.6rem; overflow-x: auto; font-size: 0.85rem; }
figure { margin: 1rem 0; } figure img { max-width: 100%; height: auto; }
figcaption { font-size: 0.9rem; color: #444; }
.strong { font-weight: bold; font-size: 1.05rem; }
"""

#: MIME type of the embedded figures, by file suffix.
IMAGE_TYPES = {".png": "image/png", ".svg": "image/svg+xml"}


def render_html(blocks: Sequence[Block], title: str,
                images: Mapping[str, tuple[str, bytes]]) -> str:
    """Render ``blocks`` as one self-contained HTML5 page.

    Parameters
    ----------
    blocks : sequence of Block
    title : str
        The ``<title>`` of the page.
    images : mapping
        ``Image.path -> (mime type, bytes)`` of every image block; they are
        embedded as base64 ``data:`` URIs.

    Raises
    ------
    KeyError
        If an image block has no entry in ``images``.

    Examples
    --------
    >>> page = render_html([Paragraph("a < b", strong=True)], "t", {})
    >>> "<p class=\\"strong\\">a &lt; b</p>" in page
    True
    """
    esc = html.escape
    body: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            level = min(max(block.level, 1), 6)
            body.append(f"<h{level}>{esc(block.text)}</h{level}>")
        elif isinstance(block, Paragraph):
            cls = ' class="strong"' if block.strong else ""
            body.append(f"<p{cls}>{esc(block.text)}</p>")
        elif isinstance(block, Items):
            body.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in block.items) + "</ul>")
        elif isinstance(block, Table):
            head = "".join(f"<th>{esc(h)}</th>" for h in block.header)
            rows = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>"
                           for row in block.rows)
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif isinstance(block, Code):
            body.append(f"<pre>{esc(block.text)}</pre>")
        elif isinstance(block, Image):
            mime, data = images[block.path]
            uri = f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"
            body.append(f'<figure><img src="{uri}" alt="{esc(block.caption)}">'
                        f"<figcaption>{esc(block.caption)}</figcaption></figure>")
        else:  # pragma: no cover - the Block union is closed
            raise TypeError(f"not a report block: {block!r}")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{esc(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
            + "\n".join(body) + "\n</body>\n</html>\n")
