"""Calibration: least-squares fits of ζ, the gain K and τ (and a time offset, the inlet rise time)
to a measured tip response, with Gauss–Newton uncertainties.

What is fitted (``params``):

| name | meaning | fitted as |
| --- | --- | --- |
| ``zeta`` | damping ratio ζ ∈ (0, 1) | ``logit ζ`` |
| ``gain`` | coupling gain K > 0 | ``log K`` |
| ``tau`` | fluid/beam time ratio τ > 0 | ``log τ`` |
| ``delta`` | inlet rise/decay time δ > 0 (``SmoothedStep``, :class:`SmoothedRelease`) | ``log δ`` |
| ``t0`` | time offset T₀ of the inlet in the data clock (beam time) | ``T₀`` |

Every parameter is mapped to an unconstrained coordinate ``u`` so that any step of the solver
gives a physical model (τ, K, δ > 0; 0 < ζ < 1). The solver is optimistix's
Levenberg–Marquardt on the residual vector ``r(u)``; the Jacobian is exact (forward-mode
automatic differentiation through the closed-form, exact-hold or FRF solution).

Uncertainties are Gauss–Newton: ``Cov(u) = σ² (JᵀJ)⁻¹`` with ``σ² = RSS/(n − p)`` and J the
Jacobian at the optimum, mapped to the physical parameters by the delta method
``Cov(θ) = G Cov(u) Gᵀ``, ``G = diag(dθ/du)``. Correlations are invariant under this map.

Residuals:

* time series: ``D_model(X, T − T₀) − D_measured`` (nondimensional, ``D = d/h``);
* stepped-sine FRF: ``log(H_model/H_measured)`` split into its real part (the log-magnitude
  error) and imaginary part (the phase error, wrapped into (−π, π]), one common σ: a relative
  magnitude error ε and a phase error of ε rad weigh the same.

Data files: see :func:`read_data` and ``docs/fit.md``.
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import io
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._frf import _frf
from ._inlets import Inlet, Release, Samples, SmoothedRelease, SmoothedStep
from ._model import Model
from ._response import _closed, _hold_grid, _lti

__all__ = [
    "PARAMETERS",
    "DataError",
    "FitResult",
    "FrequencyData",
    "TimeSeries",
    "fit",
    "parse_fit_table",
    "read_data",
    "run_fit_scene",
    "write_data",
]

#: Fittable parameters and their unconstrained coordinates.
PARAMETERS = {"zeta": "logit", "gain": "log", "tau": "log", "delta": "log", "t0": "identity"}

UNITS = ("si", "nondimensional")
TIME_COLUMNS = {"si": ("t", "d", "p_in"), "nondimensional": ("T", "D", "P_in")}
FRF_COLUMNS = {"si": ("f", "magnitude", "phase"), "nondimensional": ("nu", "magnitude", "phase")}


class DataError(ValueError):
    """A measured-data file or array that cannot be fitted; the message names file, row, column."""


# ---------------------------------------------------------------------------------------------
# a smoothed release inlet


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


def _suggest(word, options):
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.5)
    if not close:
        close = [o for o in options if o.lower() == word.lower()]
    return f" (did you mean {close[0]!r}?)" if close else ""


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
    try:
        text = path.read_text()
    except OSError as err:
        raise DataError(f"{source}: cannot read data file ({err.strerror})") from None
    meta: dict[str, str] = {}
    header = None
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
    units = meta.get("units")
    if units is None:
        raise DataError(
            f"{source}: missing the units line: start the file with '# units: si' or "
            "'# units: nondimensional'"
        )
    units = units.lower()
    if units not in UNITS:
        raise DataError(
            f"{source}: units {units!r} unknown; use one of {UNITS}{_suggest(units, UNITS)}"
        )
    if header is None:
        raise DataError(f"{source}: no header row (column names) after the comment lines")
    time_cols, frf_cols = TIME_COLUMNS[units], FRF_COLUMNS[units]
    allowed = time_cols + frf_cols
    for name in header:
        if name not in allowed:
            other = "nondimensional" if units == "si" else "si"
            hint = _suggest(name, allowed)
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
    cols = {name: values[:, k] for k, name in enumerate(header)}
    names = list(need) + ([time_cols[2]] if time_cols[2] in cols and not is_frf else [])
    _check_columns(source, names, [cols[c] for c in names], time_like=True, lines=lines)
    if units == "si" and actuator is None:
        raise DataError(
            f"{source}: '# units: si' data need an actuator (geometry, E, Ω) to convert to the "
            "nondimensional variables; pass actuator= or give the scene an [actuator] table"
        )
    if is_frf:
        x, mag, ph = (cols[c] for c in frf_cols)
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


def write_data(path, data, actuator=None, units="nondimensional", comments=()):
    """Write data in the layout :func:`read_data` reads (SI needs the actuator)."""
    if units not in UNITS:
        raise ValueError(f"units must be one of {UNITS}, got {units!r}")
    lines = [f"# units: {units}", *(f"# {c}" for c in comments)]
    if units == "si":
        if actuator is None:
            raise ValueError("units='si' needs the actuator")
        omega, E, h = (float(v) for v in (actuator.omega, actuator.E, actuator.h))
    if isinstance(data, FrequencyData):
        x, mag = data.nu, data.magnitude
        if units == "si":
            x, mag = x * omega / (2 * np.pi), mag * h / E
        lines.append(",".join(FRF_COLUMNS[units]))
        cols = [x, mag, data.phase]
    else:
        T, D, P = data.T, data.D, data.P_in
        if units == "si":
            T, D = T / omega, D * h
            P = None if P is None else P * E
        names = TIME_COLUMNS[units][: 2 if P is None else 3]
        lines.append(",".join(names))
        cols = [T, D] + ([] if P is None else [P])
    lines += [",".join(f"{v:.10g}" for v in row) for row in zip(*cols)]
    _atomic_write(Path(path), "\n".join(lines) + "\n")


def _atomic_write(path: Path, text: str | bytes):
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(text.encode() if isinstance(text, str) else text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


# ---------------------------------------------------------------------------------------------
# the problem


def _forward(kind, u):
    if kind == "log":
        return jnp.exp(u)
    if kind == "logit":
        return jax.nn.sigmoid(u)
    return u


def _inverse(kind, name, value):
    value = float(value)
    if kind == "log":
        if not value > 0:
            raise ValueError(f"initial {name} must be > 0, got {value!r}")
        return math.log(value)
    if kind == "logit":
        if not 0 < value < 1:
            raise ValueError(f"initial {name} must be in (0, 1), got {value!r}")
        return math.log(value / (1 - value))
    return value


def _derivative(kind, theta):
    """dθ/du at θ."""
    if kind == "log":
        return theta
    if kind == "logit":
        return theta * (1 - theta)
    return 1.0


class _Problem(eqx.Module):
    model: Model
    inlet: Inlet | None
    x: jax.Array  # T or ν
    y: jax.Array  # D (real) or H (complex)
    X: jax.Array
    grid: jax.Array | None
    keep: jax.Array | None
    names: tuple[str, ...] = eqx.field(static=True)
    kind: str = eqx.field(static=True)  # "closed", "lti", "frf"

    def theta(self, u):
        return {n: _forward(PARAMETERS[n], u[i]) for i, n in enumerate(self.names)}

    def build(self, theta):
        model = self.model
        for name in ("tau", "zeta", "gain"):
            if name in theta:
                model = eqx.tree_at(lambda m, n=name: getattr(m, n), model, theta[name])
        inlet = self.inlet
        if "delta" in theta:
            inlet = eqx.tree_at(lambda i: i.delta, inlet, theta["delta"])
        return model, inlet

    def predict(self, theta):
        model, inlet = self.build(theta)
        if self.kind == "frf":
            return _frf(model, self.x, self.X, "modal").tip
        if self.kind == "lti":
            return _lti(model, inlet, self.grid, self.keep, self.x, self.X).tip
        T = self.x - theta["t0"] if "t0" in theta else self.x
        return _closed(model, inlet, jnp.maximum(T, 0.0), self.X).tip

    def residuals(self, u, args=None):
        pred = self.predict(self.theta(u))
        if self.kind == "frf":
            r = jnp.log(pred / self.y)
            return jnp.concatenate([jnp.real(r), jnp.imag(r)])
        return pred - self.y


@eqx.filter_jit
def _solve(problem, u0, rtol, atol, max_steps):
    import optimistix as optx

    solver = optx.LevenbergMarquardt(rtol=rtol, atol=atol)
    sol = optx.least_squares(problem.residuals, solver, u0, max_steps=max_steps, throw=False)
    r = problem.residuals(sol.value)
    J = jax.jacfwd(problem.residuals)(sol.value)
    return sol.value, r, J, sol.stats["num_steps"], sol.result == optx.RESULTS.successful


# ---------------------------------------------------------------------------------------------
# results


@dataclasses.dataclass
class FitResult:
    """Outcome of :func:`fit`.

    Attributes:
        names: fitted parameter names, in order.
        estimates: ``{name: value}`` (physical space).
        stderr: ``{name: standard error}`` (delta method, physical space).
        covariance: physical covariance, ``(p, p)``.
        correlation: correlation matrix, ``(p, p)``.
        sigma: residual standard deviation ``sqrt(RSS/(n − p))``.
        rss, n, dof: residual sum of squares, residual count, ``n − p``.
        converged, steps, seconds: solver status, Levenberg–Marquardt steps, wall time
            (including compilation on a first call).
        model, inlet: the fitted model and inlet.
        data: the data fitted; fitted: the model at the data points (real D, or complex H);
            residuals: the residual vector.
        physical: implied physical parameters ``{name: {"value", "stderr", "unit", "note"}}``
            (needs ``actuator``).
        initial: the starting values.
    """

    names: tuple[str, ...]
    estimates: dict[str, float]
    stderr: dict[str, float]
    covariance: np.ndarray
    correlation: np.ndarray
    sigma: float
    rss: float
    n: int
    dof: int
    converged: bool
    steps: int
    seconds: float
    model: Model
    inlet: Inlet | None
    data: Any
    fitted: np.ndarray
    residuals: np.ndarray
    physical: dict[str, dict[str, Any]]
    initial: dict[str, float]

    def summary(self) -> dict[str, Any]:
        """A JSON-ready dictionary of the fit."""
        kind = "frequency_response" if isinstance(self.data, FrequencyData) else "time_series"
        return {
            "data": {
                "source": self.data.source,
                "kind": kind,
                "units": self.data.units,
                "points": int(self.data.n),
            },
            "parameters": list(self.names),
            "space": {n: PARAMETERS[n] for n in self.names},
            "initial": self.initial,
            "estimates": self.estimates,
            "stderr": self.stderr,
            "relative_stderr": {
                n: (self.stderr[n] / abs(v) if v != 0 else None) for n, v in self.estimates.items()
            },
            "correlation": np.asarray(self.correlation).tolist(),
            "sigma": self.sigma,
            "rss": self.rss,
            "residuals": self.n,
            "dof": self.dof,
            "converged": self.converged,
            "solver": {
                "name": "optimistix.LevenbergMarquardt",
                "steps": self.steps,
                "seconds": self.seconds,
            },
            "physical": self.physical,
            "model": {
                "tau": float(self.model.tau),
                "zeta": float(self.model.zeta),
                "gain": float(self.model.gain),
                "n_modes": self.model.n_modes,
                "n_pressure_modes": self.model.n_pressure_modes,
            },
        }

    def write(self, out_dir) -> dict[str, str]:
        """Write ``summary.json``, ``fit.png`` (fitted vs measured) and ``residuals.png``.

        Every file is written atomically (temporary file, then ``os.replace``).

        Returns:
            ``{"summary": path, "fit": path, "residuals": path}``.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {
            "summary": out / "summary.json",
            "fit": out / "fit.png",
            "residuals": out / "residuals.png",
        }
        fig_fit, fig_res = self.figures()
        for key, fig in (("fit", fig_fit), ("residuals", fig_res)):
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png", dpi=110)
            _atomic_write(paths[key], buffer.getvalue())
            import matplotlib.pyplot as plt

            plt.close(fig)
        _atomic_write(paths["summary"], json.dumps(self.summary(), indent=2) + "\n")
        return {k: str(v) for k, v in paths.items()}

    def figures(self):
        """``(fit_figure, residual_figure)`` (matplotlib, Agg-safe)."""
        import matplotlib

        if matplotlib.get_backend().lower() not in (
            "agg",
            "module://matplotlib_inline.backend_inline",
        ):
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        label = ", ".join(
            f"{n} = {self.estimates[n]:.4g} ± {self.stderr[n]:.2g}" for n in self.names
        )
        if isinstance(self.data, FrequencyData):
            nu, H, Hm = self.data.nu, self.data.response, self.fitted
            fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.6))
            a1.loglog(nu, np.abs(H), "o", ms=3, label="measured")
            a1.loglog(nu, np.abs(Hm), "-", label="fit")
            a1.set_ylabel("|D/P̄|")
            a1.legend()
            a1.set_title(label, fontsize=8)
            a2.semilogx(nu, np.unwrap(np.angle(H)), "o", ms=3)
            a2.semilogx(nu, np.unwrap(np.angle(Hm)), "-")
            a2.set_ylabel("phase (rad)")
            a2.set_xlabel("ν = ω/Ω")
            n = nu.size
            fig2, (b1, b2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 4.8))
            b1.semilogx(nu, self.residuals[:n], ".")
            b1.set_ylabel("log-magnitude residual")
            b2.semilogx(nu, self.residuals[n:], ".")
            b2.set_ylabel("phase residual (rad)")
            b2.set_xlabel("ν = ω/Ω")
            for b in (b1, b2):
                b.axhline(0.0, color="k", lw=0.5)
        else:
            T = self.data.T
            fig, a1 = plt.subplots(figsize=(6.4, 4.0))
            a1.plot(T, self.data.D, ".", ms=2, label="measured")
            a1.plot(T, self.fitted, "-", lw=1.2, label="fit")
            a1.set_xlabel("T = Ωt")
            a1.set_ylabel("D = d/h")
            a1.legend()
            a1.set_title(label, fontsize=8)
            fig2, b1 = plt.subplots(figsize=(6.4, 3.0))
            b1.plot(T, self.residuals, ".", ms=2)
            b1.axhline(0.0, color="k", lw=0.5)
            b1.set_xlabel("T = Ωt")
            b1.set_ylabel("residual D")
            b1.set_title(f"σ = {self.sigma:.3g}", fontsize=8)
        fig.tight_layout()
        fig2.tight_layout()
        return fig, fig2


