"""Cost estimate of a design, refused before it starts when it exceeds the budget."""

from __future__ import annotations

from .._core._resources import _counts, _evaluation, check_memory, check_work, prepare_estimate

__all__ = ["check_design"]


#: reverse-mode cost of one objective value and its gradient, in objective evaluations
GRADIENT_FACTOR = 4.0


#: objective evaluations per optimiser step (the L-BFGS line search tries about two)
EVALUATIONS_PER_STEP = 2.0


def check_design(
    model,
    steps: int,
    n_frequencies: int = 64,
    runs: int = 1,
    viscous: bool = False,
    verify: bool = True,
) -> None:
    """Refuse a design whose estimated work or memory exceeds the budget, before it starts.

    A viscous objective re-prepares the coupling (the layout Φ changes it, and its cost grows
    with M) at every evaluation, and differentiates it; an inviscid one (``q_n = K g_n``) costs
    O(N) per frequency, whatever M. ``verify`` adds one time response of the final model
    (the coupling at M pressure modes, once).

    Args:
        model: the starting Model (its N, M and quadrature are read).
        steps: the optimiser steps of one run; runs: how many runs (front floors × rounds,
            networks).
        n_frequencies: frequencies of the objective's grid.
        viscous: the objective uses the model's τ (``[design] regime = 'viscous'``).
        verify: the final layout is checked by a time response.

    Raises:
        ResourceError: with the estimate and the knob (lower M or N, fewer steps).
    """
    N, M, _ = _counts(model)
    F = max(1, int(n_frequencies))
    f_prep, m_prep = prepare_estimate(model, 1, 1)
    total_steps = max(1, int(steps)) * max(1, int(runs))
    if viscous:
        f_eval, m_eval = _evaluation(F, N, M, 1, complex_out=True)
        per, mem = f_prep + f_eval, GRADIENT_FACTOR * (m_prep + m_eval)
    else:
        per, mem = 2.0 * 256.0 * N * F, 8.0 * 256.0 * N
    flops = total_steps * EVALUATIONS_PER_STEP * GRADIENT_FACTOR * per
    if verify:
        flops, mem = flops + runs * f_prep, max(mem, m_prep)
    what = (
        f"the design with N={N}, M={M} over {total_steps} optimiser steps"
        + (" (viscous objective)" if viscous else "")
        + (" and its verification" if verify else "")
    )
    knob = f"lower [solver] n_pressure_modes (M={M}) or n_modes (N={N}), or [design] steps"
    if verify:
        knob += ", or set [design] verify = false"
    check_memory(what, mem, knob)
    check_work(what, flops, knob)
