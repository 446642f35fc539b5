"""The reader of one mapping of a mission file: it takes the keys one by one, each checked as what
it must be (a number in its range, an integer, a choice, a vector, a matrix, a sub-section), then
refuses the keys nobody took. Every refusal is one line naming the file and the dotted field."""

from __future__ import annotations

import math
from typing import Any, Callable

from designer.mission.errors import MissionError, kind, show
from designer.mission.keys import closest, misspelling
from designer.mission.limits import LIMITS, MAGNITUDE


class Section:
    """A mapping being read: takes keys one by one, then rejects the ones nobody took.

    data : the mapping (None reads as empty)
    key : str, its dotted name in the file ("" for the top level, ``"gps.regions[1]"`` for an item)
    source : str, the file's name, which starts every message
    """

    def __init__(self, data: Any, key: str, source: str):
        self.key, self.source = key, source
        if data is None:
            data = {}
        if not isinstance(data, dict):
            self.fail(f"must be a mapping, got {kind(data)}")
        self.data, self.taken = data, set()

    def name(self, key: str) -> str:
        """The dotted name of ``key`` in the file."""
        return f"{self.key}.{key}" if self.key else key

    def fail(self, message: str, key: str | None = None) -> None:
        """Raise :class:`MissionError` ``"<file>: <field>: <message>"`` for ``key`` (default: the section)."""
        field_name = self.name(key) if key else self.key
        raise MissionError(f"{self.source}: {field_name}: {message}" if field_name else f"{self.source}: {message}")

    def has(self, key: str) -> bool:
        """Whether ``key`` is given (a null counts as not given)."""
        return self.data.get(key) is not None

    def raw(self, key: str, default: Any = ...) -> Any:
        """The value of ``key`` as read from YAML, or ``default`` when not given (required without one)."""
        self.taken.add(key)
        if key not in self.data or self.data[key] is None:
            if default is ...:
                self._missing(key)
            return default
        return self.data[key]

    def _missing(self, key: str) -> None:
        """Refuse the missing required ``key``: by the typo that stands for it when one does (a
        typo hides the cause behind "is required"), else as required."""
        typo = misspelling(key, self.data)
        if typo is not None:
            self.fail(f"unknown key {typo!r} — did you mean {key!r}?")
        self.fail("is required", key)

    def section(self, key: str, required: bool = True) -> "Section":
        """The reader of the mapping under ``key``."""
        if required and key not in self.data:
            self._missing(key)
        return type(self)(self.raw(key, {}), self.name(key), self.source)

    def at(self, key: str, i: int, value: Any) -> "Section":
        """The reader of item ``i`` (the mapping ``value``) of the list under ``key``."""
        return type(self)(value, f"{self.name(key)}[{i}]", self.source)

    def describe(self, value: Any) -> str:
        """What kind of YAML value ``value`` is, for messages ("a mapping", "a list", ...)."""
        return kind(value)

    def points(self, key: str, dims: tuple[int, ...], at_least: int) -> list[tuple[float, ...]]:
        """A list of at least ``at_least`` points, each a list of n numbers (n in ``dims``, the same for all)."""
        value = self.raw(key)
        if not isinstance(value, list):
            self.fail(f"must be a list of points, got {kind(value)}", key)
        if len(value) < at_least:
            self.fail(f"fewer than {at_least} points (got {len(value)})", key)
        points = []
        for i, item in enumerate(value):
            if not isinstance(item, list) or len(item) not in dims:
                allowed = " or ".join(str(d) for d in dims)
                self.fail(f"item {i}: must be a point of {allowed} numbers, got {show(item)}", key)
            points.append(tuple(number(v, lambda m, i=i: self.fail(f"item {i}: {m}", key)) for v in item))
        if len({len(pt) for pt in points}) != 1:
            self.fail("points must all have the same number of coordinates", key)
        return points

    def number(self, key: str, default: Any = ..., *, positive: bool = False, at_least: float | None = None) -> float:
        """A finite number within its :data:`~designer.mission.limits.LIMITS` range (else ±MAGNITUDE)."""
        own = self.name(key) in LIMITS  # then its own range is named instead of the general one
        value = number(self.raw(key, default), lambda m: self.fail(m, key), math.inf if own else MAGNITUDE)
        if positive and not value > 0:
            self.fail(f"must be > 0, got {value:g}", key)
        if at_least is not None and value < at_least:
            self.fail(f"must be ≥ {at_least:g}, got {value:g}", key)
        self._within_limits(key, value)
        return value

    def integer(self, key: str, default: Any = ..., *, at_least: int = 0) -> int:
        """An integer (a float with no fraction counts) of at least ``at_least``, within its limits."""
        value = self.raw(key, default)
        if isinstance(value, float) and value.is_integer() and abs(value) <= 2**53:
            value = int(value)  # 1e3 is the integer 1000
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(f"must be an integer, got {kind(value)} {show(value)}", key)
        if value < at_least:
            self.fail(f"must be ≥ {at_least}, got {show(value)}", key)
        self._within_limits(key, value)
        return int(value)

    def _within_limits(self, key: str, value: float) -> None:
        """Refuse a value outside its :data:`~designer.mission.limits.LIMITS` range, naming the range."""
        lo, hi = LIMITS.get(self.name(key), (-math.inf, math.inf))
        if not lo <= value <= hi:
            got = f"{value:g}" if abs(value) <= 1e300 else show(value)  # an integer past any float has no :g
            self.fail(f"must lie in [{lo:g}, {hi:g}] (designer's limits), got {got}", key)

    def boolean(self, key: str, default: Any = ...) -> bool:
        """``true`` or ``false``."""
        value = self.raw(key, default)
        if not isinstance(value, bool):
            self.fail(f"must be true or false, got {kind(value)} {show(value)}", key)
        return value

    def choice(self, key: str, options: tuple[str, ...], default: Any = ...) -> str:
        """One of the words ``options``."""
        value = self.raw(key, default)
        if value not in options:
            self.fail(f"must be one of {', '.join(options)}, got {show(value)}", key)
        return value

    def vector(self, key: str, length: int | None = None, default: Any = ...) -> tuple[float, ...]:
        """A list of finite numbers, of ``length`` numbers when given."""
        value = self.raw(key, default)
        if not isinstance(value, list):
            self.fail(f"must be a list of numbers, got {kind(value)}", key)
        numbers = tuple(number(v, lambda m, i=i: self.fail(f"item {i}: {m}", key)) for i, v in enumerate(value))
        if length is not None and len(numbers) != length:
            self.fail(f"must have {length} numbers, got {len(numbers)}", key)
        return numbers

    def matrix(self, key: str, n: int, default: Any = ...) -> tuple[tuple[float, ...], ...]:
        """A scalar (times the identity), a list of n numbers (the diagonal) or an n×n list of lists."""
        value = self.raw(key, default)
        fail = lambda m: self.fail(m, key)  # noqa: E731
        if isinstance(value, list) and value and all(isinstance(r, list) for r in value):
            rows = [tuple(number(v, fail) for v in r) for r in value]
            if len(rows) != n or any(len(r) != n for r in rows):
                fail(f"must be {n}×{n} to match the state, got {len(rows)} rows of {[len(r) for r in rows]}")
            return tuple(rows)
        if isinstance(value, list):
            diag = [number(v, fail) for v in value]
            if len(diag) != n:
                fail(f"a diagonal must have {n} numbers to match the state, got {len(diag)}")
            return tuple(tuple(diag[i] if i == j else 0.0 for j in range(n)) for i in range(n))
        scalar = number(value, fail)
        return tuple(tuple(scalar if i == j else 0.0 for j in range(n)) for i in range(n))

    def done(self) -> None:
        """Refuse the first key nobody took: with the valid key it most likely misspells, else
        listing the valid ones (``design: unknown key 'vmax' — did you mean 'v_max'?``)."""
        unknown = [k for k in self.data if k not in self.taken]
        if unknown:
            key = unknown[0]
            guess = closest(key, self.taken) if isinstance(key, str) else None
            if guess is not None:
                self.fail(f"unknown key {show(key)} — did you mean {guess!r}?")
            self.fail(f"unknown key {show(key)} (valid keys: {', '.join(sorted(self.taken))})")


def number(value: Any, fail: Callable[[str], None], magnitude: float = MAGNITUDE) -> float:
    """``value`` as a float: a finite number (not a boolean) within ±``magnitude``; else ``fail(message)``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(f"must be a number, got {kind(value)} {show(value)}")
    try:
        value = float(value)
    except OverflowError:
        fail("must be finite, got an integer of more than 300 digits")
    if not math.isfinite(value):
        fail(f"must be finite, got {value}")
    if abs(value) > magnitude:
        fail(f"must lie within ±{magnitude:g} (designer's limits), got {value:g}")
    return value