def implied_physical(estimates, stderr, actuator, fluid=None) -> dict[str, dict[str, Any]]:
    """Physical parameters implied by fitted K, τ, ζ (and T₀, δ) for an actuator.

    * ``lam``: λ from ``K = λφ*L²/h`` → ``λ = K h/(φ* L²)``;
    * ``A_P`` given the fluid's μ, or ``mu`` given the actuator's ``A_P``, from
      ``τ = Ω μ A_P/(Q₁ E ε²)``;
    * ``damping_c``: ``c = 2ΩρA ζ`` (N·s/m²); ``t0_s``, ``delta_s``: ``T/Ω`` (s).

    Each is linear in one fitted parameter, so its standard error scales the same way.
    """
    if actuator is None:
        return {}
    from ._params import fluid as as_fluid

    omega = float(actuator.omega)
    out: dict[str, dict[str, Any]] = {}

    def put(name, factor, source, unit, note):
        if source in estimates:
            out[name] = {
                "value": factor * estimates[source],
                "stderr": abs(factor) * stderr[source],
                "unit": unit,
                "note": note,
            }

    put(
        "lam",
        float(actuator.h / (actuator.phi_star * actuator.L**2)),
        "gain",
        "1",
        "λ = K h/(φ* L²)",
    )
    put("damping_c", float(2 * omega * actuator.mass_per_length), "zeta", "N·s/m²", "c = 2ΩρA ζ")
    put("t0_s", 1.0 / omega, "t0", "s", "t₀ = T₀/Ω")
    put("delta_s", 1.0 / omega, "delta", "s", "δ_s = δ/Ω")
    if fluid is not None and "tau" in estimates:
        f = as_fluid(fluid)
        tau_ref = float(actuator.tau(f))
        put(
            "A_P",
            float(actuator.A_P) / tau_ref,
            "tau",
            "1",
            f"A_P = τ Q₁ E ε²/(Ω μ), μ = {float(f.viscosity):.4g} Pa·s ({f.name})",
        )
        put(
            "mu",
            float(f.viscosity) / tau_ref,
            "tau",
            "Pa·s",
            f"μ = τ Q₁ E ε²/(Ω A_P), A_P = {float(actuator.A_P):.4g}",
        )
        put("flow_time_s", 1.0 / omega, "tau", "s", "t_f* = τ/Ω")
    return out


