"""Second paths for a design's numbers, in time: each number again from an lti response.

A design's leakage, stroke and FRF amplitudes come from closed forms; these recompute them
from time responses (:func:`efn_jax.response`, ``method="lti"``): the bump leakage by
:func:`efn_jax.verify_leakage`, the stroke from the settled tip of a step response, ``|H(ν)|``
from the steady amplitude of a sine response.
"""

from __future__ import annotations

import math
from typing import Any

import jax.numpy as jnp
import numpy as np

__all__ = ["check_frf_in_time", "check_in_time", "frf_tip", "sine_amplitude", "stroke_of"]


def stroke_of(model, reference):
    """The stroke fraction ``f`` of a model over the uniform layout ``Φ ≡ reference``."""
    from .._design._stroke import stroke_fraction

    return float(stroke_fraction(model, reference))


def _settle_horizon(model) -> float:
    """A horizon T over which every beam mode (e^{−ζT}) and the pressure (e^{−π²T/(4τ)})
    has decayed by about e^{−33}."""
    zeta = max(float(model.zeta), 1e-3)
    return float(max(300.0, 33.0 / zeta, 14.0 * float(model.tau)))


def check_in_time(model, measure, reference) -> dict:
    """Second path for a design: leakage from an lti bump response (:func:`verify_leakage`)
    and the stroke from the settled tip of an lti step response."""
    from .._core._inlets import Step
    from .._design._objectives import Isolate, verify_leakage
    from .._solvers._response import response

    out: dict[str, Any] = {}
    if isinstance(measure, Isolate):
        out["leakage"] = verify_leakage(
            model, measure.mode, bump=measure.bump, inviscid=measure.inviscid, horizon=30.0
        )
    horizon = _settle_horizon(model)
    step = response(model, Step(jnp.asarray(1.0)), jnp.asarray([0.0, horizon]), method="lti")
    tip = float(step.tip[-1])
    out["static_tip_time_domain"] = tip
    out["static_tip_closed"] = float(model.static_deflection(1.0))
    out["stroke_time_domain"] = tip / (-float(model.gain) * reference * 0.5)
    out["horizon"] = horizon
    return out


def sine_amplitude(model, nu: float, X: float = 1.0) -> float:
    """The steady amplitude of ``D(X, T)`` under ``Sine(1, ν)`` from an lti time response
    (least squares over the last two periods, after ``9/ζ`` of settling)."""
    from .._core._inlets import Sine
    from .._solvers._response import response

    period = 2 * np.pi / nu
    settle = 9.0 / max(float(model.zeta), 1e-3)
    T = np.linspace(0.0, settle + 2 * period, 4001)
    r = response(
        model,
        Sine(jnp.asarray(1.0), jnp.asarray(nu)),
        jnp.asarray(T),
        X,
        method="lti",
        max_step=period / 200,
    )
    keep = T >= settle
    basis = np.stack([np.cos(nu * T[keep]), np.sin(nu * T[keep])], axis=1)
    coef, *_ = np.linalg.lstsq(basis, np.asarray(r.deflection)[keep, -1], rcond=None)
    return float(np.hypot(*coef))


def check_frf_in_time(model, measure) -> dict:
    """Second path for an FRF objective: lti sine amplitudes against :func:`efn_jax.frf`."""
    from .._design._shaping import MatchMagnitude, PeakAt
    from .._solvers._frf import frf

    if isinstance(measure, PeakAt):
        probes = [measure.nu_star]
    elif isinstance(measure, MatchMagnitude):
        nu = measure.nu
        probes = [float(nu[i]) for i in np.unique(np.linspace(0, nu.size - 1, 4).astype(int))]
        probes = [p for p in probes if p > 0]
    else:
        return {}
    rows = []
    for p in probes:
        closed = abs(complex(np.asarray(frf(model, p, measure.X).deflection)[0, 0]))
        timed = sine_amplitude(model, p, measure.X)
        rows.append(
            {
                "nu": p,
                "frf": closed,
                "time": timed,
                "relative_difference": abs(timed - closed) / closed,
                "frf_db": 20 * math.log10(closed),
                "time_db": 20 * math.log10(timed),
            }
        )
    return {"method": "lti sine, least squares over two periods", "points": rows}


def frf_tip(model, nu: float, X: float = 1.0):
    """``H(X, ν)`` (complex) of a one-network model from :func:`efn_jax.frf`."""
    from .._solvers._frf import frf

    return np.asarray(frf(model, nu, X).deflection)[0, 0]
