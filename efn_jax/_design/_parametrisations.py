"""Layout parametrisations for design: unconstrained leaves θ → a channel layout Φ(X).

A parametrisation owns the leaves θ that the optimiser (:mod:`efn_jax._design`) moves and maps
them, in one step ``constrain(θ) -> Layout``, to a channel density Φ(X):

- :class:`SmoothChebyshev` — ``Φ = s(θ) Σ_j θ_j T_j(2X − 1)``, normalised (``normalise=``)
  so that ``∫Φ² dX = 1`` (``"rms"``, the default), ``∫|Φ| dX = 1`` (``"arc"``: the channel
  length, hence τ, is held) or not at all (``"none"``);
- :class:`ChannelCounts` — the manufacturable layout: S equal segments, segment s carrying
  ``c_s ∈ {−c_max, …, c_max}`` whole channels (sign = side of the neutral plane),
  ``Φ_s = c_s / c_ref``. During optimisation the counts are relaxed continuously,
  ``c_s = c_max tanh θ_s`` (bounded, smooth), and a rounding penalty
  ``ρ(t) · mean_s sin²(π c_s)`` whose weight ρ is ramped linearly from 0 to ``rounding``
  over the run pushes them to integers; at the end they are rounded (:meth:`ChannelCounts.round`)
  and the rounded design is evaluated and reported;
- :class:`BoundedChebyshev` — ``Φ = Φ_max tanh(Σ_j θ_j T_j(2X − 1))`` (a :class:`TanhChebyshev`
  layout): ``|Φ| < Φ_max`` by construction (the density bound of :mod:`efn_jax._design._stroke`).

Each is an :class:`AbstractParametrisation`: ``init(start)`` (``"uniform"``, ``"mode:K"`` or an
array), ``constrain(θ)``, ``describe(θ)`` (for summary.json), and ``penalty(θ, weight)`` and
``rounded_layout(θ)`` where the family has them (:class:`ChannelCounts`).
"""

from __future__ import annotations

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._layouts import Chebyshev, Layout, Segments, _float_array, chebyshev_series
from .._core._modes import mode_shape
from .._core._validate import check_final

__all__ = [
    "AbstractParametrisation",
    "BoundedChebyshev",
    "ChannelCounts",
    "SmoothChebyshev",
    "TanhChebyshev",
]

# --------------------------------------------------------------------------------------------
# parametrisations


class AbstractParametrisation(eqx.Module):
    """A layout family: unconstrained leaves θ mapped to a layout by one ``constrain`` step.

    θ is what an optimiser moves (any real values); ``constrain(θ)`` is the one map from θ to a
    :class:`~efn_jax.Layout` (normalisation, bounds, relaxation all happen there), so the
    model a design evaluates is ``base.replace(layout=constrain(θ))``
    (:func:`efn_jax.constrained_model`). Concrete parametrisations are final.
    """

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        check_final(cls, AbstractParametrisation)

    @abc.abstractmethod
    def init(self, start="uniform") -> jax.Array:
        """θ of a start: ``"uniform"``, ``"mode:K"`` or an array (each family says which)."""

    @abc.abstractmethod
    def constrain(self, theta) -> Layout:
        """The layout of θ (traceable, differentiable in θ)."""

    @abc.abstractmethod
    def describe(self, theta) -> dict:
        """θ's layout, JSON-ready (``summary.json``'s ``layout``)."""

    def penalty(self, theta, weight) -> jax.Array:
        """A penalty added to the objective, weighted by ``weight`` (default none: 0)."""
        del weight
        return jnp.zeros((), jnp.result_type(theta))

    def rounded_layout(self, theta) -> Layout | None:
        """The buildable layout of a relaxed design, or ``None`` when θ's layout is it."""
        del theta
        return None


