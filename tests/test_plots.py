"""The figures' output (designer.report.plots): formats (``--format``) and dpi checked against the files'
own headers, and the shared pieces (round contour levels)."""

from __future__ import annotations

import struct

import matplotlib.pyplot as plt
import numpy as np
import pytest

from designer.cli import main
from designer.report import plots
from designer.report.files import write_files
from factories import PAPER


def _png_size(path) -> tuple[int, int]:
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_parse_formats():
    assert plots.parse_formats("png") == ("png",)
    assert plots.parse_formats(" PDF, svg ,pdf") == ("png", "pdf", "svg")  # png always, once each
    with pytest.raises(ValueError, match="unknown format 'jpg'"):
        plots.parse_formats("png,jpg")


def test_save_writes_every_format_at_the_dpi(tmp_path):
    def figure():
        fig, ax = plt.subplots(figsize=(4, 2))
        ax.plot([0, 1], [0, 1])
        return ax

    with plots.output(("pdf", "svg"), dpi=100):
        plots.save(figure(), tmp_path / "a.png")
    assert (tmp_path / "a.pdf").read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in (tmp_path / "a.svg").read_bytes()[:2000]
    with plots.output(dpi=200):
        plots.save(figure(), tmp_path / "b.png")
    assert not (tmp_path / "b.pdf").exists()
    (w1, h1), (w2, h2) = _png_size(tmp_path / "a.png"), _png_size(tmp_path / "b.png")
    assert w2 / w1 == pytest.approx(2.0, rel=0.03) and h2 / h1 == pytest.approx(2.0, rel=0.03)
    # The settings come back after the block: the default dpi, PNG only.
    plots.save(figure(), tmp_path / "c.png")
    assert _png_size(tmp_path / "c.png")[0] / w1 == pytest.approx(plots.DEFAULT_DPI / 100, rel=0.03)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pdf", "a.png", "a.svg", "b.png", "c.png"]


def test_write_files_moves_every_format_into_place(tmp_path):
    def draw(path):
        fig, ax = plt.subplots()
        plots.save(ax, path)

    with plots.output(("svg",)):
        write_files(tmp_path, {"fig_x.png": draw})
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != ".designer-results") == ["fig_x.png", "fig_x.svg"]


def test_cli_rejects_an_unknown_format(capsys):
    assert main(["run", str(PAPER), "--format", "png,jpeg"]) == 2
    assert "--format: unknown format 'jpeg'" in capsys.readouterr().err
    assert main(["run", str(PAPER), "--dpi", "5"]) == 2


def test_levels_are_round():
    for lo, hi in ((0.0, 7.7), (0.77, 15.4), (-0.031, 0.031), (3.0, 3.0)):
        levels = plots.round_levels(lo, hi)
        step = np.diff(levels)
        assert np.allclose(step, step[0])
        mantissa = step[0] / 10 ** np.floor(np.log10(step[0]))
        assert min(abs(mantissa - v) for v in (1, 2, 2.5, 5, 10)) < 1e-9
        assert levels[0] <= lo + 1e-12 and levels[-1] >= min(hi, lo + 1.0) - 1e-12
        assert np.allclose(levels / step[0], np.round(levels / step[0]))  # multiples of the step
