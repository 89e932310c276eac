"""The planner's choice of beam theory (numpy, nothing compiled; docs/timoshenko.md).

The *reference* is the real beam: the theory of highest fidelity whose parameters are known —
the section groups given to :func:`efn_jax.plan` (``rotary_inertia``, ``shear_flexibility``:
a Timoshenko beam), or the model's own theory when it has simpler approximations. ``"auto"``
tries the reference's simpler theories in order (:meth:`~efn_jax.BeamTheory.simpler`; for a
Timoshenko beam, Euler–Bernoulli) and keeps the first whose estimated error against the
reference meets the tolerance, else the reference itself. The estimate is
:func:`efn_jax._analysis._validity.beam_error_terms` of the two spectra
(:meth:`~efn_jax.BeamTheory.frequencies`, float64) with the planner's numpy layout integrals:
the formula of :func:`efn_jax.beam_theory_error_estimate`.
"""

from __future__ import annotations

import math

import numpy as np

from .._core._modes import BeamTheory, EulerBernoulli
from .._core._theories import BEAM_THEORIES, beam_theory_class, theory_with
from .._core._validate import suggest
from ._validity import beam_error_terms

__all__ = ["beam_request", "check_request", "choose_beam", "reference_beam"]

#: The request that lets the planner choose.
AUTO = "auto"


def beam_request(beam) -> BeamTheory | type[BeamTheory] | None:
    """Parse :func:`efn_jax.plan`'s ``beam``: ``None`` for ``"auto"``, a theory object (forced
    as it is), or a theory class (forced, its parameters those of the real beam)."""
    if isinstance(beam, BeamTheory):
        return beam
    if isinstance(beam, str) and beam == AUTO:
        return None
    choices = (AUTO, *BEAM_THEORIES)
    try:
        return beam_theory_class(beam)
    except ValueError:
        hint = suggest(beam, choices) if isinstance(beam, str) else ""
        raise ValueError(f"beam must be one of {choices}, got {beam!r}{hint}") from None


def reference_beam(model, rotary_inertia, shear_flexibility) -> BeamTheory | None:
    """The real beam (module docstring): the given section groups, else a model whose theory
    has simpler approximations; ``None`` when nothing is known beyond the model's theory."""
    given = theory_with(rotary_inertia=rotary_inertia, shear_flexibility=shear_flexibility)
    if given is not None:
        return given
    return model.beam if model.beam.simpler() else None


def check_request(request, reference) -> None:
    """A theory class with parameters can be forced only when the real beam's are known."""
    if (
        isinstance(request, type)
        and issubclass(request, BeamTheory)
        and request.parameter_names()
        and reference is None
    ):
        needs = " and ".join(
            f"{name} {request.symbols.get(name, name)}" for name in request.parameter_names()
        )
        raise ValueError(
            f"beam={request.name!r} needs the beam's {needs} (give them, or a {request.title} "
            "model, or an actuator scene)"
        )


def _resolve(request, reference: BeamTheory) -> BeamTheory:
    """The theory a forced request names, with the real beam's parameters."""
    if isinstance(request, BeamTheory):
        return request
    for theory in (reference, *reference.simpler()):
        if isinstance(theory, request):
            return theory
    return request()


def _unknown(request) -> dict:
    """No reference: the requested (or the default) theory, nothing estimated."""
    theory = _resolve(request, EulerBernoulli()) if request is not None else EulerBernoulli()
    groups = ", ".join(s for t in BEAM_THEORIES.values() for s in t.symbols.values())
    how = "forced" if request is not None else "auto"
    return {
        "beam": theory,
        "beam_reason": f"{theory.name} ({how}; the beam's {groups} are not known, so its "
        f"{theory.title} error is not estimated)",
    }


def choose_beam(request, reference, data, N, K, zeta, horizon, tails, tolerance):
    """The beam theory of a plan and the estimate behind it (module docstring).

    Args:
        request: :func:`beam_request` of the caller's ``beam``.
        reference: :func:`reference_beam`.
        data: the planner's modal data (its Euler–Bernoulli layout integrals, ``N_MAX`` modes).
        N: the planned beam-mode count (at most ``len(data.omega)`` are examined).
        K, zeta: gain and damping ratio; horizon: the last time (``inf`` for an FRF);
        tails: the scene's :class:`efn_jax._analysis._tails.Tails` (its ``nu_max``);
        tolerance: the accuracy target.

    Returns:
        The :class:`~efn_jax.Plan` fields ``beam``, ``beam_reason`` and, with a reference,
        ``beam_error`` (the simplest theory's estimated error) and ``beam_estimate``.
    """
    if reference is None:
        return _unknown(request)
    nu_max, frequency = tails.nu_max, not math.isfinite(horizon)
    n = min(int(N), data.omega.size)
    share = np.abs(K * data.g[:n] * data.psi_tip[:n])
    candidates = (*reference.simpler(), reference)

    def estimate(theory: BeamTheory) -> dict:
        est = beam_error_terms(
            theory.frequencies(n),
            reference.frequencies(n),
            share,
            abs(K * data.i2_tip),
            zeta,
            horizon,
            nu_max if nu_max > 0 else None,
            frequency,
        )
        est.update(horizon=None if frequency else horizon, nu_max=nu_max, n_modes=n)
        return est

    simplest = candidates[0]
    est = estimate(simplest)
    error = est["estimate"]
    where = "over the band" if frequency else f"over T ≤ {horizon:.3g}"
    detail = (
        f"estimated {simplest.title} error {error:.2e} {where} (modes up to "
        f"{est['highest_mode']}, whose frequency is {100 * est['frequency_shift']:.2g} % lower "
        f"on the {reference.title} beam; {reference.parameter_text()})"
    )
    if request is None:
        errors = [error] + [estimate(t)["estimate"] for t in candidates[1:-1]]
        chosen = next(
            (t for t, e in zip(candidates[:-1], errors, strict=True) if e <= tolerance), reference
        )
        why = f"{'>' if error > tolerance else '≤'} target {tolerance:.1e}"
        reason = f"{chosen.name} (auto: {detail} {why})"
    else:
        chosen = _resolve(request, reference)
        reason = f"{chosen.name} (forced; {detail}, target {tolerance:.1e})"
    return {
        "beam": chosen,
        "beam_error": error,
        "beam_reason": reason,
        "beam_estimate": est,
    }
