"""Objectives on the frequency response: a peak where you want it, or a target curve.

Both are objectives (:class:`efn_jax._design._objective.AbstractObjective`):
``objective(model) -> scalar`` (traceable: ``jax.grad`` flows through :func:`efn_jax.frf` into
the layout), ``check(model)`` validates the set-up against the model and returns the objective
prepared for it, ``report(model) -> dict`` and ``describe()``. They
work with :func:`efn_jax.optimise` / :func:`efn_jax.design` and any parametrisation; maximising
an amplitude needs a bounded one (:class:`efn_jax.SmoothChebyshev` with ``normalise="rms"``, or
:class:`efn_jax.BoundedChebyshev`), since the FRF scales with Φ.

With ``H(ν) = D(X, ν)/P̄`` (default X = 1, the tip; :func:`efn_jax.frf`, M pressure modes):

* :class:`PeakAt` — maximise ``|H(ν*)|`` while every other resonance stays below a fraction
  ``bound`` of it: minimise

      J = −log10 |H(ν*)| + μ Σ_{n ∈ others} max(0, log10 |H(ω_n)| − log10(bound |H(ν*)|))²,

  with the resonances read at ``ν = ω_n = α_n²`` (where they stay whatever the fluid; the
  damped peak is within ``O(ζ²)`` of it).
* :class:`MatchMagnitude` — least squares in decibels over a band,

      J = Σ_f w_f (20 log10 |H(ν_f)| − G_f)² / Σ_f w_f,

  for a target ``G_f`` in dB (re 1 per unit ``P̄``; :func:`efn_jax.frf`'s units).

Example:
    >>> import efn_jax
    >>> base = efn_jax.Model(tau=1e-2, zeta=0.11, n_modes=6, n_pressure_modes=20)
    >>> peak = efn_jax.PeakAt(22.03, bound=0.1).check(base)
    >>> float(peak(base)) < 0  # doctest: +SKIP
    True
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._solvers._frf import frf
from ._objective import AbstractObjective

__all__ = ["MatchMagnitude", "PeakAt"]


def _finite(name, value, low=None):
    value = float(value)
    if not math.isfinite(value) or (low is not None and not value > low):
        bound = "" if low is None else f" > {low:g}"
        raise ValueError(f"{name} must be a finite number{bound}, got {value!r}")
    return value


def _check_point(X):
    X = _finite("X", X)
    if not 0.0 < X <= 1.0:
        raise ValueError(f"X must be a beam point in (0, 1], got {X!r}")
    return X


def _omega(model):
    """The model's own resonances ``ω_n`` (its basis: EB ``α_n²``, or Timoshenko), ``(N,)``."""
    return np.asarray(model.basis.frequencies(np.float64), dtype=float)


def _magnitude(model, nu, X):
    H = frf(model, nu, X).deflection[:, 0]
    return jnp.sqrt(jnp.real(H) ** 2 + jnp.imag(H) ** 2)


