"""The run report: report.html is self-contained and loads in a real headless browser with every
figure decoded; report.md says the same and links the figures beside it."""

from __future__ import annotations

import base64
from html import escape as html_escape
import json
import re
import shutil
import subprocess

import pytest

from designer.pipeline import run_mission
from designer.report import plots
from designer.report.files import write_results
from designer.report.html import _IMAGE_CHECK, FIGURES, SECTIONS, TIMELINE
from designer.mission.model import parse_mission
from factories import paper_dict, with_overrides

CHROMIUM = next((shutil.which(name) for name in ("chromium", "chromium-browser", "google-chrome") if shutil.which(name)), None)
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--virtual-time-budget=5000")


#: User strings that would inject markup if a report showed them raw (the mission's name, its
#: file's path and the field's units are the report's user strings; a name cannot hold < > | /).
NAME = "paper [x](evil.html) # h __b__ &amp; _e_ `c` ~~s~~"
SOURCE = "problems/<script>alert(1)</script>|[y](javascript:alert(2)).yaml"
UNITS = "µg/m³ <script>alert(3)</script> | `c`"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    # One heuristic run of the paper's mission, its figures at a low dpi to save time: the report
    # is checked on what `designer run` really writes, for a mission whose strings try to inject markup.
    out = tmp_path_factory.mktemp("report") / "paper"
    data = with_overrides(paper_dict(), {"field.units": UNITS, "name": NAME})
    plots.set_output(dpi=50)
    try:
        write_results(run_mission(parse_mission(data, source=SOURCE, name=NAME), "heuristic"), out)
    finally:
        plots.set_output()
    return out


def _dump_dom(page, profile) -> str:
    done = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "--dump-dom", page.as_uri()],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_report_embeds_every_figure_and_loads_nothing(folder):
    page = (folder / "report.html").read_text(encoding="utf-8")
    sources = re.findall(r'<img[^>]*\ssrc="([^"]*)"', page)
    expected = [name for section in FIGURES.values() for name in section]
    assert all((folder / name).is_file() for name in expected)
    assert len(sources) == len(expected)
    # Each embedded image is byte for byte the figure file of the same name.
    for name, src in zip(expected, sources):
        prefix = "data:image/png;base64,"
        assert src.startswith(prefix)
        assert base64.b64decode(src[len(prefix):]) == (folder / name).read_bytes(), name
    # No other resource: no links, stylesheets, scripts or URLs to fetch.
    assert not re.search(r"<link|<iframe|\shref=|src=\"(?!data:)|url\(|https?://", page)


def test_report_holds_the_run(folder):
    page = (folder / "report.html").read_text(encoding="utf-8")
    summary = json.loads((folder / "summary.json").read_text())
    d = summary["design"]
    # The phase table: one row per phase, with the design's times.
    assert page.count("<tr><td>") >= len(d["phases"])
    for phase in d["phases"]:
        assert f"{phase['t0']:.4f}" in page
    assert f"{d['mission_time']:.3f} s" in page
    assert ("PASSED" if summary["validation"]["passed"] else "FAILED") in page
    for model, metrics in summary["map"].items():
        if isinstance(metrics, dict):
            assert model in page and f"{metrics['nrmse_band']:.4g}" in page
    assert "µg/m³" in page  # the field's unit
    assert "√(2·V_u) = 0.6364 m" in page  # V_u = 0.2025 m² as the position error it allows, √0.405 m
    assert (folder / TIMELINE).stat().st_size > 20_000


def test_report_md_links_the_figures_beside_it(folder):
    text = (folder / "report.md").read_text(encoding="utf-8")
    for section in SECTIONS:
        assert re.search(rf"^## {re.escape(section)}$", text, re.M), section
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert sorted(links) == sorted(name for s in FIGURES.values() for name in s)
    assert all((folder / link).is_file() for link in links)


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (apt-get install chromium; .ci/run installs it)")
def test_report_loads_in_headless_chromium_with_every_image_decoded(folder, tmp_path):
    dom = _dump_dom(folder / "report.html", tmp_path / "profile")
    images = sum(len(s) for s in FIGURES.values())
    assert f'data-images="{images}/{images}"' in dom
    assert f"<h1>Run report: {html_escape(NAME, quote=False)}</h1>" in dom  # the name as text, in the browser too
    for section in SECTIONS:
        assert f"<h2>{section}</h2>" in dom, section


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (apt-get install chromium; .ci/run installs it)")
def test_the_browser_check_sees_a_broken_image(tmp_path):
    # The page's check can fail: an image that does not decode is not counted.
    good = base64.b64encode((b"\x89PNG\r\n\x1a\n" + b"\x00" * 40)).decode()
    page = tmp_path / "broken.html"
    page.write_text(f'<!DOCTYPE html><html><body><img src="data:image/png;base64,{good}"><script>{_IMAGE_CHECK}</script>'
                    "</body></html>")
    assert 'data-images="0/1"' in _dump_dom(page, tmp_path / "profile")


def test_no_user_string_injects_markup_into_either_report(folder):
    page = (folder / "report.html").read_text(encoding="utf-8")
    text = (folder / "report.md").read_text(encoding="utf-8")
    for raw in ("<script>alert", "<img src=x", "__b__", "~~s~~", "[x](evil"):
        assert raw not in text, raw
    assert not re.search(r"(?<!\\)\]\((?!fig)", text)  # no link but the figures'
    for raw in ("<script>alert", "<img src=x"):
        assert raw not in page, raw
    assert page.count("<script>") == 1  # the page's own image check
    assert html_escape(NAME) in page and html_escape(UNITS) in page
    assert len(re.findall(r"^# ", text, re.M)) == 1 and "<" not in text  # one heading, no HTML at all
    tables = [block.splitlines() for block in text.split("\n\n") if block.startswith("|")]
    for table in tables:  # a user's | is escaped: every row of a table has the header's cells
        assert len({len(re.findall(r"(?<!\\)\|", line)) for line in table}) == 1, table
    assert "# Run report: paper \\[x\\](evil.html) # h \\_\\_b\\_\\_ &amp;amp; \\_e\\_ \\`c\\` \\~\\~s\\~\\~\n" in text
    assert "\\[y\\](javascript:alert(2))" in text and "&lt;script&gt;alert(3)&lt;/script&gt; \\| \\`c\\`" in text


# --------------------------------------------------------------------------- issue 28: numbers that agree


def test_margins_print_no_minus_zero_and_a_pass_below_zero_says_it_is_within_the_tolerance():
    from designer.prove import validation
    from designer.report import html as report_html

    assert report_html.TOLERANCE == validation._TOL  # the tolerance stated is the one applied
    checks = [{"scope": "design", "name": "a", "passed": True, "margin": -0.0, "detail": "x"},
              {"scope": "run", "name": "b", "passed": True, "margin": -9.6e-10, "detail": "y"},
              {"scope": "run", "name": "c", "passed": False, "margin": -0.25, "detail": "z"}]
    head, rows = report_html._check_table({"validation": {"checks": checks}})
    assert [r[3] for r in rows] == ["0", "-9.6e-10 (within the tolerance)", "-0.25"]
    assert "passes when ≥ −1e-07" in head[3] and "1%" in head[3]


def test_the_phase_table_numbers_cycles_from_0_as_phases_csv_does(folder):
    import csv

    page = (folder / "report.html").read_text(encoding="utf-8")
    with open(folder / "phases.csv", newline="") as fh:
        first = [row for row in csv.DictReader(fh)][0]
    assert first["cycle"] == "0" and "<th>cycle (from 0)</th>" in page
    assert re.search(r"<tr><td>0</td><td>A</td>", page)