class SmoothChebyshev(AbstractParametrisation):
    """Smooth layouts ``Φ = s(θ) Σ_j θ_j T_j(2X − 1)`` (degree ``J − 1``; module docstring).

    Attributes:
        degree: polynomial degree (``J = degree + 1`` coefficients; static).
        normalise: ``"rms"`` (∫Φ² = scale²), ``"arc"`` (∫|Φ| = scale) or ``"none"``.
        scale: the normalised size (default 1).
    """

    degree: int = eqx.field(static=True)
    normalise: str = eqx.field(static=True, default="rms")
    scale: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if not (isinstance(self.degree, int) and 0 <= self.degree <= 200):
            raise ValueError(
                f"SmoothChebyshev.degree must be an int in [0, 200], got {self.degree}"
            )
        if self.normalise not in ("rms", "arc", "none"):
            raise ValueError(
                f"SmoothChebyshev.normalise must be 'rms', 'arc' or 'none', got {self.normalise!r}"
            )
        if not (self.scale > 0):
            raise ValueError(f"SmoothChebyshev.scale must be > 0, got {self.scale}")

    def init(self, start="uniform") -> jax.Array:
        """θ for ``"uniform"`` (Φ ≡ const), ``"mode:K"`` (a Chebyshev fit of Ψ_K'') or an array."""
        J = self.degree + 1
        if isinstance(start, str) and start == "uniform":
            return jnp.zeros(J).at[0].set(1.0)
        if isinstance(start, str) and start.startswith("mode:"):
            k = int(start.split(":", 1)[1])
            x = 0.5 * (np.cos(np.pi * (np.arange(4 * J) + 0.5) / (4 * J)) + 1.0)
            y = np.asarray(mode_shape(jnp.asarray(x), k, derivative=2))[:, -1]
            return jnp.asarray(np.polynomial.chebyshev.chebfit(2 * x - 1, y, self.degree))
        theta = jnp.asarray(start, dtype=float)
        if theta.shape != (J,):
            raise ValueError(f"start must have shape ({J},), got {theta.shape}")
        return theta

    def constrain(self, theta) -> Layout:
        raw = Chebyshev(theta)
        if self.normalise == "none":
            return raw
        if self.normalise == "rms":
            x, w = _gl(self.degree + 8)
            size = jnp.sqrt(jnp.sum(w * raw(x) ** 2))
        else:
            size = raw.arc_length(1.0)
        return Chebyshev(theta * (self.scale / size))

    def describe(self, theta) -> dict:
        layout = self.constrain(theta)
        assert isinstance(layout, Chebyshev)  # constrain always builds a Chebyshev
        return {
            "parametrisation": "chebyshev",
            "degree": self.degree,
            "normalise": self.normalise,
            "scale": self.scale,
            "coefficients": np.asarray(layout.coefficients).tolist(),
        }


class ChannelCounts(AbstractParametrisation):
    """Manufacturable layouts: S equal segments with whole channels ``c_s ∈ [−c_max, c_max]``.

    ``Φ_s = c_s / c_ref``; relaxation ``c_s = c_max tanh θ_s`` and rounding penalty
    ``ρ mean_s sin²(π c_s)`` (module docstring).

    Attributes:
        n_segments: S (static).
        c_max: the most channels a segment may hold on one side (integer ≥ 1).
        c_ref: channels per segment of the reference uniform layout Φ ≡ 1 (default 1).
    """

    n_segments: int = eqx.field(static=True)
    c_max: int = eqx.field(static=True)
    c_ref: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if not (isinstance(self.n_segments, int) and 1 <= self.n_segments <= 10_000):
            raise ValueError(
                f"ChannelCounts.n_segments must be an int in [1, 10000], got {self.n_segments!r}"
            )
        if not (isinstance(self.c_max, int | np.integer) and self.c_max >= 1):
            raise ValueError(
                f"ChannelCounts.c_max must be an integer >= 1 (channels per segment), got "
                f"{self.c_max!r}"
            )
        if not (self.c_ref > 0):
            raise ValueError(f"ChannelCounts.c_ref must be > 0, got {self.c_ref!r}")

    def counts(self, theta):
        return self.c_max * jnp.tanh(theta)

    def init(self, start="uniform") -> jax.Array:
        """θ for ``"uniform"`` (one channel per segment, c_s = 1), or counts given as an array."""
        if isinstance(start, str) and start == "uniform":
            counts = np.ones(self.n_segments)
        elif isinstance(start, str) and start.startswith("mode:"):
            k = int(start.split(":", 1)[1])
            x = (np.arange(self.n_segments) + 0.5) / self.n_segments
            y = np.asarray(mode_shape(jnp.asarray(x), k, derivative=2))[:, -1]
            counts = y / np.max(np.abs(y)) * (self.c_max - 0.5)
        else:
            counts = np.asarray(start, dtype=float)
            if counts.shape != (self.n_segments,):
                raise ValueError(f"start must have shape ({self.n_segments},), got {counts.shape}")
        c = np.clip(counts / self.c_max, -0.95, 0.95)
        return jnp.asarray(np.arctanh(c))

    def constrain(self, theta) -> Layout:
        return Segments(self.counts(theta) / self.c_ref)

    def round(self, theta) -> np.ndarray:
        """The integer counts of the relaxed design (nearest integer, clipped to ±c_max)."""
        counts = np.rint(np.asarray(self.counts(theta))).astype(int)
        return np.clip(counts, -self.c_max, self.c_max)

    def rounded_layout(self, theta) -> Segments:
        counts = self.round(theta)
        if not np.any(counts):
            raise ValueError("the rounded design has no channel (every segment rounds to 0)")
        return Segments(counts / self.c_ref)

    def describe(self, theta) -> dict:
        return {
            "parametrisation": "segments",
            "n_segments": self.n_segments,
            "c_max": self.c_max,
            "c_ref": self.c_ref,
            "relaxed_counts": np.asarray(self.counts(theta)).tolist(),
            "counts": self.round(theta).tolist(),
        }

    def penalty(self, theta, weight):
        return weight * jnp.mean(jnp.sin(jnp.pi * self.counts(theta)) ** 2)


