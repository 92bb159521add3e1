"""A strict check of the HTML that cpfkit writes: balanced tags, embedded images only."""

from __future__ import annotations

import base64
import io
import re
import xml.etree.ElementTree as ET
from html.parser import HTMLParser

from PIL import Image

VOID = {"meta", "img", "br", "hr", "link", "input", "col", "source", "wbr"}


class _Strict(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.sources: list[str] = []
        self.tags: dict[str, int] = {}

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags[tag] = self.tags.get(tag, 0) + 1
        for name, value in attrs:
            if name in ("src", "href"):
                self.sources.append(value or "")
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag: str) -> None:
        if tag in VOID:
            self.errors.append(f"end tag of void element {tag}")
        elif not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1] if self.stack else 'nothing'}")
        else:
            self.stack.pop()


def check_self_contained_html(text: str) -> int:
    """Assert that ``text`` is balanced HTML that names no URL; return the number of images.

    Every ``src``/``href`` must be a ``data:`` URI whose payload decodes: PNG
    through Pillow, SVG as XML.
    """
    assert text.startswith("<!DOCTYPE html>")
    parser = _Strict()
    parser.feed(text)
    parser.close()
    assert not parser.errors, parser.errors
    assert not parser.stack, f"unclosed tags {parser.stack}"
    assert parser.tags.get("html") == parser.tags.get("head") == parser.tags.get("body") == 1
    assert not re.search(r"(?i)\b(https?|ftp):|//[a-z0-9.-]+\.[a-z]{2,}/", text)
    for source in parser.sources:
        match = re.fullmatch(r"data:(image/png|image/svg\+xml);base64,([A-Za-z0-9+/=]+)", source)
        assert match, f"not an embedded image: {source[:60]}"
        data = base64.b64decode(match.group(2), validate=True)
        try:
            if match.group(1) == "image/png":
                with Image.open(io.BytesIO(data)) as image:
                    image.verify()
            else:
                ET.fromstring(data)
        except Exception as exc:
            raise AssertionError(f"embedded {match.group(1)} does not decode: {exc}") from None
    return len(parser.sources)
