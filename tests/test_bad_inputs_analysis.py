"""Bad arguments of the analysis layer (``plan``, ``sweep``): the error names each one.

Shared helpers, the case runner and the contract the cases check (exit 2, one line, no
traceback, no file written) are in ``tests/_bad_inputs.py``; ``python
tests/_bad_inputs.py`` prints the table of tests/README.md for every file.
"""

from __future__ import annotations

import numpy as np
import pytest
from _bad_inputs import (
    T5,
    _api_model,
    api_params,
    check_raises_naming_it,
)

API_CASES = [
    # ej.plan, ej.sweep
    (
        "plan-tolerance-negative",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, tolerance=-1.0),
        ValueError,
        "tolerance must be finite and > 0, got -1.0",
    ),
    (
        "plan-method-typo",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, method="closd"),
        ValueError,
        "method must be one of ('closed', 'lti', 'ode', 'pde', 'fd'), got 'closd' (did you mean 'closed'?)",
    ),
    (
        "plan-regime-typo",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, regime="visc"),
        ValueError,
        "regime must be one of ('inviscid', 'coupled', 'quasi-static'), got 'visc'",
    ),
    (
        "plan-n-modes-zero",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, n_modes=0),
        ValueError,
        "n_modes must be in [1, 5000], got 0",
    ),
    (
        "plan-n-pressure-modes-float",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, n_pressure_modes=2.5),
        TypeError,
        "n_pressure_modes must be an integer or None, got 2.5",
    ),
    (
        "sweep-fn-not-callable",
        lambda ej: ej.sweep(1.0, np.ones(3)),
        TypeError,
        "sweep: fn must be callable (one batch element -> result), got 1.0",
    ),
]


@pytest.mark.parametrize(("call", "kind", "expected"), api_params(API_CASES))
def test_bad_api_argument_raises_naming_it(call, kind, expected):
    """Every bad API argument raises the stated type; its first line names it and its range."""
    check_raises_naming_it(call, kind, expected)