class PeakAt(AbstractObjective):
    """Maximise ``|H(ν*)|`` with the other resonances below ``bound · |H(ν*)|`` (module doc).

    Args:
        nu_star: the target frequency ``ν* ≥ 0`` (beam units; e.g. ``α_2² = 22.03``).
        bound: the largest allowed ratio ``|H(ω_n)|/|H(ν*)|`` for the other resonances, > 0.
        others: mode numbers whose resonances are bounded; default every mode of the model
            except the one nearest ``ν*``.
        X: the output point (default the tip).
        penalty: ``μ``, the weight of the bound (default 100).

    ``check(model)`` returns the objective with ``modes`` (the bounded mode numbers) and ``nu``
    (``ν*`` then their resonances) set for that model.
    """

    nu_star: float = eqx.field(static=True)
    bound: float = eqx.field(static=True)
    penalty: float = eqx.field(static=True)
    X: float = eqx.field(static=True)
    others: tuple | None = eqx.field(static=True)
    modes: tuple | None
    nu: np.ndarray | None

    def __init__(self, nu_star, bound=0.1, others=None, X=1.0, penalty=100.0):
        self.nu_star = _finite("nu_star", nu_star)
        if self.nu_star < 0:
            raise ValueError(f"nu_star must be >= 0, got {self.nu_star!r}")
        self.bound = _finite("bound", bound, low=0.0)
        self.penalty = _finite("penalty", penalty, low=0.0)
        self.X = _check_point(X)
        self.others = None if others is None else tuple(int(n) for n in others)
        self.modes, self.nu = None, None

    def check(self, model):
        omega = _omega(model)
        if self.nu_star >= omega[-1]:
            raise ValueError(
                f"nu_star = {self.nu_star:g} is not below the model's highest resonance "
                f"ω_{model.n_modes} = {omega[-1]:.4g} (raise n_modes)"
            )
        if self.others is None:
            nearest = int(np.argmin(np.abs(omega - self.nu_star))) + 1
            others = tuple(n for n in range(1, model.n_modes + 1) if n != nearest)
        else:
            others = self.others
            bad = [n for n in others if not 1 <= n <= model.n_modes]
            if bad:
                raise ValueError(f"others must be mode numbers in [1, {model.n_modes}], got {bad}")
        if not others:
            raise ValueError("others is empty: no resonance to keep below the bound")
        nu = np.concatenate([[self.nu_star], omega[np.asarray(others) - 1]])
        none = lambda x: x is None
        return eqx.tree_at(lambda p: (p.modes, p.nu), self, (others, nu), is_leaf=none)

    @property
    def _nu(self):
        # The name before the objectives became modules (tests/test_timoshenko.py reads it).
        return self.nu

    def amplitudes(self, model):
        """``|H|`` at ``ν*`` then at the bounded resonances, shape ``(1 + len(others),)``."""
        if self.nu is None:
            return self.check(model).amplitudes(model)
        return _magnitude(model, self.nu, self.X)

    def __call__(self, model):
        log_a = jnp.log10(self.amplitudes(model))
        excess = jnp.maximum(log_a[1:] - (log_a[0] + math.log10(self.bound)), 0.0)
        return -log_a[0] + self.penalty * jnp.sum(excess**2)

    def report(self, model) -> dict:
        if self.nu is None:
            return self.check(model).report(model)
        a = np.asarray(self.amplitudes(model))
        ratios = a[1:] / a[0]
        return {
            "amplitude_at_target": float(a[0]),
            "resonance_modes": list(self.modes or ()),
            "resonance_amplitudes": a[1:].tolist(),
            "worst_ratio": float(ratios.max()),
            "bound_met": bool(ratios.max() <= self.bound * (1 + 1e-6)),
            "objective": float(self(model)),
        }

    def describe(self) -> dict:
        return {
            "objective": "peak_at",
            "nu_star": self.nu_star,
            "bound": self.bound,
            "others": None if self.others is None else list(self.others),
            "X": self.X,
            "penalty": self.penalty,
        }


class MatchMagnitude(AbstractObjective):
    """Least-squares match of ``20 log10 |H(ν)|`` to a target in dB over a band (module doc).

    Args:
        nu: frequencies ``(F,)``, ``ν ≥ 0``.
        target_db: the target ``G_f`` in dB, ``(F,)``, or a callable ``ν -> dB``.
        weights: ``w_f ≥ 0`` (default 1), ``(F,)``.
        X: the output point (default the tip).
    """

    nu: np.ndarray
    target_db: np.ndarray
    weights: np.ndarray
    X: float = eqx.field(static=True)

    def __init__(self, nu, target_db, weights=None, X=1.0):
        nu = np.asarray(nu, dtype=float).reshape(-1)
        if nu.size == 0 or not np.all(np.isfinite(nu)) or np.any(nu < 0):
            raise ValueError(f"nu must be a non-empty array of finite ν >= 0, got {nu!r}")
        target = np.asarray(target_db(nu) if callable(target_db) else target_db, dtype=float)
        if target.shape != nu.shape or not np.all(np.isfinite(target)):
            raise ValueError(
                f"target_db must give a finite value per frequency ({nu.size}), got shape "
                f"{target.shape}"
            )
        w = np.ones_like(nu) if weights is None else np.asarray(weights, dtype=float)
        if w.shape != nu.shape or np.any(~np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise ValueError("weights must be finite, >= 0, one per frequency, not all zero")
        self.nu, self.target_db, self.weights = nu, target, w / w.sum()
        self.X = _check_point(X)

    def check(self, model):
        omega = _omega(model)
        if self.nu.max() >= omega[-1]:
            raise ValueError(
                f"nu reaches {self.nu.max():g}, not below the model's highest resonance "
                f"ω_{model.n_modes} = {omega[-1]:.4g} (raise n_modes)"
            )
        return self

    def magnitude_db(self, model):
        """``20 log10 |H(ν_f)|``, shape ``(F,)``."""
        return 20.0 * jnp.log10(_magnitude(model, self.nu, self.X))

    def __call__(self, model):
        error = self.magnitude_db(model) - jnp.asarray(self.target_db)
        return jnp.sum(jnp.asarray(self.weights) * error**2)

    def report(self, model) -> dict:
        error = np.asarray(self.magnitude_db(model)) - self.target_db
        return {
            "rms_error_db": float(np.sqrt(np.sum(self.weights * error**2))),
            "max_error_db": float(np.max(np.abs(error))),
            "objective": float(self(model)),
        }

    def describe(self) -> dict:
        return {
            "objective": "match_magnitude",
            "nu": self.nu.tolist(),
            "target_db": self.target_db.tolist(),
            "X": self.X,
        }