# ---------------------------------------------------------------------------------------------
# fit


def fit(
    data,
    model: Model,
    inlet: Inlet | None = None,
    params=("zeta", "gain", "tau"),
    *,
    initial: dict[str, float] | None = None,
    actuator=None,
    fluid=None,
    max_step: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    max_steps: int = 200,
) -> FitResult:
    """Least-squares calibration of ζ, K, τ (and T₀, δ) to a measured tip response.

    Parameters are fitted in unconstrained coordinates that preserve their ranges: ``log τ``,
    ``log K``, ``log δ``, ``logit ζ`` (ζ ∈ (0, 1)), and ``T₀`` as is. The solver is optimistix's
    Levenberg–Marquardt with the exact forward-mode Jacobian. Standard errors come from the
    Gauss–Newton covariance ``σ²(JᵀJ)⁻¹``, ``σ² = RSS/(n − p)``, mapped to the physical
    parameters by the delta method; see the module docstring for the residuals.

    Args:
        data: :class:`TimeSeries` (time response at ``data.X``) or :class:`FrequencyData`
            (stepped-sine ``D/P̄``), e.g. from :func:`read_data`.
        model: the starting model (layout, ``length_ratio``, mode counts are kept; τ, ζ, K are
            the initial guesses unless ``initial`` says otherwise).
        inlet: for time series, the inlet: ``Step``, ``SmoothedStep``, ``Release``,
            :class:`SmoothedRelease` (closed form), or ``None`` when the data carry a
            ``P_in`` column (then ``Samples(T, P_in)``, exact first-order hold). Unused for FRF
            data.
        params: names from ``("zeta", "gain", "tau", "delta", "t0")``. ``delta`` needs a
            ``SmoothedStep`` or ``SmoothedRelease`` inlet; ``t0`` a closed-form inlet.
        initial: starting values overriding the model's / inlet's (``t0`` defaults to 0).
        actuator: to report the implied physical parameters (λ, A_P or μ, c, seconds).
        fluid: the fluid of ``actuator`` for those physical parameters.
        max_step: ``lti`` only: the largest hold interval (default: the data's own times).
        rtol: Levenberg–Marquardt relative tolerance.
        atol: Levenberg–Marquardt absolute tolerance.
        max_steps: Levenberg–Marquardt step limit.

    Returns:
        A :class:`FitResult` (``.write(out_dir)`` for ``summary.json`` and figures).

    Raises:
        DataError: too few points (fewer than parameters + 2).
        ValueError: unknown parameter names (with the nearest valid name), a parameter the
            inlet does not have, initial values outside their range.
    """
    if not isinstance(model, Model):
        raise TypeError(f"model must be an efn_jax.Model, got {type(model).__name__}")
    names = tuple(params)
    if not names:
        raise ValueError("params is empty: name at least one of " + str(tuple(PARAMETERS)))
    for name in names:
        if name not in PARAMETERS:
            raise ValueError(
                f"unknown fit parameter {name!r}{_suggest(name, PARAMETERS)}; valid: "
                f"{tuple(PARAMETERS)}"
            )
    if len(set(names)) != len(names):
        raise ValueError(f"params lists a parameter twice: {names}")
    initial = dict(initial or {})
    for key in initial:
        if key not in names:
            raise ValueError(f"initial value for {key!r}, which is not fitted (params={names})")
    dtype = jnp.result_type(float)
    X = jnp.asarray([float(data.X)], dtype)
    grid = keep = None
    if isinstance(data, FrequencyData):
        kind = "frf"
        bad = [n for n in names if n in ("delta", "t0")]
        if bad:
            raise ValueError(f"{bad[0]!r} cannot be fitted to frequency-response data")
        inlet = None
        x = jnp.asarray(data.nu, dtype)
        y = jnp.asarray(data.response)
        n_res = 2 * data.n
    elif isinstance(data, TimeSeries):
        if inlet is None:
            if data.P_in is None:
                raise ValueError(
                    f"{data.source}: no inlet given and the data have no P_in column: pass "
                    "inlet=Step(...)/SmoothedStep(...)/Release(...)/SmoothedRelease(...)"
                )
            inlet = Samples(data.T, data.P_in)
        if not isinstance(inlet, Inlet):
            raise TypeError(f"inlet must be an efn_jax inlet, got {inlet!r}")
        if inlet.exponential_terms() is not None:
            kind = "closed"
        else:
            kind = "lti"
            if "t0" in names:
                raise ValueError(
                    "'t0' needs a closed-form inlet (Step, SmoothedStep, Release, "
                    f"SmoothedRelease); {type(inlet).__name__} is given on the data's own clock"
                )
            g, k = _hold_grid(inlet, data.T, max_step)
            grid, keep = jnp.asarray(g, dtype), jnp.asarray(k)
        if "delta" in names and not isinstance(inlet, SmoothedStep | SmoothedRelease):
            raise ValueError(
                f"'delta' needs a SmoothedStep or SmoothedRelease inlet, got {type(inlet).__name__}"
            )
        x = jnp.asarray(data.T, dtype)
        y = jnp.asarray(data.D, dtype)
        n_res = data.n
    else:
        raise TypeError(f"data must be TimeSeries or FrequencyData, got {type(data).__name__}")
    p = len(names)
    if data.n < p + 2:
        raise DataError(
            f"{data.source}: {data.n} data points are too few to fit {p} parameters {names} "
            f"(need at least {p + 2})"
        )
    start = {
        "tau": float(model.tau),
        "zeta": float(model.zeta),
        "gain": float(model.gain),
        "t0": 0.0,
        "delta": float(getattr(inlet, "delta", 0.1)),
    }
    start.update({k: float(v) for k, v in initial.items()})
    u0 = jnp.asarray([_inverse(PARAMETERS[n], n, start[n]) for n in names], dtype)
    problem = _Problem(model, inlet, x, y, X, grid, keep, names, kind)
    tic = time.perf_counter()
    u, r, J, steps, ok = _solve(problem, u0, rtol, atol, max_steps)
    r = np.asarray(r)
    J = np.asarray(J)
    seconds = time.perf_counter() - tic
    theta = {n: float(v) for n, v in problem.theta(u).items()}
    rss = float(r @ r)
    dof = n_res - p
    sigma2 = rss / dof
    cov_u = sigma2 * np.linalg.pinv(J.T @ J)
    G = np.array([_derivative(PARAMETERS[n], theta[n]) for n in names])
    cov = G[:, None] * cov_u * G[None, :]
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    scale = np.where(se > 0, se, 1.0)
    corr = cov / (scale[:, None] * scale[None, :])
    fitted_model, fitted_inlet = problem.build({n: jnp.asarray(v, dtype) for n, v in theta.items()})
    fitted = np.asarray(problem.predict(problem.theta(u)))
    stderr = {n: float(s) for n, s in zip(names, se)}
    return FitResult(
        names=names,
        estimates=theta,
        stderr=stderr,
        covariance=cov,
        correlation=corr,
        sigma=math.sqrt(sigma2),
        rss=rss,
        n=n_res,
        dof=dof,
        converged=bool(ok),
        steps=int(steps),
        seconds=seconds,
        model=fitted_model,
        inlet=fitted_inlet,
        data=data,
        fitted=fitted,
        residuals=r,
        physical=implied_physical(theta, stderr, actuator, fluid),
        initial={n: start[n] for n in names},
    )


