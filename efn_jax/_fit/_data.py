"""Measured data for calibration: tip time series and stepped-sine FRFs, read and written.

Files are CSV with a ``# units: si`` or ``# units: nondimensional`` line, a header row and
numeric rows (``docs/fit.md``); :func:`read_data` converts SI files with the actuator
(``T = Ωt``, ``D = d/h``, ``P = p/E``, ``ν = 2πf/Ω``) and :func:`write_data` writes the same
layout (:mod:`efn_jax._io._data_files`, from each object's :meth:`TimeSeries.columns`). Every
problem is a :class:`DataError` naming the file, the line or the column.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path

import numpy as np

from .._core._validate import suggest
from .._io._data_files import FRF_COLUMNS, TIME_COLUMNS, UNITS
from .._io._data_files import write_data as write_data

__all__ = ["DataError", "FrequencyData", "TimeSeries", "read_data", "write_data"]


class DataError(ValueError):
    """A measured-data file or array that cannot be fitted; the message names file, row, column."""


# ---------------------------------------------------------------------------------------------
# data


@dataclasses.dataclass(frozen=True)
class TimeSeries:
    """A measured tip time series, nondimensional.

    Attributes:
        T: beam times ``Ωt``, shape ``(n,)``, strictly increasing, ≥ 0.
        D: deflection ``d/h`` at X, shape ``(n,)``.
        P_in: sampled inlet ``p/E`` at T (shape ``(n,)``) or None.
        X: the measured point (default the tip).
        source: where it came from (file name), for messages.
        units: the file's units (``"si"`` or ``"nondimensional"``).
    """

    T: np.ndarray
    D: np.ndarray
    P_in: np.ndarray | None = None
    X: float = 1.0
    source: str = "<array>"
    units: str = "nondimensional"

    def __post_init__(self):
        T = np.asarray(self.T, float)
        D = np.asarray(self.D, float)
        object.__setattr__(self, "T", T)
        object.__setattr__(self, "D", D)
        names = ("T", "D") if self.P_in is None else ("T", "D", "P_in")
        cols = [T, D] if self.P_in is None else [T, D, np.asarray(self.P_in, float)]
        if self.P_in is not None:
            object.__setattr__(self, "P_in", cols[2])
        _check_columns(self.source, names, cols, time_like=True)

    @property
    def n(self) -> int:
        return int(self.T.size)

    def columns(self, units: str = "nondimensional", actuator=None):
        """``(names, columns)`` of a data file in ``units`` (SI: ``t = T/Ω``, ``d = D h``,
        ``p = P E``, with the actuator's Ω, h, E)."""
        T, D, P = self.T, self.D, self.P_in
        if units == "si":
            omega, E, h = (float(v) for v in (actuator.omega, actuator.E, actuator.h))
            T, D = T / omega, D * h
            P = None if P is None else P * E
        names = TIME_COLUMNS[units][: 2 if P is None else 3]
        return names, [T, D] + ([] if P is None else [P])


@dataclasses.dataclass(frozen=True)
class FrequencyData:
    """Stepped-sine frequency response of the tip per unit inlet amplitude, nondimensional.

    Attributes:
        nu: angular frequencies ``ν = ω/Ω``, strictly increasing, ≥ 0.
        magnitude: ``|D/P̄|`` (> 0).
        phase: ``arg(D/P̄)`` in radians, in the paper's sign convention (the static response is
            ``−KΦ̄/2``: phase π at ν → 0); compared modulo 2π.
    """

    nu: np.ndarray
    magnitude: np.ndarray
    phase: np.ndarray
    X: float = 1.0
    source: str = "<array>"
    units: str = "nondimensional"

    def __post_init__(self):
        cols = [np.asarray(c, float) for c in (self.nu, self.magnitude, self.phase)]
        for name, col in zip(("nu", "magnitude", "phase"), cols):
            object.__setattr__(self, name, col)
        _check_columns(self.source, ("nu", "magnitude", "phase"), cols, time_like=True)
        bad = np.flatnonzero(cols[1] <= 0)
        if bad.size:
            raise DataError(
                f"{self.source}: data row {bad[0] + 1}: magnitude must be > 0, got {cols[1][bad[0]]!r}"
            )

    @property
    def n(self) -> int:
        return int(self.nu.size)

    def columns(self, units: str = "nondimensional", actuator=None):
        """``(names, columns)`` of a data file in ``units`` (SI: ``f = νΩ/2π`` in Hz,
        ``|d/p| = |D/P̄| h/E``, with the actuator's Ω, h, E)."""
        x, mag = self.nu, self.magnitude
        if units == "si":
            omega, E, h = (float(v) for v in (actuator.omega, actuator.E, actuator.h))
            x, mag = x * omega / (2 * np.pi), mag * h / E
        return FRF_COLUMNS[units], [x, mag, self.phase]

    @property
    def response(self) -> np.ndarray:
        return self.magnitude * np.exp(1j * self.phase)


def _check_columns(source, names, cols, time_like, lines=None):
    """Shapes, finiteness (row named) and a strictly increasing, non-negative first column."""
    n = cols[0].shape
    for name, col in zip(names, cols):
        if col.ndim != 1 or col.shape != n:
            raise DataError(f"{source}: column {name!r} must be 1-D of length {n}, got {col.shape}")
    if n[0] == 0:
        raise DataError(f"{source}: no data rows")

    def where(i):
        return f"line {lines[i]}" if lines is not None else f"data row {i + 1}"

    for name, col in zip(names, cols):
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            raise DataError(
                f"{source}: {where(bad[0])}: column {name!r} is not finite ({float(col[bad[0]])!r})"
            )
    x = cols[0]
    if time_like:
        if np.any(x < 0):
            i = int(np.flatnonzero(x < 0)[0])
            raise DataError(f"{source}: {where(i)}: {names[0]} = {float(x[i])!r} is negative")
        steps = np.diff(x)
        if np.any(steps <= 0):
            i = int(np.flatnonzero(steps <= 0)[0]) + 1
            raise DataError(
                f"{source}: {where(i)}: {names[0]} = {float(x[i])!r} does not exceed the previous "
                f"row's {float(x[i - 1])!r} ({names[0]} must be strictly increasing)"
            )


def _read_text(path: Path, source: str) -> str:
    try:
        return path.read_text("utf-8")
    except UnicodeDecodeError as err:
        raise DataError(
            f"{source}: not a UTF-8 text file (byte 0x{err.object[err.start]:02x} at offset "
            f"{err.start}); save the data as UTF-8 CSV"
        ) from None
    except OSError as err:
        raise DataError(f"{source}: cannot read data file ({err.strerror})") from None


def _split(text: str):
    """``(meta, header, header_line, rows, lines)``: the ``# key: value`` comments, the first
    other row (the header) and its line number, and the data rows with their line numbers."""
    meta: dict[str, str] = {}
    header, header_line = None, 0
    rows: list[list[str]] = []
    lines: list[int] = []
    for number, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or all(not c.strip() for c in row):
            continue
        first = row[0].strip()
        if first.startswith("#"):
            comment = ",".join(row).lstrip("#").strip()
            if ":" in comment:
                key, value = comment.split(":", 1)
                meta[key.strip().lower()] = value.strip()
            continue
        if header is None:
            header = [c.strip() for c in row]
            header_line = number
            continue
        rows.append(row)
        lines.append(number)
    return meta, header, header_line, rows, lines


def _units(source, meta) -> str:
    units = meta.get("units")
    if units is None:
        raise DataError(
            f"{source}: missing the units line: start the file with '# units: si' or "
            "'# units: nondimensional'"
        )
    units = units.lower()
    if units not in UNITS:
        raise DataError(
            f"{source}: units {units!r} unknown; use one of {UNITS}{suggest(units, UNITS, cutoff=0.5)}"
        )
    return units


def _columns(source, units, header, header_line):
    """``(is_frf, required columns)`` of a header: every name known, none twice, one kind."""
    time_cols, frf_cols = TIME_COLUMNS[units], FRF_COLUMNS[units]
    allowed = time_cols + frf_cols
    for name in header:
        if name not in allowed:
            other = "nondimensional" if units == "si" else "si"
            hint = suggest(name, allowed, cutoff=0.5)
            if name in TIME_COLUMNS[other] + FRF_COLUMNS[other]:
                near = hint.replace(" (did you mean ", "; did you mean ")[:-1]
                hint = f" ({name!r} is a column of '# units: {other}' files{near})"
            raise DataError(
                f"{source}: line {header_line}: unknown column {name!r}{hint}; columns for "
                f"'# units: {units}' are {list(time_cols)} (time series) or {list(frf_cols)} "
                "(frequency response)"
            )
    if len(set(header)) != len(header):
        dup = next(c for c in header if header.count(c) > 1)
        raise DataError(f"{source}: line {header_line}: column {dup!r} appears twice")
    is_frf = any(c in frf_cols for c in header)
    need = frf_cols if is_frf else time_cols[:2]
    if is_frf and any(c in time_cols for c in header):
        raise DataError(
            f"{source}: line {header_line}: mixes time-series columns {list(time_cols)} with "
            f"frequency-response columns {list(frf_cols)}; a file holds one kind"
        )
    missing = [c for c in need if c not in header]
    if missing:
        raise DataError(f"{source}: line {header_line}: missing column(s) {missing}")
    return is_frf, need


def _values(source, header, rows, lines) -> dict:
    """``{column: values}`` of the data rows (every field a number; one line named else)."""
    values = np.full((len(rows), len(header)), np.nan)
    for i, (row, number) in enumerate(zip(rows, lines)):
        if len(row) != len(header):
            raise DataError(
                f"{source}: line {number}: {len(row)} fields, the header has {len(header)}"
            )
        for k, cell in enumerate(row):
            try:
                values[i, k] = float(cell)
            except ValueError:
                raise DataError(
                    f"{source}: line {number}: column {header[k]!r}: {cell.strip()!r} is not a "
                    "number"
                ) from None
    if not rows:
        raise DataError(f"{source}: no data rows")
    return {name: values[:, k] for k, name in enumerate(header)}


def read_data(path, actuator=None, X: float = 1.0):
    """Read a measured-response CSV (layout in ``docs/fit.md``) into nondimensional data.

    The file starts with comment lines ``# key: value``; ``# units: si`` or
    ``# units: nondimensional`` is required. Then a header row and numeric rows:

    * time series — si: ``t`` (s), ``d`` (m), optional ``p_in`` (Pa);
      nondimensional: ``T``, ``D``, optional ``P_in``;
    * stepped-sine FRF — si: ``f`` (Hz), ``magnitude`` (m/Pa), ``phase`` (rad);
      nondimensional: ``nu``, ``magnitude`` (``|D/P̄|``), ``phase`` (rad).

    SI files are converted with the actuator: ``T = Ωt``, ``D = d/h``, ``P = p/E``,
    ``ν = 2πf/Ω``, ``|D/P̄| = |d/p|·E/h``.

    Args:
        path: the CSV file.
        actuator: an :class:`efn_jax.Actuator`; required for ``units: si``.
        X: the measured beam point (default the tip).

    Returns:
        :class:`TimeSeries` or :class:`FrequencyData`.

    Raises:
        DataError: naming the file and the line or column: missing units, unknown or missing
            columns (with the nearest valid name), wrong field counts, non-numeric or NaN
            entries, negative or non-increasing time/frequency.
    """
    path = Path(path)
    source = str(path)
    text = _read_text(path, source)
    meta, header, header_line, rows, lines = _split(text)
    units = _units(source, meta)
    if header is None:
        raise DataError(f"{source}: no header row (column names) after the comment lines")
    is_frf, need = _columns(source, units, header, header_line)
    cols = _values(source, header, rows, lines)
    time_cols = TIME_COLUMNS[units]
    names = list(need) + ([time_cols[2]] if time_cols[2] in cols and not is_frf else [])
    _check_columns(source, names, [cols[c] for c in names], time_like=True, lines=lines)
    if units == "si" and actuator is None:
        raise DataError(
            f"{source}: '# units: si' data need an actuator (geometry, E, Ω) to convert to the "
            "nondimensional variables; pass actuator= or give the scene an [actuator] table"
        )
    if is_frf:
        x, mag, ph = (cols[c] for c in FRF_COLUMNS[units])
        bad = np.flatnonzero(mag <= 0)
        if bad.size:
            raise DataError(
                f"{source}: line {lines[bad[0]]}: magnitude must be > 0, got {mag[bad[0]]!r}"
            )
        if units == "si":
            omega, E, h = (float(v) for v in (actuator.omega, actuator.E, actuator.h))
            x, mag = 2.0 * np.pi * x / omega, mag * E / h
        return FrequencyData(x, mag, ph, X=X, source=source, units=units)
    T, D = cols[time_cols[0]], cols[time_cols[1]]
    P = cols.get(time_cols[2])
    if units == "si":
        omega, E, h = (float(v) for v in (actuator.omega, actuator.E, actuator.h))
        T, D = T * omega, D / h
        P = None if P is None else P / E
    return TimeSeries(T, D, P, X=X, source=source, units=units)
