"""Several independent channel networks in one beam, each with its own inlet.

Network i has its own layout ``Φ_i(X)`` (its sign: which side of the neutral plane), channel
coordinate ``X_f,i``, time ratio ``τ_i`` (its channel length and fluid), gain ``K_i`` and inlet
``P_in,i(T)``. Its pressure obeys its own diffusion equation, driven only by its own inlet, and
the beam sees the sum of the eigen-curvatures (paper (3), (6) summed over networks):

    ∂P_i/∂T = (1/τ_i) ∂²P_i/∂X_f,i²,    P_i(0, T) = P_in,i(T),
    D = Σ_i D_p,i + D_e,   D_p,i = −K_i I₂[Φ_i P_i],
    ∂⁴D_e/∂X⁴ + 2ζ ∂D_e/∂T + ∂²D_e/∂T² = (∂²/∂T² + 2ζ ∂/∂T) Σ_i K_i I₂[Φ_i P_i].

Everything is linear in the pressures and the pressures do not interact, so the beam's modal
coordinates are sums over networks, ``a_n = Σ_i a_n^(i)``, ``q_n = Σ_i q_n^(i)``: the system is
the superposition of one single-network :class:`~efn_jax.Model` per network with a **shared
beam** (the same ζ and N; checked). Responses are sums, the FRF is a matrix (outputs × inlets)
whose column i is network i's FRF, and the modal excitation is one column per inlet.

Example:
    >>> import efn_jax
    >>> base = efn_jax.Model(tau=1e-2, zeta=0.11, n_modes=6, n_pressure_modes=20)
    >>> nets = efn_jax.Networks.from_layouts(
    ...     base, [efn_jax.ModeIsolating(1), efn_jax.ModeIsolating(2)], taus=[1e-2, 0.1])
    >>> nets.n_networks
    2
"""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._model import Model
from .._core._validate import is_concrete
from .._solvers._frf import frf, modal_excitation
from .._solvers._response import response

__all__ = [
    "NetworkFrequencyResponse",
    "NetworkResponse",
    "Networks",
    "network_energies",
    "network_frf",
    "network_modal_excitation",
    "network_response",
]


class Networks(eqx.Module):
    """A beam with several channel networks: one :class:`~efn_jax.Model` per network.

    Attributes:
        models: the networks, a tuple of models that share the beam (ζ, N); each model's
            τ, gain, layout and length ratio describe its own network.

    Raises:
        ValueError: if the models disagree on ζ, on the number of beam modes or on the beam
            theory (``beam``, ``rotary_inertia`` r², ``shear_flexibility`` s²).
    """

    models: tuple

    def __init__(self, models: Sequence[Model]):
        models = tuple(models)
        if not models:
            raise ValueError("Networks needs at least one network (model), got none")
        for i, m in enumerate(models):
            if not isinstance(m, Model):
                raise TypeError(f"Networks.models[{i}] must be an efn_jax.Model, got {m!r}")
        self.models = models

    def __check_init__(self):
        first = self.models[0]
        for i, m in enumerate(self.models[1:], start=1):
            if m.n_modes != first.n_modes:
                raise ValueError(
                    f"Networks.models[{i}].n_modes = {m.n_modes} differs from models[0].n_modes "
                    f"= {first.n_modes}: the networks share one beam"
                )
            if is_concrete(m.zeta, first.zeta) and float(m.zeta) != float(first.zeta):
                raise ValueError(
                    f"Networks.models[{i}].zeta = {float(m.zeta)!r} differs from models[0].zeta "
                    f"= {float(first.zeta)!r}: the networks share one beam (one damping ratio)"
                )
            theory = (m.beam, m.rotary_inertia, m.shear_flexibility)
            if theory != (first.beam, first.rotary_inertia, first.shear_flexibility):
                raise ValueError(
                    f"Networks.models[{i}] is on the beam (beam={m.beam.name!r}, rotary_inertia="
                    f"{m.rotary_inertia!r}, shear_flexibility={m.shear_flexibility!r}) but "
                    f"models[0] on (beam={first.beam.name!r}, rotary_inertia="
                    f"{first.rotary_inertia!r}, shear_flexibility={first.shear_flexibility!r}): "
                    "the networks share one beam (one theory, one r², one s²)"
                )

    @classmethod
    def from_layouts(cls, base: Model, layouts, taus=None, gains=None, length_ratios=None):
        """Networks from a base model (the beam: ζ, N, M) and one layout per network.

        Args:
            base: supplies ζ, the mode counts and the defaults for τ, K, L/l.
            layouts: one :class:`~efn_jax.Layout` per network.
            taus: per-network τ (default: the base model's).
            gains: per-network K (default: the base model's).
            length_ratios: per-network channel-to-beam length ratios L/l (default: the base
                model's).
        """
        layouts = list(layouts)
        n = len(layouts)

        def per(name, values, default):
            if values is None:
                return [default] * n
            values = list(values)
            if len(values) != n:
                raise ValueError(f"{name} must have one value per network ({n}), got {len(values)}")
            return values

        taus = per("taus", taus, base.tau)
        gains = per("gains", gains, base.gain)
        ratios = per("length_ratios", length_ratios, base.length_ratio)
        models = [
            base.replace(layout=lay, tau=t, gain=k, length_ratio=r)
            for lay, t, k, r in zip(layouts, taus, gains, ratios)
        ]
        return cls(models)

    @property
    def n_networks(self) -> int:
        return len(self.models)

    @property
    def n_modes(self) -> int:
        return self.models[0].n_modes


