"""The library objects of a design scene: the chamber geometry, the objective, the layout family.

Strings of the ``[design]`` table become objects here, once: ``objective = "isolate"`` an
:class:`efn_jax.Isolate`, ``parametrisation = "bounded_chebyshev"`` an
:class:`efn_jax.BoundedChebyshev`, and so on (keys: :data:`efn_jax._app._schema.SCHEMA`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax.numpy as jnp
import numpy as np

__all__ = ["OPTIMISER_KEYS", "geometry_of", "objects", "optimiser_options"]

#: The ``[design]`` keys that :func:`efn_jax.optimise` takes unchanged.
OPTIMISER_KEYS = ("optimizer", "learning_rate", "steps", "tol", "target", "budget", "rounding")


def optimiser_options(spec) -> dict:
    """The ``[design]`` keys that :func:`efn_jax.optimise` takes unchanged."""
    return {key: spec[key] for key in OPTIMISER_KEYS}


def geometry_of(plan, fabrication):
    """The :class:`efn_jax.ChamberGeometry` of a physical scene (``[fabrication]`` sizes)."""
    from .._design._chambers import ChamberGeometry

    if plan.actuator is None:
        return None
    fab = fabrication or {}
    wall = fab.get("min_wall_mm")
    geometry = ChamberGeometry.from_actuator(
        plan.actuator, min_wall=None if wall is None else 1e-3 * wall
    )
    if fab.get("chamber_width_mm") is not None:
        geometry = dataclasses.replace(geometry, chamber_width_mm=fab["chamber_width_mm"])
    return geometry


def design_bump(spec):
    """The bump inlet of a ``[design]`` without a band (its frequency weight), else ``None``."""
    from .._core._inlets import Bump

    if spec["band"] is not None:
        return None
    return Bump(jnp.asarray(1.0), jnp.asarray(spec["bump_width"]))


def _match_target(spec, model, reference):
    """``match_magnitude``'s target in dB on its grid, relative to the uniform layout's FRF
    when ``target_reference = "uniform"``."""
    lo, hi = spec["band"]
    nu = np.linspace(lo, hi, spec["n_frequencies"])
    target = np.interp(nu, spec["target_nu"], spec["target_db"])
    if spec["target_reference"] == "uniform":
        from .._core._layouts import Uniform
        from .._solvers._frf import frf

        uniform = model.replace(layout=Uniform(jnp.asarray(reference)))
        response = frf(uniform, nu, spec["frf_X"])
        H = np.asarray(response.deflection)[:, 0]
        target = target + 20.0 * np.log10(np.abs(H))
    return nu, target


def _measure(spec, model, reference):
    from .._design._objectives import Eliminate, Isolate
    from .._design._shaping import MatchMagnitude, PeakAt

    bump = design_bump(spec)
    inviscid = spec["regime"] == "inviscid"
    kind = spec["objective"]
    if kind == "isolate":
        return Isolate(
            spec["mode"], band=spec["band"], bump=bump, inviscid=inviscid, log=spec["log"]
        )
    if kind == "eliminate":
        return Eliminate(
            spec["mode"],
            keep_stroke=spec["keep_stroke"],
            penalty=spec["penalty"],
            band=spec["band"],
            bump=bump,
            inviscid=inviscid,
        )
    if kind == "peak_at":
        nu_star = spec["nu_star"]
        if nu_star is None:
            # The model's own resonance ω_k (Timoshenko ω_k < α_k² on a thick beam).
            basis = model.with_truncation(n_modes=max(spec["mode"], 1)).basis
            nu_star = float(basis.frequencies()[-1])
        return PeakAt(
            nu_star, bound=spec["resonance_bound"], X=spec["frf_X"], penalty=spec["peak_penalty"]
        )
    nu, target = _match_target(spec, model, reference)
    return MatchMagnitude(nu, target, X=spec["frf_X"])


def _parametrisation(spec, reference, phi_max):
    from .._design._parametrisations import BoundedChebyshev, ChannelCounts, SmoothChebyshev

    param = spec["parametrisation"]
    if param == "chebyshev":
        return SmoothChebyshev(spec["degree"], spec["normalise"])
    if param == "segments":
        return ChannelCounts(spec["n_segments"], spec["c_max"], spec["c_ref"])
    if param == "bounded_chebyshev":
        if not abs(reference) < phi_max:
            raise ValueError(
                f"phi_max = {phi_max:.6g} must exceed the uniform reference density Φ_ref = "
                f"{reference:.6g} (the start Φ ≡ Φ_ref must satisfy the bound)"
            )
        return BoundedChebyshev(spec["degree"], phi_max=phi_max, level=reference)
    return None


def objects(spec: dict, model, reference: float, phi_max: float):
    """``(objective, measure, parametrisation)`` of a ``[design]`` table.

    The measure is checked against the model (and prepared for it); the objective is the
    measure, or the measure with a stroke floor (:class:`efn_jax.StrokeFloor`); the
    parametrisation is ``None`` for a ``fixed`` layout.

    Raises:
        ValueError: a value the library rejects (the caller prefixes it with ``[design]``).
    """
    from .._design._stroke import StrokeFloor

    measure: Any = _measure(spec, model, reference).check(model)
    objective = measure
    if spec["stroke_floor"] is not None:
        objective = StrokeFloor(measure, spec["stroke_floor"], reference, rho=spec["stroke_rho"])
    return objective, measure, _parametrisation(spec, reference, phi_max)