# ---------------------------------------------------------------------------------------------
# scenes: the [fit] table and `efn-jax fit SCENE --data FILE.csv`

#: The ``[fit]`` table of a scene: key → (type, default, description).
FIT_TABLE: dict[str, tuple[str, Any, str]] = {
    "params": ("strings", ["zeta", "gain", "tau"], "parameters to fit (zeta gain tau delta t0)"),
    "initial": ("table", {}, "starting values {name = value} (default: the scene's model)"),
    "data": ("path", None, "measured CSV (relative to the scene; --data overrides)"),
    "release": ("choice", "sharp", "release inlet: 'sharp' (paper) or 'smoothed' (P̄e^{−T/δ})"),
    "delta": ("positive", None, "initial δ of a smoothed_step or smoothed release"),
    "X": ("unit", 1.0, "the measured point X = x/L"),
    "n_modes": ("integer", 10, "beam modes N of the fitted model"),
    "n_pressure_modes": ("integer", 64, "pressure modes M of the fitted model"),
    "max_steps": ("integer", 200, "Levenberg–Marquardt step limit"),
    "rtol": ("positive", 1e-8, "Levenberg–Marquardt relative tolerance"),
    "atol": ("positive", 1e-12, "Levenberg–Marquardt absolute tolerance"),
    "max_step": ("positive", None, "lti (sampled inlet): largest hold interval in T"),
}