class NetworkResponse(eqx.Module):
    """A time response of several networks.

    Attributes:
        T: times ``(n_T,)``; X: points ``(P,)``.
        deflection, elastic, quasi_static: the beam's totals, ``(n_T, P)``.
        pressure: each network's own pressure at the beam points, ``(n_T, P, I)``.
        per_network: each network's share of the deflection, ``(n_T, P, I)``.
    """

    T: jax.Array
    X: jax.Array
    deflection: jax.Array
    elastic: jax.Array
    quasi_static: jax.Array
    pressure: jax.Array
    per_network: jax.Array

    @property
    def tip(self) -> jax.Array:
        """``D`` at the last point, ``(n_T,)``."""
        return self.deflection[:, -1]


def _check_inlets(networks, inlets):
    if not isinstance(networks, Networks):
        raise TypeError(f"networks must be an efn_jax.Networks, got {type(networks).__name__}")
    inlets = tuple(inlets)
    if len(inlets) != networks.n_networks:
        raise ValueError(
            f"inlets must give one inlet per network ({networks.n_networks}), got {len(inlets)}"
        )
    return inlets


def network_response(networks: Networks, inlets, T, X=1.0, method: str = "closed", **options):
    """Time response of several networks, each driven by its own inlet (superposition).

    Args:
        networks: the :class:`Networks`.
        inlets: one inlet per network (``Step``, ``Sine``, ``Bump``, ...).
        T: output times, as for :func:`efn_jax.response`.
        X: output points, as for :func:`efn_jax.response`.
        method: the method, as for :func:`efn_jax.response`, used for every network.
        **options: the method's options, as for :func:`efn_jax.response`.

    Returns:
        A :class:`NetworkResponse`.
    """
    inlets = _check_inlets(networks, inlets)
    parts = [
        response(m, u, T, X, method=method, **options) for m, u in zip(networks.models, inlets)
    ]
    stack = lambda name: jnp.stack([getattr(r, name) for r in parts], axis=-1)
    per = stack("deflection")
    return NetworkResponse(
        T=parts[0].T,
        X=parts[0].X,
        deflection=jnp.sum(per, axis=-1),
        elastic=jnp.sum(stack("elastic"), axis=-1),
        quasi_static=jnp.sum(stack("quasi_static"), axis=-1),
        pressure=stack("pressure"),
        per_network=per,
    )


class NetworkFrequencyResponse(eqx.Module):
    """The FRF matrix of several networks, per unit amplitude of each inlet.

    Attributes:
        nu: ``(F,)``; X: ``(P,)``.
        deflection: ``D(X, ν)/P̄_i``, shape ``(F, P, I)`` (outputs × inlets).
        pressure: ``P_i(X, ν)/P̄_i``, each network's own pressure, ``(F, P, I)``.
        modal: ``A_n/P̄_i``, ``(F, N, I)``.
    """

    nu: jax.Array
    X: jax.Array
    deflection: jax.Array
    pressure: jax.Array
    modal: jax.Array

    @property
    def tip(self) -> jax.Array:
        """The tip row of the matrix, ``(F, I)``."""
        return self.deflection[:, -1, :]


def network_frf(networks: Networks, nu, X=1.0, pressure: str = "modal"):
    """The FRF matrix ``D(X, ν)/P̄_i`` (outputs × inlets; column i = network i's :func:`frf`)."""
    if not isinstance(networks, Networks):
        raise TypeError(f"networks must be an efn_jax.Networks, got {type(networks).__name__}")
    parts = [frf(m, nu, X, pressure=pressure) for m in networks.models]
    stack = lambda name: jnp.stack([getattr(r, name) for r in parts], axis=-1)
    return NetworkFrequencyResponse(
        parts[0].nu, parts[0].X, stack("deflection"), stack("pressure"), stack("modal")
    )


def network_modal_excitation(networks: Networks, nu=0.0) -> jax.Array:
    """``q_n^(i)(ν)/P̄_i`` per inlet, complex ``(F, N, I)`` (see :func:`modal_excitation`)."""
    if not isinstance(networks, Networks):
        raise TypeError(f"networks must be an efn_jax.Networks, got {type(networks).__name__}")
    return jnp.stack([modal_excitation(m, nu) for m in networks.models], axis=-1)


def network_energies(networks: Networks, measures) -> np.ndarray:
    """Modal energies ``E[i, n]`` of each inlet (rows) in each beam mode (columns).

    Args:
        networks: the :class:`Networks`.
        measures: one modal measure per network
            (:class:`~efn_jax._design._objective.AbstractModalMeasure`: :class:`efn_jax.Isolate`,
            :class:`efn_jax.Eliminate`), or one for all.

    Returns:
        ``(I, N)`` float64: row i is network i's ``E_n`` (per unit inlet, its frequency weight).
        The cross-leakage of inlet i aimed at mode k_i is ``Σ_{n≠k_i} E[i, n]/E[i, k_i]``.
    """
    if not isinstance(measures, Sequence):
        measures = [measures] * networks.n_networks
    if len(measures) != networks.n_networks:
        raise ValueError(
            f"measures must give one objective per network ({networks.n_networks}), got "
            f"{len(measures)}"
        )
    return np.stack([np.asarray(q.energies(m)) for q, m in zip(measures, networks.models)], axis=0)
