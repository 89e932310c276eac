"""A scene key's type, range and default, and the one-line errors a scene reports.

:class:`Key` is one key of a scene table (its type, allowed values, default and a line of
documentation); :meth:`Key.check` turns a raw TOML value into the checked value or raises
:class:`InvalidValue` with what is wrong, which the schema's validation prefixes with the file,
the table and the key. :class:`SceneError` carries every problem of a scene, one line each:

    scene.toml: [inlet] kind: unknown value 'stpe' (did you mean 'step'?); expected one of …

:func:`show` writes a value as the user wrote it, :func:`prefixed` turns a library error into a
scene error, and :func:`suggest` is the one "did you mean" helper of the package.

Example:
    >>> Key("number", "a length", low=0.0, low_open=True).check(0.5)
    0.5
    >>> Key("choice", choices=("step", "sine")).check("stpe")
    Traceback (most recent call last):
    ...
    efn_jax._app._keys.InvalidValue: unknown value 'stpe' (did you mean 'step'?); expected one of 'step', 'sine'
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .._core._validate import suggest as suggest

__all__ = [
    "InvalidValue",
    "Key",
    "SceneError",
    "number_key",
    "physical_key",
    "positive_key",
    "prefixed",
    "quoted",
    "show",
    "suggest",
]


class SceneError(ValueError):
    """A problem with a scene file (bad TOML, unknown key, wrong type or value, missing file).

    ``problems`` lists one line per problem; ``str(error)`` joins them with newlines.
    """

    def __init__(self, problems):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class InvalidValue(Exception):
    """Raised by :meth:`Key.check`; the validation adds the file and the key path."""


def show(value) -> str:
    """A value as a user wrote it: ``1.0``, not ``np.float64(1.0)``; strings quoted."""
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list | tuple):
        return "a list"
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, np.ndarray):
        return repr(value.tolist())
    return repr(value)


def prefixed(source: str, where: str, error) -> SceneError:
    """A :class:`SceneError` ``"source: where: message"`` from a library error's first line.

    A message that already starts with ``source:`` is not prefixed twice.
    """
    message = str(error).splitlines()[0] if str(error) else type(error).__name__
    for lead in (f"{source}: ", f"{where}: "):
        if message.startswith(lead):
            message = message[len(lead) :]
    return SceneError(f"{source}: {where}: {message}" if where else f"{source}: {message}")


@dataclasses.dataclass(frozen=True)
class Key:
    """One key: its type, allowed values, default and a one-line description (for the docs).

    Types: ``number``, ``integer``, ``bool``, ``string``, ``path``, ``choice`` (one of
    ``choices``), ``numbers`` (a number or a non-empty list), ``auto_int`` (``"auto"`` or an
    integer), ``names`` (a string or a list of distinct ``choices``), ``values`` (a table
    ``{name = number}`` with names in ``choices``), ``band`` (``[lo, hi]`` with
    ``low <= lo < hi``) and ``start`` (``"uniform"`` or ``"mode:K"`` with an integer K >= 1).
    """

    type: str
    doc: str = ""
    default: Any = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple = ()
    #: for positive physical values: the smallest magnitude the derived groups can represent
    floor: float | None = None

    def check(self, value):
        t = self.type
        if t == "bool":
            if not isinstance(value, bool):
                raise InvalidValue(f"expected true or false, got {show(value)}")
            return value
        if t in ("string", "path"):
            if not isinstance(value, str):
                raise InvalidValue(f"expected a string, got {show(value)}")
            return value
        if t == "choice":
            if not isinstance(value, str):
                raise InvalidValue(f"expected one of {quoted(self.choices)}, got {show(value)}")
            if value not in self.choices:
                hint = suggest(value, self.choices)
                raise InvalidValue(
                    f"unknown value {value!r}{hint}; expected one of {quoted(self.choices)}"
                )
            return value
        if t == "names":
            items = [value] if isinstance(value, str) else value
            if not (isinstance(items, list) and items and all(isinstance(v, str) for v in items)):
                shown = "[]" if items == [] else show(value)
                raise InvalidValue(f"expected a name or a non-empty list of names, got {shown}")
            for v in items:
                if v not in self.choices:
                    raise InvalidValue(
                        f"unknown parameter {v!r}{suggest(v, self.choices)}; valid: "
                        f"{quoted(self.choices)}"
                    )
            if len(set(items)) != len(items):
                raise InvalidValue(f"lists a name twice: {items}")
            return list(items)
        if t == "values":
            if not isinstance(value, dict):
                raise InvalidValue(f"expected a table {{name = value}}, got {show(value)}")
            for k, v in value.items():
                if k not in self.choices:
                    raise InvalidValue(f"{k}: unknown parameter{suggest(k, self.choices)}")
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise InvalidValue(f"{k}: expected a finite number, got {show(v)}")
            return dict(value)
        if t == "table":
            if not isinstance(value, dict):
                raise InvalidValue(f"expected a table {{key = value, ...}}, got {show(value)}")
            return dict(value)
        if t == "band":
            if not (isinstance(value, list) and len(value) == 2):
                raise InvalidValue(f"expected [lo, hi] (two numbers), got {show(value)}")
            lo, hi = (self._number(v, index=i) for i, v in enumerate(value))
            if not lo < hi:
                raise InvalidValue(f"expected lo < hi, got [{lo!r}, {hi!r}]")
            return (float(lo), float(hi))
        if t == "start":
            if value == "uniform":
                return value
            k = value.split(":", 1)[1] if isinstance(value, str) and ":" in value else ""
            if not (isinstance(value, str) and value.startswith("mode:") and k.isdigit()):
                raise InvalidValue(
                    f"expected 'uniform' or 'mode:K' with an integer K >= 1, got {show(value)}"
                )
            if int(k) < 1:
                raise InvalidValue(f"mode:K needs K >= 1, got {value!r}")
            return value
        if t == "auto_int":
            if value == "auto":
                return value
            if isinstance(value, str):
                raise InvalidValue(f"expected an integer or 'auto', got {show(value)}")
            return self._number(value, integer=True)
        if t == "numbers":
            if isinstance(value, list):
                if not value:
                    raise InvalidValue("expected a non-empty list of numbers, got []")
                return [self._number(v, index=i) for i, v in enumerate(value)]
            return [self._number(value)]
        return self._number(value, integer=(t == "integer"))

    def _number(self, value, integer=False, index=None):
        where = f"entry {index}: " if index is not None else ""
        if isinstance(value, bool) or not isinstance(value, int | float):
            kind = "an integer" if integer else "a number"
            raise InvalidValue(f"{where}expected {kind}, got {show(value)}")
        if integer and not isinstance(value, int):
            raise InvalidValue(f"{where}expected an integer, got {show(value)}")
        if not math.isfinite(value):
            raise InvalidValue(f"{where}must be finite, got {value!r}")
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            op = ">" if self.low_open else ">="
            raise InvalidValue(f"{where}must be {op} {_fmt(self.low)}, got {value!r}")
        if self.floor is not None and value < self.floor:
            raise InvalidValue(
                f"{where}must be in [{_fmt(self.floor)}, {_fmt(self.high)}], got {value!r}"
            )
        if self.high is not None and value > self.high:
            if self.floor is not None:
                raise InvalidValue(
                    f"{where}must be in [{_fmt(self.floor)}, {_fmt(self.high)}], got {value!r}"
                )
            raise InvalidValue(f"{where}must be <= {_fmt(self.high)}, got {value!r}")
        return value


def _fmt(x):
    x = float(x)
    return repr(int(x)) if x.is_integer() and abs(x) < 1e6 else f"{x:g}"


def quoted(choices) -> str:
    """``'a', 'b'``: the choices as a user types them."""
    return ", ".join(repr(c) for c in choices)


def positive_key(doc, default=None):
    """A number > 0."""
    return Key("number", doc, default, low=0.0, low_open=True)


def number_key(doc, default=None, **kw):
    """A number (``low``, ``high`` as :class:`Key`)."""
    return Key("number", doc, default, **kw)


def physical_key(doc, low, high):
    """A positive physical value in ``[low, high]`` (``low``: the smallest representable)."""
    return Key("number", doc, low=0.0, low_open=True, floor=low, high=high)