def parse_fit_table(table, source: str, base: Path | None = None) -> dict[str, Any]:
    """Check a scene's ``[fit]`` table; return it with defaults filled in.

    Raises:
        SceneError: one line per problem, naming the file and the key, with the nearest valid
            key or value.
    """
    from ._scene import SceneError

    problems: list[str] = []

    def err(key, message):
        problems.append(f"{source}: [fit] {key}: {message}")

    if not isinstance(table, dict):
        raise SceneError(f"{source}: [fit]: expected a table, got {table!r}")
    out: dict[str, Any] = {}
    for key, value in table.items():
        if key not in FIT_TABLE:
            err(key, f"unknown key{_suggest(key, FIT_TABLE)}; valid keys: {', '.join(FIT_TABLE)}")
            continue
        kind = FIT_TABLE[key][0]
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if kind == "strings":
            if isinstance(value, str):
                value = [value]
            if not (isinstance(value, list) and value and all(isinstance(v, str) for v in value)):
                err(key, f"expected a list of names, got {value!r}")
                continue
            for v in value:
                if v not in PARAMETERS:
                    err(
                        key,
                        f"unknown parameter {v!r}{_suggest(v, PARAMETERS)}; valid: "
                        f"{', '.join(PARAMETERS)}",
                    )
            if len(set(value)) != len(value):
                err(key, f"lists a parameter twice: {value}")
        elif kind == "table":
            if not isinstance(value, dict):
                err(key, f"expected a table {{name = value}}, got {value!r}")
                continue
            for k, v in value.items():
                if k not in PARAMETERS:
                    err(f"initial.{k}", f"unknown parameter{_suggest(k, PARAMETERS)}")
                elif isinstance(v, bool) or not isinstance(v, int | float):
                    err(f"initial.{k}", f"expected a number, got {v!r}")
        elif kind == "path":
            if not isinstance(value, str):
                err(key, f"expected a file name, got {value!r}")
                continue
            path = Path(value)
            if not path.is_absolute() and base is not None:
                path = base / path
            value = str(path)
        elif kind == "choice":
            if value not in ("sharp", "smoothed"):
                err(
                    key,
                    f"unknown value {value!r}{_suggest(str(value), ('sharp', 'smoothed'))};"
                    " valid: 'sharp', 'smoothed'",
                )
        elif kind == "integer":
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                err(key, f"expected an integer >= 1, got {value!r}")
        elif kind == "positive":
            if not number or not (math.isfinite(value) and value > 0):
                err(key, f"expected a finite number > 0, got {value!r}")
        elif kind == "unit" and (not number or not 0 <= value <= 1):
            err(key, f"expected a number in [0, 1], got {value!r}")
        out[key] = value
    if not problems and "initial" in out:
        params = out.get("params", FIT_TABLE["params"][1])
        for k in out["initial"]:
            if k not in params:
                err(f"initial.{k}", f"{k!r} is not fitted (params = {params})")
    if problems:
        raise SceneError(problems)
    for key, (_, default, _) in FIT_TABLE.items():
        if key not in out and default is not None:
            out[key] = default
    return out


