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
  and the rounded design is evaluated and reported.

Each has ``init(start)`` (``"uniform"``, ``"mode:K"`` or an array), ``constrain(θ)``,
``penalty(θ, weight)`` and ``describe(θ)`` (for summary.json).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._layouts import Chebyshev, Layout, Segments
from .._core._modes import mode_shape

__all__ = ["ChannelCounts", "SmoothChebyshev"]

# --------------------------------------------------------------------------------------------
# parametrisations


class SmoothChebyshev(eqx.Module):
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

    def penalty(self, theta, weight):
        return jnp.zeros((), jnp.result_type(theta))


class ChannelCounts(eqx.Module):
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


def _gl(n):
    t, w = np.polynomial.legendre.leggauss(n)
    return jnp.asarray(0.5 * (t + 1.0)), jnp.asarray(0.5 * w)
