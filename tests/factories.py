"""Small mission factories shared by the tests."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import yaml

from designer.mission.model import Mission, parse_mission

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "paper.yaml"


def paper_dict() -> dict:
    """The parsed content of problems/paper.yaml (a fresh copy each call)."""
    return copy.deepcopy(yaml.safe_load(PAPER.read_text()))


def with_overrides(data: dict, overrides: dict) -> dict:
    """Apply dotted overrides such as ``{"design.v_max": 3}``; a value of ``...`` deletes the key."""
    data = copy.deepcopy(data)
    for dotted, value in overrides.items():
        *parents, last = dotted.split(".")
        node = data
        for key in parents:
            node = node.setdefault(key, {})
        if value is ...:
            node.pop(last, None)
        else:
            node[last] = value
    return data


def mission(**overrides) -> Mission:
    """The paper's mission with dotted overrides given as keyword arguments with ``__`` for dots.

    Example: ``mission(design__v_max=3.0, design__kind="optimised")``.
    """
    return parse_mission(with_overrides(paper_dict(), {k.replace("__", "."): v for k, v in overrides.items()}), source="paper.yaml", name="paper")


def paper_bound(**overrides) -> Mission:
    """:func:`mission` under the paper's growth bound, eq. (24) (``dwell.bound: paper``), for the
    tests that check the paper's own numbers."""
    return mission(dwell__bound="paper", **overrides)


def paper_field(points):
    """The paper's field (eq. 33; docs/design.md §6) at ``points`` (shape (k, 2)), written out here."""
    x, y = points[:, 0], points[:, 1]
    return (
        5 * np.exp(-0.5 * ((x + 2) ** 2 + y**2))
        + 5 * np.exp(-0.5 * ((x - 2) ** 2 + y**2))
        + 4 * np.exp(-0.5 * (x**2 + (y - 2) ** 2))
        + 4 * np.exp(-0.5 * (x**2 + (y + 2) ** 2))
    )


def addresses(node, prefix=()):
    """Every key path and list-index path in a nested dict/list (for mutation tests)."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(prefix + (k,))
            out += addresses(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(prefix + (i,))
            out += addresses(v, prefix + (i,))
    return out


def mutate(data, tree, paths, values) -> None:
    """Delete or replace one to three random parts of a nested mission ``tree`` in place.

    data : hypothesis ``st.data()``; paths : from :func:`addresses`; values : strategy of replacements.
    """
    from hypothesis import strategies as st

    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        address = data.draw(st.sampled_from(paths), label="address")
        node = tree
        try:
            for key in address[:-1]:
                node = node[key]
            node[address[-1]]
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced this part
        if not isinstance(node, (dict, list)):
            continue  # ... with a string, which indexes like a list but cannot be assigned to
        if data.draw(st.booleans(), label="delete"):
            del node[address[-1]]
        else:
            node[address[-1]] = data.draw(values, label="value")


def clear_of_axes(ax, legend) -> bool:
    """Whether the legend's box lies wholly outside the axes' box (so it covers no data)."""
    ax.figure.canvas.draw()
    a, b = ax.get_window_extent(), legend.get_window_extent()
    return b.x0 >= a.x1 or b.x1 <= a.x0 or b.y0 >= a.y1 or b.y1 <= a.y0


def moving_cycle(u_in: float = 3.0, u_out: float = 2.5, delta: float = 1.5):
    """One cycle on the paper's circle (radius 2, GPS disk radius 1) whose junctions move
    (``design.junctions: free``): A from x̂(0) to (1, 0), U1 to the path at s = 0 ending at
    ``u_in`` m/s, U2 over ``delta`` m from ``u_in`` to ``u_out`` m/s, U3 from ``u_out`` m/s to a
    cushion. Returns (mission, design); its V̄ columns are placeholders."""
    from designer.planning.optimise.table import with_peaks
    from designer.planning.phases import Design, Phase

    m = mission()
    nan = float("nan")
    start = tuple(m.x_hat0[:2])
    q, r = tuple(m.path.point(0.0)), tuple(m.path.point(delta))
    cushion = tuple(0.1 * np.asarray(r) / np.linalg.norm(r))
    phases = (Phase("A", 0, 0.0, 1.0, start, (1.0, 0.0), nan, nan, 0.1, 0.1),
              Phase("U1", 0, 1.0, 0.5, (1.0, 0.0), q, nan, nan, 0.1, 0.1, 0.0, u_in),
              Phase("U2", 0, 1.5, 0.8, q, r, 0.0, delta, 0.1, 0.1, u_in, u_out),
              Phase("U3", 0, 2.3, 0.5, r, cushion, nan, nan, 0.1, 0.1, u_out, 0.0))
    return m, Design("optimised", with_peaks(phases, m.path), tuple(m.x_hat0[2:]), True)


class Stamped:
    """A stderr that records when each line was written (time.monotonic, s), for the tests of
    progress lines (tests/test_progress.py, tests/test_cli.py)."""

    def __init__(self):
        self.lines: list[tuple[float, str]] = []

    def write(self, text: str) -> int:
        import time

        self.lines += [(time.monotonic(), line) for line in text.splitlines() if line]
        return len(text)

    def flush(self) -> None:
        pass
