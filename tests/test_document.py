"""The report model renders the same content as Markdown and as self-contained HTML."""

from __future__ import annotations

import io

import pytest
from matplotlib.figure import Figure

from cpfkit.reports.document import (
    Code,
    Heading,
    Image,
    Items,
    Paragraph,
    Table,
    render_html,
    render_markdown,
)
from tests._html import check_self_contained_html

BLOCKS = [Heading("Run <1>", 1), Paragraph("a < b & c", strong=True), Items(("x", "y|z")),
          Table(("k", "v"), (("1", "a|b"),)), Code("make -C c"), Image("figures/f.png", "cap")]


def _png() -> bytes:
    buffer = io.BytesIO()
    Figure(figsize=(1, 1)).savefig(buffer, format="png")
    return buffer.getvalue()


def test_markdown():
    text = render_markdown(BLOCKS)
    assert text.splitlines()[0] == "# Run <1>"
    assert "**a < b & c**" in text and "- y|z" in text
    assert "| 1 | a\\|b |" in text and "```\nmake -C c\n```" in text
    assert "![cap](figures/f.png)" in text


def test_html_escapes_and_embeds():
    page = render_html(BLOCKS, "t <x>", {"figures/f.png": ("image/png", _png())})
    assert "<title>t &lt;x&gt;</title>" in page and "<h1>Run &lt;1&gt;</h1>" in page
    assert '<p class="strong">a &lt; b &amp; c</p>' in page
    assert "<td>a|b</td>" in page and "<pre>make -C c</pre>" in page
    assert check_self_contained_html(page) == 1


def test_the_checker_catches_what_it_must():
    page = render_html(BLOCKS[:2], "t", {})
    with pytest.raises(AssertionError):
        check_self_contained_html(page.replace("</p>", "", 1))
    with pytest.raises(AssertionError):
        check_self_contained_html(page.replace("<body>", '<body><img src="https://x.org/a.png">'))
    with pytest.raises(AssertionError):
        check_self_contained_html(page.replace("<body>",
                                               '<body><img src="data:image/png;base64,AAAA">'))


def test_an_image_without_data_is_an_error():
    with pytest.raises(KeyError):
        render_html([Image("missing.png", "c")], "t", {})


def test_a_pdf_figure_is_a_link_in_markdown():
    text = render_markdown([Image("figures/f.pdf", "Fig. 4")])
    assert text.strip() == "[Fig. 4 (PDF)](figures/f.pdf)"