class TanhChebyshev(Layout):
    """A bounded smooth layout ``Φ(X) = Φ_max tanh(Σ_j c_j T_j(2X − 1))``; ``|Φ| < Φ_max``.

    Attributes:
        coefficients: ``c_j``, shape ``(J,)``.
        phi_max: the bound ``Φ_max > 0`` (static).
    """

    coefficients: jax.Array = eqx.field(converter=_float_array)
    phi_max: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if self.coefficients.ndim != 1 or self.coefficients.shape[0] < 1:
            raise ValueError(
                "TanhChebyshev.coefficients must be a non-empty 1-D array, got shape "
                f"{self.coefficients.shape}"
            )
        if not (math.isfinite(self.phi_max) and self.phi_max > 0):
            raise ValueError(f"TanhChebyshev.phi_max must be finite and > 0, got {self.phi_max}")

    def __call__(self, X):
        return self.phi_max * jnp.tanh(chebyshev_series(self.coefficients, X))


class BoundedChebyshev(AbstractParametrisation):
    """Parametrisation for :func:`efn_jax.optimise` with ``|Φ| ≤ Φ_max`` by construction.

    ``θ`` are the Chebyshev coefficients of ``artanh(Φ/Φ_max)`` (degree ``degree``).

    Attributes:
        degree: polynomial degree (static).
        phi_max: the density bound (static; e.g. ``ChamberGeometry.phi_max``).
        level: the ``"uniform"`` start ``Φ ≡ level`` (default 1; must be ``< phi_max``).
    """

    degree: int = eqx.field(static=True)
    phi_max: float = eqx.field(static=True, default=2.0)
    level: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if not (isinstance(self.degree, int) and 0 <= self.degree <= 200):
            raise ValueError(
                f"BoundedChebyshev.degree must be an int in [0, 200], got {self.degree}"
            )
        if not (math.isfinite(self.phi_max) and self.phi_max > 0):
            raise ValueError(f"BoundedChebyshev.phi_max must be finite and > 0, got {self.phi_max}")
        if not (0 < abs(self.level) < self.phi_max):
            raise ValueError(
                f"BoundedChebyshev.level must satisfy 0 < |level| < phi_max = {self.phi_max}, "
                f"got {self.level}"
            )

    def init(self, start="uniform") -> jax.Array:
        """θ for ``"uniform"`` (Φ ≡ level), ``"mode:K"`` (Ψ_K'' scaled to 0.9 Φ_max), a
        :class:`~efn_jax.Layout` (fitted, clipped to ±0.95 Φ_max) or an array of coefficients."""
        J = self.degree + 1
        if isinstance(start, str) and start == "uniform":
            return jnp.zeros(J).at[0].set(math.atanh(self.level / self.phi_max))
        x = 0.5 * (np.cos(np.pi * (np.arange(4 * J) + 0.5) / (4 * J)) + 1.0)
        if isinstance(start, str) and start.startswith("mode:"):
            k = int(start.split(":", 1)[1])
            y = np.asarray(mode_shape(jnp.asarray(x), k, derivative=2))[:, -1]
            y = 0.9 * y / np.max(np.abs(y))
        elif isinstance(start, Layout):
            y = np.clip(np.asarray(start(jnp.asarray(x))) / self.phi_max, -0.95, 0.95)
        else:
            theta = jnp.asarray(start, dtype=float)
            if theta.shape != (J,):
                raise ValueError(f"start must have shape ({J},), got {theta.shape}")
            return theta
        return jnp.asarray(np.polynomial.chebyshev.chebfit(2 * x - 1, np.arctanh(y), self.degree))

    def constrain(self, theta) -> TanhChebyshev:
        return TanhChebyshev(theta, self.phi_max)

    def describe(self, theta) -> dict:
        return {
            "parametrisation": "bounded_chebyshev",
            "degree": self.degree,
            "phi_max": self.phi_max,
            "coefficients": np.asarray(theta).tolist(),
        }


def _gl(n):
    t, w = np.polynomial.legendre.leggauss(n)
    return jnp.asarray(0.5 * (t + 1.0)), jnp.asarray(0.5 * w)
