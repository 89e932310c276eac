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

Data files: see :func:`efn_jax.read_data` and ``docs/fit.md``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._inlets import Inlet, Samples, SmoothedRelease, SmoothedStep
from .._core._model import Model, describe_beam
from .._core._validate import suggest
from .._solvers._frf import _frf
from .._solvers._response import _closed, _hold_grid, _lti
from ._data import DataError as DataError
from ._data import FrequencyData as FrequencyData
from ._data import TimeSeries as TimeSeries
from ._data import read_data as read_data
from ._data import write_data as write_data

__all__ = [
    "PARAMETERS",
    "FitResult",
    "diagnose",
    "fit",
]

#: Fittable parameters and their unconstrained coordinates.
PARAMETERS = {"zeta": "logit", "gain": "log", "tau": "log", "delta": "log", "t0": "identity"}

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
        changes = {n: theta[n] for n in ("tau", "zeta", "gain") if n in theta}
        model = self.model.replace(**changes) if changes else self.model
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

    @property
    def kind(self) -> str:
        """``"frequency_response"`` (stepped-sine data) or ``"time_series"``."""
        return "frequency_response" if isinstance(self.data, FrequencyData) else "time_series"

    def summary(self) -> dict[str, Any]:
        """A JSON-ready dictionary of the fit."""
        kind = self.kind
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
                **describe_beam(self.model),
            },
        }

    def figures(self):
        """``(fit_figure, residual_figure)`` (matplotlib, Agg-safe; drawn by
        :func:`efn_jax.fit_figures`)."""
        from .._io._fit_files import fit_figures

        return fit_figures(self)


#: A parameter this close to the edge of its range is "on a bound" (:func:`diagnose`).
BOUNDS = {"zeta": (1e-4, 0.999), "gain": (1e-9, 1e9), "tau": (1e-9, 1e9), "delta": (1e-9, 1e9)}


def noise_level(D) -> float:
    """Robust noise estimate of a sampled signal from its second differences.

    For white noise of deviation σ on a smooth signal, ``Δ²D_i = D_{i+1} − 2D_i + D_{i−1}`` has
    deviation ``√6 σ`` (the smooth part contributes ``h² D''``, negligible on a fine grid);
    the median absolute deviation makes the estimate insensitive to a few kinks (1.4826 MAD
    is σ for a normal distribution).
    """
    D = np.asarray(D, float)
    if D.size < 5:
        return 0.0
    d2 = D[2:] - 2.0 * D[1:-1] + D[:-2]
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def diagnose(result: FitResult, actuator=None) -> list[str]:
    """Warnings about a fit that converged to something the data do not support.

    * a parameter on the bound of its range (:data:`BOUNDS`): the data cannot fix it, or the
      model cannot produce the data;
    * a time-series residual σ more than 10× the noise level of the data
      (:func:`noise_level`) and above 0.1 % of the signal: the model does not describe them;
    * data that are zero everywhere, or (with an ``actuator``) deflections larger than the
      beam length, which no small-deflection beam makes: units mislabelled (millimetres in a
      ``# units: si`` file)?
    * the solver did not converge.

    Returns:
        One line per warning (empty when the fit looks sound).
    """
    warnings = []
    if not result.converged:
        warnings.append(f"the solver stopped after {result.steps} steps without converging")
    for name, value in result.estimates.items():
        if name in BOUNDS:
            lo, hi = BOUNDS[name]
            if not lo < value < hi:
                warnings.append(
                    f"{name} = {value:.6g} ± {result.stderr[name]:.2g} sits on the bound of its "
                    f"range ({lo:g}, {hi:g}): the data do not determine it, or the model cannot "
                    "produce them"
                )
    return warnings + data_warnings(result.data, actuator, result.sigma)


def data_warnings(data, actuator=None, sigma=None) -> list[str]:
    """The warnings of :func:`diagnose` that concern the data alone (checked before fitting).

    ``sigma``: the fit's residual σ, for the residual-versus-noise check (``None``: skipped).
    """
    warnings = []
    if isinstance(data, TimeSeries):
        scale = float(np.max(np.abs(data.D)))
        if scale == 0.0:
            warnings.append("the measured deflection is zero everywhere: there is nothing to fit")
        else:
            noise = noise_level(data.D)
            if sigma is not None and sigma > 10.0 * noise and sigma > 1e-3 * scale:
                warnings.append(
                    f"the residual σ = {sigma:.3g} is {sigma / max(noise, 1e-300):.3g}"
                    f"× the noise level of the data ({noise:.3g}): the model does not describe "
                    "the data"
                )
            if actuator is not None:
                h, L = float(actuator.h), float(actuator.L)
                if scale * h > L:
                    warnings.append(
                        f"the measured deflection reaches {scale * h:.3g} m, {scale * h / L:.3g}× "
                        f"the beam length L = {L:g} m: implausible for '# units: {data.units}' "
                        "(millimetres labelled as metres?)"
                    )
    elif float(np.max(np.abs(data.magnitude))) == 0.0:
        warnings.append("the measured magnitude is zero everywhere: there is nothing to fit")
    return warnings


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
    from .._core._params import fluid as as_fluid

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


