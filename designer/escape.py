"""User strings in designer's Markdown files (report.md, sweep.md, compare.md, map_seeds.md), made
inert: a mission's name, its file's path, field units, sweep keys and values and the error texts
that quote them are shown as the text they are, never as HTML, a script, a heading, a table cell
boundary, emphasis or a link.

Markdown passes HTML through, so ``<``, ``>``, ``&`` and quotes become entities (a renderer shows
them as the characters); the characters that open Markdown syntax inside a line (``\\ ` * _ [ ] |
~``; ``_`` unless between two letters) get a backslash (with ``[`` and ``]`` escaped no link or image can form, so no ``javascript:``
link either); line breaks and control characters become spaces, so a string cannot start a line
of its own. Where the string starts a line, its first character is escaped too if it could open a
heading, quote, list or rule there.
"""

from __future__ import annotations

import html
import re

#: Markdown's inline openers; an underscore between two letters or digits (``v_max``) opens no
#: emphasis (CommonMark: intraword ``_``), so it is left as it is.
_INLINE = re.compile(r"([\\`*\[\]|~]|(?<![^\W_])_|_(?![^\W_]))")
_CONTROL = re.compile(r"[\x00-\x1f\x7f\u2028\u2029\x85]")
_LINE_START = re.compile(r"^(?:[#>+=\-]|\d{1,9}[.)](?=\s|$))")


def md(text, line_start: bool = False) -> str:
    """``text`` (any value, shown as ``str``) as inert Markdown text on one line.

    line_start : the text begins a line (a paragraph), where ``#``, ``>``, ``-``, ``+``, ``=``
        and ``1.`` would open a block
    """
    out = " ".join(_CONTROL.sub(" ", str(text)).split())
    out = _INLINE.sub(r"\\\1", html.escape(out, quote=True))
    if line_start:
        out = _LINE_START.sub(lambda m: m.group(0)[:-1] + "\\" + m.group(0)[-1], out, count=1)  # "1\." "\#"
    return out


def md_code(text) -> str:
    """``text`` as an inline code span (shown verbatim, HTML included, by every renderer); a text
    holding a backtick cannot be one, and is shown as :func:`md` text instead."""
    out = " ".join(_CONTROL.sub(" ", str(text)).split())
    if "`" in out or not out:
        return md(out)
    return "`" + out.replace("|", "\\|") + "`"  # a pipe ends a table cell even inside a code span (GFM)
