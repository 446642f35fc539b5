"""User strings in Markdown (designer.escape): an injection corpus comes out inert — no raw HTML,
no link, heading, emphasis, code or table syntax, one line — and reads back as the text it was."""

from __future__ import annotations

import html
import re

from hypothesis import given, strategies as st

from designer.escape import md, md_code

#: Strings that would inject markup if inserted raw (HTML, scripts, links, headings, tables, code).
INJECTIONS = (
    "<script>alert(1)</script>", "<img src=x onerror=alert(1)>", "[click](javascript:alert(1))",
    "<javascript:alert(1)>", "![x](http://evil/x.png)", "# Heading", "## h\n# again", "> quote", "- item", "1. item",
    "---", "===", "a | b | c", "**bold** _em_ ~~gone~~", "`code`", "```\nfence\n```", "&lt;script&gt;", "\\<b>",
    "line\nbreak", "cr\rlf", "tab\there", "nul\x00byte", "\u2028separator", "<!-- comment", "]]>", "\" onmouseover=\"x",
    "x' onload='y", "[a]: javascript:alert(1)", "<https://evil>", "<a href=\"javascript:alert(1)\">x</a>",
)


def _read_back(text: str) -> str:
    """What a Markdown renderer shows for ``text``: backslash escapes dropped, then entities decoded."""
    return html.unescape(re.sub(r"\\(.)", r"\1", text))


def _inert(text: str) -> bool:
    """No raw HTML, no newline, and every Markdown opener escaped."""
    unescaped = re.sub(r"\\.", "x", text)  # an escaped character reads as a letter
    intraword = re.sub(r"(?<=[^\W_])_(?=[^\W_])", "", unescaped)  # v_max: no emphasis (CommonMark)
    return not re.search(r"[<>\n\r`*_\[\]|~]", intraword) and not re.search(r"&(?!amp;|lt;|gt;|quot;|#x27;)", text)


def test_the_corpus_is_inert_and_reads_back_as_it_was():
    for text in INJECTIONS:
        out = md(text, line_start=True)
        assert _inert(out), (text, out)
        assert _read_back(out) == " ".join(re.sub(r"[\x00-\x1f\u2028]", " ", text).split()), (text, out)
        assert not re.match(r"[#=+\-]|\d+[.)]", out), (text, out)  # no block opener at the start of the line


@given(st.text(max_size=60))
def test_any_text_is_inert_and_reads_back(text):
    out = md(text, line_start=True)
    assert _inert(out)
    assert _read_back(out) == " ".join(re.sub(r"[\x00-\x1f\x7f\x85\u2028\u2029]", " ", text).split())


def test_a_line_start_that_would_open_a_block_is_escaped():
    assert [md(s, line_start=True) for s in ("# h", "> q", "- i", "+ i", "1. i", "12) i", "===")] == [
        "\\# h", "&gt; q", "\\- i", "\\+ i", "1\\. i", "12\\) i", "\\===",
    ]
    assert md("# h") == "# h" and md("8.325 s", line_start=True) == "8.325 s"  # mid-line, and a number, stay


def test_numbers_and_plain_words_are_left_alone():
    assert md("8.325 s, -1.5e-3 m/s") == "8.325 s, -1.5e-3 m/s" and md(6) == "6"
    assert md("design.v_max stays_in_X_a") == "design.v_max stays_in_X_a"  # intraword _ opens nothing
    assert md("_e_ __b__ a__b x_ _y") == "\\_e\\_ \\_\\_b\\_\\_ a\\_\\_b x\\_ \\_y"


def test_code_spans_hold_the_text_verbatim_but_never_a_backtick_or_a_cell_end():
    assert md_code("design.v_max") == "`design.v_max`"
    assert md_code("<b>|x") == "`<b>\\|x`"  # a code span shows HTML as text; the pipe would end the cell
    assert md_code("a`b") == md("a`b") == "a\\`b"
    assert md_code("a\nb") == "`a b`" and md_code("") == ""