def _check_fit_call(data, model, params, initial, rtol, atol, max_steps):
    """``(names, initial)`` of a :func:`fit` call, checked before anything is traced."""
    if not isinstance(model, Model):
        raise TypeError(f"model must be an efn_jax.Model, got {type(model).__name__}")
    if not isinstance(data, TimeSeries | FrequencyData):
        raise TypeError(
            "fit: data must be a TimeSeries or FrequencyData (e.g. from efn_jax.read_data), got "
            f"{type(data).__name__}"
        )
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise ValueError(f"fit: max_steps must be an integer >= 1, got {max_steps!r}")
    for name, value in (("rtol", rtol), ("atol", atol)):
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (math.isfinite(value) and value > 0)
        ):
            raise ValueError(f"fit: {name} must be finite and > 0, got {value!r}")
    names = tuple(params)
    if not names:
        raise ValueError("params is empty: name at least one of " + str(tuple(PARAMETERS)))
    for name in names:
        if name not in PARAMETERS:
            raise ValueError(
                f"unknown fit parameter {name!r}{suggest(name, PARAMETERS, cutoff=0.5)}; valid: "
                f"{tuple(PARAMETERS)}"
            )
    if len(set(names)) != len(names):
        raise ValueError(f"params lists a parameter twice: {names}")
    initial = dict(initial or {})
    for key in initial:
        if key not in names:
            raise ValueError(f"initial value for {key!r}, which is not fitted (params={names})")
    return names, initial


def _time_series_inlet(data, inlet, names, max_step, dtype):
    """``(inlet, kind, grid, keep)`` of a time-series fit: the data's own samples when no
    inlet is given; a closed form, or the exact hold on the data's grid."""
    if inlet is None:
        if data.P_in is None:
            raise ValueError(
                f"{data.source}: no inlet given and the data have no P_in column: pass "
                "inlet=Step(...)/SmoothedStep(...)/Release(...)/SmoothedRelease(...)"
            )
        inlet = Samples(jnp.asarray(data.T), jnp.asarray(data.P_in))
    if not isinstance(inlet, Inlet):
        raise TypeError(f"inlet must be an efn_jax inlet, got {inlet!r}")
    grid = keep = None
    if inlet.is_exponential:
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
    return inlet, kind, grid, keep


def _problem(data, model, inlet, names, max_step):
    """The least-squares problem of the data and its residual count."""
    dtype = jnp.result_type(float)
    X = jnp.asarray([float(data.X)], dtype)
    if isinstance(data, FrequencyData):
        bad = [n for n in names if n in ("delta", "t0")]
        if bad:
            raise ValueError(f"{bad[0]!r} cannot be fitted to frequency-response data")
        x, y = jnp.asarray(data.nu, dtype), jnp.asarray(data.response)
        return _Problem(model, None, x, y, X, None, None, names, "frf"), 2 * data.n
    inlet, kind, grid, keep = _time_series_inlet(data, inlet, names, max_step, dtype)
    x, y = jnp.asarray(data.T, dtype), jnp.asarray(data.D, dtype)
    return _Problem(model, inlet, x, y, X, grid, keep, names, kind), data.n


def _uncertainties(names, theta, r, J, n_res):
    """Gauss–Newton ``σ²``, covariance, standard errors and correlation (module docstring)."""
    p = len(names)
    rss = float(r @ r)
    dof = n_res - p
    sigma2 = rss / dof
    cov_u = sigma2 * np.linalg.pinv(J.T @ J)
    G = np.array([_derivative(PARAMETERS[n], theta[n]) for n in names])
    cov = G[:, None] * cov_u * G[None, :]
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    scale = np.where(se > 0, se, 1.0)
    corr = cov / (scale[:, None] * scale[None, :])
    return rss, dof, sigma2, cov, se, corr


def _start_values(model, inlet, initial) -> dict[str, float]:
    """Every parameter's starting value: the model's and inlet's own, unless ``initial`` says."""
    start = {
        "tau": float(model.tau),
        "zeta": float(model.zeta),
        "gain": float(model.gain),
        "t0": 0.0,
        "delta": float(getattr(inlet, "delta", 0.1)),
    }
    start.update({k: float(v) for k, v in initial.items()})
    return start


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
        rtol: Levenberg–Marquardt's relative tolerance.
        atol: Levenberg–Marquardt's absolute tolerance.
        max_steps: Levenberg–Marquardt's step limit.

    Returns:
        A :class:`FitResult` (:func:`efn_jax.write_fit` writes its files).

    Raises:
        DataError: too few points (fewer than parameters + 2).
        ValueError: unknown parameter names (with the nearest valid name), a parameter the
            inlet does not have, initial values outside their range.
    """
    names, initial = _check_fit_call(data, model, params, initial, rtol, atol, max_steps)
    problem, n_res = _problem(data, model, inlet, names, max_step)
    inlet, dtype, p = problem.inlet, jnp.result_type(float), len(names)
    if data.n < p + 2:
        raise DataError(
            f"{data.source}: {data.n} data points are too few to fit {p} parameters {names} "
            f"(need at least {p + 2})"
        )
    start = _start_values(model, inlet, initial)
    u0 = jnp.asarray([_inverse(PARAMETERS[n], n, start[n]) for n in names], dtype)
    tic = time.perf_counter()
    u, r, J, steps, ok = _solve(problem, u0, rtol, atol, max_steps)
    r, J, seconds = np.asarray(r), np.asarray(J), time.perf_counter() - tic
    theta = {n: float(v) for n, v in problem.theta(u).items()}
    bad = [n for n, v in theta.items() if not math.isfinite(v)]
    if bad:  # no model has them: the fitted one could not be built
        raise ValueError(
            f"fit: the estimates of {', '.join(bad)} are not finite (the data cannot be fitted "
            "by this model from these initial values)"
        )
    rss, dof, sigma2, cov, se, corr = _uncertainties(names, theta, r, J, n_res)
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