def run_fit_scene(path, data_path=None, out_dir=None, overrides=()) -> dict[str, Any]:
    """``efn-jax fit SCENE --data FILE.csv [--out DIR]``: fit a scene's model to data.

    The scene's ``[actuator]``/``[fluid]`` or ``[model]``, ``[layout]`` and ``[inlet]`` tables
    (read by :mod:`efn_jax._scene`) give the starting model, the geometry for SI data and the
    implied physical parameters, and the inlet of a time series; ``[fit]`` (:data:`FIT_TABLE`)
    says what to fit. ``[output]`` and ``[solver]`` are accepted and ignored (the fitted
    model's N and M are ``[fit] n_modes`` and ``n_pressure_modes``).

    Args:
        path: the scene file.
        data_path: the measured CSV (default ``[fit] data``).
        out_dir: where ``summary.json``, ``fit.png``, ``residuals.png`` go (default
            ``efn_out/<scene name>_fit``).
        overrides: ``--set KEY=VALUE`` strings (``fit.params=["zeta","gain"]`` works too).

    Returns:
        ``{"summary": dict, "files": {name: path}, "result": FitResult, "out": path}``.

    Raises:
        SceneError: bad scene or ``[fit]`` table, bad or missing data file (one line each,
            naming the file and the key, row or column).
    """
    import dataclasses as dc

    from ._scene import SceneError, build, read_scene, validate

    data, source, base = read_scene(path, overrides)
    spec = parse_fit_table(data.pop("fit", {}), source, base)
    tables = validate(data, source, base)
    plan = build(tables, source, name=tables.get("scene", {}).get("name") or Path(source).stem)
    model = dc.replace(
        plan.model, n_modes=spec["n_modes"], n_pressure_modes=spec["n_pressure_modes"]
    )
    inlet = plan.inlet
    params = tuple(spec["params"])
    if spec["release"] == "smoothed":
        if not isinstance(inlet, Release):
            raise SceneError(
                f"{source}: [fit] release: 'smoothed' needs [inlet] kind = "
                f"'release', not {type(inlet).__name__}"
            )
        inlet = SmoothedRelease(inlet.amplitude, spec.get("delta", 0.1))
    elif "delta" in spec:
        if not isinstance(inlet, SmoothedStep):
            raise SceneError(
                f"{source}: [fit] delta: needs [inlet] kind = 'smoothed_step' or "
                "[fit] release = 'smoothed'"
            )
        inlet = SmoothedStep(inlet.amplitude, spec["delta"])
    if data_path is None:
        data_path = spec.get("data")
    if data_path is None:
        raise SceneError(
            f'{source}: [fit] data: no data file: give --data FILE.csv or [fit] data = "FILE.csv"'
        )
    if not Path(data_path).is_file():
        raise SceneError(f"{source}: data file not found: {data_path}")
    try:
        measured = read_data(data_path, actuator=plan.actuator, X=spec["X"])
        if isinstance(measured, TimeSeries) and measured.P_in is not None:
            inlet = None  # the file's own inlet samples
        result = fit(
            measured,
            model,
            inlet,
            params,
            initial=spec["initial"],
            actuator=plan.actuator,
            fluid=plan.fluid,
            max_step=spec.get("max_step"),
            rtol=spec["rtol"],
            atol=spec["atol"],
            max_steps=spec["max_steps"],
        )
    except DataError as error:
        raise SceneError(str(error).splitlines()[0]) from None
    except ValueError as error:
        raise SceneError(f"{source}: [fit]: {str(error).splitlines()[0]}") from None
    out = Path(out_dir) if out_dir is not None else Path("efn_out") / f"{plan.name}_fit"
    files = result.write(out)
    summary = result.summary()
    summary["scene"] = {"source": source, "name": plan.name}
    _atomic_write(Path(files["summary"]), json.dumps(summary, indent=2) + "\n")
    return {"summary": summary, "files": files, "result": result, "out": str(out)}
