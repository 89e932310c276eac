"""The measured-data file layout (``docs/fit.md``), and the writer of data in it.

A data file is CSV: a ``# units: si`` or ``# units: nondimensional`` line, optional ``#``
comment lines, a header row and numeric rows. The columns per units are :data:`TIME_COLUMNS`
(a tip time series) and :data:`FRF_COLUMNS` (a stepped-sine FRF). The reader, which converts
to the nondimensional variables and checks every row, is :func:`efn_jax.read_data`; the data
objects give their own columns in either units (``data.columns(units, actuator)``).
"""

from __future__ import annotations

from pathlib import Path

from ._files import write_atomic

__all__ = ["FRF_COLUMNS", "TIME_COLUMNS", "UNITS", "data_text", "write_data"]

UNITS = ("si", "nondimensional")
TIME_COLUMNS = {"si": ("t", "d", "p_in"), "nondimensional": ("T", "D", "P_in")}
FRF_COLUMNS = {"si": ("f", "magnitude", "phase"), "nondimensional": ("nu", "magnitude", "phase")}


def data_text(names, columns, units: str, comments=()) -> str:
    """The file's text: the units line, ``comments`` (one ``#`` line each), the header
    ``names`` and one row per sample (10 significant digits)."""
    lines = [f"# units: {units}", *(f"# {c}" for c in comments), ",".join(names)]
    lines += [",".join(f"{v:.10g}" for v in row) for row in zip(*columns)]
    return "\n".join(lines) + "\n"


def write_data(path, data, actuator=None, units="nondimensional", comments=()):
    """Write a :class:`~efn_jax.TimeSeries` or :class:`~efn_jax.FrequencyData` in the layout
    :func:`efn_jax.read_data` reads (atomically; SI needs the actuator).

    Raises:
        ValueError: unknown ``units``, or ``units="si"`` without an actuator.
    """
    if units not in UNITS:
        raise ValueError(f"units must be one of {UNITS}, got {units!r}")
    if units == "si" and actuator is None:
        raise ValueError("units='si' needs the actuator")
    names, columns = data.columns(units, actuator)
    write_atomic(Path(path), data_text(names, columns, units, comments))
