"""Inlet pressures ``P_in(T)`` (nondimensional pressure ``p/E`` against beam time ``T = Ωt``).

Every inlet is an ``eqx.Module`` whose array fields are its parameters, so responses are
differentiable in them. An inlet whose waveform for ``T > 0`` is a finite sum of exponentials
``Σ_k c_k e^{s_k T}`` (step, smoothed step, sine, release) exposes those terms through
``exponential_terms()`` and admits the exact ``closed`` response; the others (bump, samples)
are propagated exactly by ``lti`` (samples) or integrated by ``ode``.

``initial_level`` is the steady inlet pressure before ``T = 0`` (non-zero only for the
release experiment, in which the actuator starts at rest in its pressurised steady state).
"""

from __future__ import annotations

import abc
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._validate import check_final, check_positive, check_real, is_concrete, real_array

__all__ = [
    "Bump",
    "Inlet",
    "Release",
    "Samples",
    "Sine",
    "SmoothedRelease",
    "SmoothedStep",
    "Step",
]


class Inlet(eqx.Module):
    """Abstract base of inlet pressures ``P_in(T)``.

    A subclass implements :meth:`__call__` and may override :attr:`initial_level`,
    :meth:`exponential_terms` and :meth:`breakpoints`. The concrete inlets below are final
    (equinox's abstract/final pattern): subclass :class:`Inlet`, not them.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        check_final(cls, Inlet)

    @abc.abstractmethod
    def __call__(self, T: ArrayLike) -> jax.Array:
        """``P_in(T)`` (nondimensional ``p/E``), the shape of ``T``."""

    @property
    def initial_level(self) -> ArrayLike:
        """Steady inlet pressure held before ``T = 0`` (the state the actuator starts in)."""
        return 0.0

    def checked(self) -> Inlet:
        """This inlet with its traced positive parameters checked at run time.

        ``__check_init__`` checks concrete values; under ``jit`` a width, rise time or
        frequency is a tracer, so the solvers call this to attach :func:`equinox.error_if`
        checks that name the parameter (a negative width would otherwise give garbage).
        """
        from ._solution import checked_range

        fields = _TRACED_CHECKS.get(type(self).__name__, ())
        values = [getattr(self, f) for f in fields]
        if not fields or is_concrete(*values):
            return self
        name = type(self).__name__
        new = [
            checked_range(
                f"{name}.{f}", v, 0.0, np.inf, closed_low=(f == "frequency"), closed_high=False
            )
            for f, v in zip(fields, values, strict=True)
        ]
        checked: Inlet = eqx.tree_at(
            lambda i: tuple(getattr(i, f) for f in fields), self, tuple(new)
        )
        return checked

    @property
    def is_exponential(self) -> bool:
        """Whether :meth:`exponential_terms` is a finite sum (the inlet admits ``closed``).

        Decided by the class, without building the terms (no array operation).
        """
        return type(self).exponential_terms is not Inlet.exponential_terms

    def exponential_terms(self) -> tuple[jax.Array, jax.Array] | None:
        """``(coefficients, rates)`` with ``P_in(T) = Re Σ c_k e^{s_k T}`` for ``T > 0``.

        Returns ``None`` when the inlet is not a finite sum of exponentials.
        """
        return None

    def breakpoints(self) -> np.ndarray:
        """Times where ``P_in`` or its derivative jumps (ODE solvers restart there)."""
        return np.zeros(0)


class Step(Inlet):
    """Heaviside step ``P_in(T) = P̄ H(T)`` (paper §IV-A).

    Attributes:
        amplitude: ``P̄ = p̄/E`` (dimensionless).

    Example:
        >>> import efn_jax
        >>> float(efn_jax.Step(0.05)(1.0))
        0.05
    """

    amplitude: jax.Array = eqx.field(default=1.0, converter=real_array("Step.amplitude"))

    def __check_init__(self) -> None:
        check_real("Step.amplitude", self.amplitude)

    def __call__(self, T: ArrayLike) -> jax.Array:
        T = jnp.asarray(T)
        return jnp.where(T >= 0, self.amplitude, 0.0) * jnp.ones_like(T, dtype=float)

    def exponential_terms(self) -> tuple[jax.Array, jax.Array] | None:
        return jnp.stack([self.amplitude + 0j]), jnp.zeros(1, dtype=complex)


class SmoothedStep(Inlet):
    """Smoothed step ``P_in(T) = P̄ (1 − e^{−T/δ})`` for ``T ≥ 0`` (paper §V).

    Attributes:
        amplitude: ``P̄`` (dimensionless).
        delta: rise time ``δ > 0`` in units of ``1/Ω``.
    """

    amplitude: jax.Array = eqx.field(default=1.0, converter=real_array("SmoothedStep.amplitude"))
    delta: jax.Array = eqx.field(default=0.1, converter=real_array("SmoothedStep.delta"))

    def __check_init__(self) -> None:
        check_real("SmoothedStep.amplitude", self.amplitude)
        check_positive("SmoothedStep.delta", self.delta, "a rise time in units of 1/Omega")

    def __call__(self, T: ArrayLike) -> jax.Array:
        T = jnp.asarray(T)
        Tp = jnp.maximum(T, 0.0)
        return jnp.where(T >= 0, -self.amplitude * jnp.expm1(-Tp / self.delta), 0.0)

    def exponential_terms(self) -> tuple[jax.Array, jax.Array] | None:
        a = self.amplitude + 0j
        return jnp.stack([a, -a]), jnp.stack([0j * self.delta, -1.0 / self.delta + 0j])


class Release(Inlet):
    """Reverse step (paper §V): ``P̄`` held until steady state, dropped to 0 at ``T = 0``.

    The actuator starts at rest in the steady state of ``P̄`` (``D = −K I₂[Φ] P̄``, uniform
    pressure ``P̄``); ``P_in(T) = 0`` for ``T > 0``.

    Attributes:
        amplitude: ``P̄`` held before the release (dimensionless).
    """

    amplitude: jax.Array = eqx.field(default=1.0, converter=real_array("Release.amplitude"))

    def __check_init__(self) -> None:
        check_real("Release.amplitude", self.amplitude)

    def __call__(self, T: ArrayLike) -> jax.Array:
        T = jnp.asarray(T)
        return jnp.where(T < 0, self.amplitude, 0.0) * jnp.ones_like(T, dtype=float)

    @property
    def initial_level(self) -> ArrayLike:
        return self.amplitude

    def exponential_terms(self) -> tuple[jax.Array, jax.Array] | None:
        return jnp.zeros(1, dtype=complex) * self.amplitude, jnp.zeros(1, dtype=complex)


class SmoothedRelease(Inlet):
    """Smoothed reverse step (paper §V): ``P̄`` held to steady state, then ``P̄ e^{−T/δ}``.

    The time reverse of the paper's smoothed inlet ``1 − e^{−T/δ}``: a rapid manual release takes
    a finite time δ. By linearity its response is the steady state of ``P̄`` minus the response
    to ``SmoothedStep(P̄, δ)``. A sum of exponentials, so ``method="closed"`` applies.

    Attributes:
        amplitude: ``P̄`` held before the release (dimensionless).
        delta: decay time ``δ > 0`` in units of ``1/Ω``.
    """

    amplitude: jax.Array = eqx.field(default=1.0, converter=real_array("SmoothedRelease.amplitude"))
    delta: jax.Array = eqx.field(default=0.1, converter=real_array("SmoothedRelease.delta"))

    def __check_init__(self) -> None:
        check_real("SmoothedRelease.amplitude", self.amplitude)
        check_positive("SmoothedRelease.delta", self.delta, "a decay time in units of 1/Omega")

    def __call__(self, T: ArrayLike) -> jax.Array:
        T = jnp.asarray(T)
        Tp = jnp.maximum(T, 0.0)
        return self.amplitude * jnp.where(T < 0, 1.0, jnp.exp(-Tp / self.delta))

    @property
    def initial_level(self) -> ArrayLike:
        return self.amplitude

    def exponential_terms(self) -> tuple[jax.Array, jax.Array] | None:
        return jnp.stack([self.amplitude + 0j]), jnp.stack([-1.0 / self.delta + 0j])


class Sine(Inlet):
    """Sine switched on at rest, ``P_in(T) = P̄ sin(νT + θ)`` for ``T ≥ 0``.

    Attributes:
        amplitude: ``P̄`` (dimensionless).
        frequency: ``ν = ω/Ω ≥ 0`` (dimensionless angular frequency).
        phase: ``θ`` in radians (a cosine is ``θ = π/2``, which starts with a jump).
    """

    amplitude: jax.Array = eqx.field(default=1.0, converter=real_array("Sine.amplitude"))
    frequency: jax.Array = eqx.field(default=1.0, converter=real_array("Sine.frequency"))
    phase: jax.Array = eqx.field(default=0.0, converter=real_array("Sine.phase"))

    def __check_init__(self) -> None:
        check_real("Sine.amplitude", self.amplitude)
        check_real("Sine.phase", self.phase)
        if is_concrete(self.frequency):
            check_real("Sine.frequency", self.frequency)
            if float(self.frequency) < 0:
                raise ValueError(
                    f"Sine.frequency must be a finite angular frequency >= 0, "
                    f"got {float(self.frequency)!r}"
                )

    def __call__(self, T: ArrayLike) -> jax.Array:
        T = jnp.asarray(T)
        return jnp.where(T >= 0, self.amplitude * jnp.sin(self.frequency * T + self.phase), 0.0)

    def exponential_terms(self) -> tuple[jax.Array, jax.Array] | None:
        # P̄ sin(νT + θ) = Re[−i P̄ e^{iθ} e^{iνT}]: one complex term whose real part is taken.
        c = -1j * self.amplitude * jnp.exp(1j * self.phase)
        return jnp.stack([c]), jnp.stack([1j * self.frequency + 0j])


class Bump(Inlet):
    """Smooth compactly supported pulse, the paper's impulse approximation (Fig. 4a).

    ``P_in(T) = P̄ exp(1 − 1/(1 − u²))`` with ``u = 2T/w − 1`` for ``0 < T < w``, zero
    elsewhere: C^∞, peak ``P̄`` at ``T = w/2``.

    Attributes:
        amplitude: peak ``P̄`` (dimensionless).
        width: duration ``w > 0`` in units of ``1/Ω``.
    """

    amplitude: jax.Array = eqx.field(default=1.0, converter=real_array("Bump.amplitude"))
    width: jax.Array = eqx.field(default=0.1, converter=real_array("Bump.width"))

    def __check_init__(self) -> None:
        check_real("Bump.amplitude", self.amplitude)
        check_positive("Bump.width", self.width, "a duration in units of 1/Omega")

    def __call__(self, T: ArrayLike) -> jax.Array:
        T = jnp.asarray(T)
        u = 2.0 * T / self.width - 1.0
        inside = jnp.abs(u) < 1.0
        # Double-where: the unused branch must stay finite so that gradients are not NaN.
        u_safe = jnp.where(inside, u, 0.0)
        return jnp.where(inside, self.amplitude * jnp.exp(1.0 - 1.0 / (1.0 - u_safe**2)), 0.0)

    def breakpoints(self) -> np.ndarray:
        return np.zeros(0)


class Samples(Inlet):
    """Measured inlet: piecewise-linear interpolation of samples, held at the ends.

    ``P_in(T) = 0`` before ``times[0]`` if ``times[0] > 0``; after the last sample the last value
    is held.

    Attributes:
        times: sample times, shape ``(S,)``, strictly increasing, ``times[0] ≥ 0``.
        values: sampled ``P_in``, shape ``(S,)``.
    """

    times: jax.Array = eqx.field(converter=real_array("Samples.times"))
    values: jax.Array = eqx.field(converter=real_array("Samples.values"))

    def __check_init__(self) -> None:
        if not is_concrete(self.times, self.values):
            return
        t = np.asarray(self.times)
        v = np.asarray(self.values)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"Samples.times must be 1-D with >= 2 entries, got shape {t.shape}")
        if v.shape != t.shape:
            raise ValueError(
                f"Samples.values must have the shape of Samples.times {t.shape}, got {v.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            bad = int(np.flatnonzero(~(np.isfinite(t) & np.isfinite(v)))[0])
            raise ValueError(
                f"Samples: sample {bad} is not finite (T = {float(t[bad])!r}, "
                f"value {float(v[bad])!r}); every time and value must be a finite number"
            )
        if t[0] < 0:
            raise ValueError(f"Samples.times must start at T >= 0, got {float(t[0])!r}")
        if np.any(np.diff(t) <= 0):
            bad = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
            raise ValueError(
                f"Samples.times must be strictly increasing; entry {bad} ({float(t[bad])!r}) "
                f"does not exceed entry {bad - 1} ({float(t[bad - 1])!r})"
            )

    def __call__(self, T: ArrayLike) -> jax.Array:
        T = jnp.asarray(T)
        value = jnp.interp(T, self.times, self.values)
        return jnp.where(T < self.times[0], 0.0, value)

    def breakpoints(self) -> np.ndarray:
        return np.asarray(self.times)


#: positive parameters checked at run time when traced (:meth:`Inlet.checked`)
_TRACED_CHECKS = {"Bump": ("width",), "SmoothedStep": ("delta",), "Sine": ("frequency",)}
