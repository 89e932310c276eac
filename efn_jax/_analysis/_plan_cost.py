"""The planner's cost model: flop-equivalents of building and evaluating a truncated model.

Deterministic (it ranks the candidate truncations; plans are reproducible), and counted as the
pole–residue core evaluates a model (:mod:`efn_jax._solvers._poles`): the layout integrals on
the Model's default quadrature, the residues at the P outputs and ``n`` evaluations of
``M + 2N`` poles, transcendental calls weighted as the resource guards weight them.
"""

from __future__ import annotations

import numpy as np

from .._core._layouts import DEFAULT_ORDER
from .._core._model import default_panels
from .._core._resources import TRANSCENDENTAL

__all__ = ["cost_model", "panels_for"]


def panels_for(n_pressure_modes: int) -> int:
    """Panels whose 12-node Gauss rule resolves ``sin(β_M X_f)`` (the Model's own default)."""
    return default_panels(n_pressure_modes)


def cost_model(N, M, n_T, P=1):
    """Flop-equivalent cost of building a truncated model and evaluating it (deterministic).

    ``N·M·Q + W·M·Q`` for the layout integrals ``j_nm`` on ``Q = 2·12·panels(M)`` quadrature
    nodes (the sines are transcendental calls of weight ``W``), ``N·M·P`` for the residues at
    the P outputs, and ``n_T·(M + 2N)·P + W·n_T·(M + N)`` for evaluating the pole–residue sum
    at ``n_T`` times or frequencies (one real exponential per pressure pole, one complex
    rotation per beam pair). Broadcasts over array arguments.
    """
    N, M = np.asarray(N, float), np.asarray(M, float)
    Q = 2.0 * DEFAULT_ORDER * default_panels(M)
    W = TRANSCENDENTAL
    cost = N * M * Q + W * M * Q + N * M * P + n_T * (M + 2 * N) * P + W * n_T * (M + N)
    return cost if cost.ndim else float(cost)
