"""Bad arguments of the solvers: the error names the parameter, its value and the range.

``response``, ``frf``, ``pressure``, ``modal_excitation``, ``leakage``, ``prepare``,
``Model.coupling``, their method options and resource guards, and the run-time checks under
the user's own ``jax.jit`` / ``jax.vmap`` / ``eqx.filter_jit``.

Shared helpers, the case runner and the contract the cases check (exit 2, one line, no
traceback, no file written) are in ``tests/_bad_inputs.py``; ``python
tests/_bad_inputs.py`` prints the table of tests/README.md for every file.
"""

from __future__ import annotations

import numpy as np
import pytest
from _bad_inputs import (
    BIG,
    INF,
    NAN,
    T5,
    TAU_LINE,
    ResourceError,
    _api_model,
    _run_time_error,
    api_params,
    check_raises_naming_it,
)

API_CASES = [
    # ej.response
    (
        "response-method-typo",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, method="closd"),
        ValueError,
        "method must be one of ('closed', 'lti', 'ode', 'pde', 'fd'), got 'closd'",
    ),
    (
        "response-T-decreasing",
        lambda ej: ej.response(_api_model(), ej.Step(), [0.0, 2.0, 1.0]),
        ValueError,
        "T must be non-decreasing",
    ),
    (
        "response-T-nan",
        lambda ej: ej.response(_api_model(), ej.Step(), [0.0, NAN]),
        ValueError,
        "T must be finite; entry 1",
    ),
    (
        "response-T-negative",
        lambda ej: ej.response(_api_model(), ej.Step(), [-1.0, 1.0]),
        ValueError,
        "T must be >= 0 (the inlet starts at T = 0), got -1.0",
    ),
    (
        "response-X-above-1",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, X=2.0),
        ValueError,
        "X must be finite and in [0.0, 1.0], got [2.0]",
    ),
    (
        "response-inlet-not-inlet",
        lambda ej: ej.response(_api_model(), 1.0, T5),
        TypeError,
        "inlet must be an efn_jax inlet (Step, Sine, ...), got 1.0",
    ),
    (
        "response-model-not-model",
        lambda ej: ej.response("m", ej.Step(), T5),
        TypeError,
        "model must be an efn_jax.Model or PreparedModel, got str",
    ),
    (
        "response-field-typo",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, fields=("deflecton",)),
        ValueError,
        "fields must be a non-empty subset of ('deflection', 'elastic', 'quasi_static', 'pressure'), got ('deflecton',)",
    ),
    (
        "response-option-typo",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, method="lti", max_stp=0.1),
        TypeError,
        "method='lti' got unknown options ['max_stp']",
    ),
    (
        "response-max-step-negative",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, method="lti", max_step=-1.0),
        ValueError,
        "max_step must be finite and in (0.0, inf), got -1.0",
    ),
    (
        "response-closed-bump",
        lambda ej: ej.response(_api_model(), ej.Bump(), T5, method="closed"),
        ValueError,
        "method='closed' needs an inlet that is a sum of exponentials",
    ),
    # ej.frf, ej.pressure, ej.modal_excitation, ej.leakage, ej.prepare, Model.coupling
    (
        "frf-nu-negative",
        lambda ej: ej.frf(_api_model(), [-1.0, 1.0]),
        ValueError,
        "nu must be finite and in [0.0, inf), got [-1.0, 1.0]",
    ),
    (
        "frf-nu-nan",
        lambda ej: ej.frf(_api_model(), [NAN]),
        ValueError,
        "nu must be finite and in [0.0, inf), got [nan]",
    ),
    (
        "frf-pressure-typo",
        lambda ej: ej.frf(_api_model(), [1.0], pressure="exakt"),
        ValueError,
        "pressure must be one of ('modal', 'exact'), got 'exakt'",
    ),
    (
        "frf-field-typo",
        lambda ej: ej.frf(_api_model(), [1.0], fields=("modl",)),
        ValueError,
        "fields must be a non-empty subset of ('deflection', 'elastic', 'quasi_static', 'pressure', 'modal'), got ('modl',)",
    ),
    (
        "frf-X-negative",
        lambda ej: ej.frf(_api_model(), [1.0], X=-0.5),
        ValueError,
        "X must be finite and in [0.0, 1.0], got [-0.5]",
    ),
    (
        "pressure-X-above-1",
        lambda ej: ej.pressure(_api_model(), ej.Step(), T5, X=1.5),
        ValueError,
        "X must be finite and in [0.0, 1.0], got [1.5]",
    ),
    (
        "pressure-T-nan",
        lambda ej: ej.pressure(_api_model(), ej.Step(), [0.0, NAN]),
        ValueError,
        "T must be finite; entry 1",
    ),
    (
        "pressure-inlet-string",
        lambda ej: ej.pressure(_api_model(), "step", T5),
        TypeError,
        "inlet must be an efn_jax inlet (Step, Sine, ...), got 'step'",
    ),
    (
        "modal-excitation-nu-negative",
        lambda ej: ej.modal_excitation(_api_model(), -1.0),
        ValueError,
        "nu must be finite and in [0.0, inf), got [-1.0]",
    ),
    (
        "modal-excitation-nu-nan",
        lambda ej: ej.modal_excitation(_api_model(), NAN),
        ValueError,
        "nu must be finite and in [0.0, inf), got [nan]",
    ),
    (
        "modal-excitation-model-string",
        lambda ej: ej.modal_excitation("m", 1.0),
        TypeError,
        "model must be an efn_jax.Model or PreparedModel, got str",
    ),
    (
        "leakage-mode-zero",
        lambda ej: ej.leakage(_api_model(), 0),
        ValueError,
        "mode must be an integer >= 1, got 0",
    ),
    (
        "leakage-band-reversed",
        lambda ej: ej.leakage(_api_model(), 2, band=(50.0, 10.0)),
        ValueError,
        "band must be (lo, hi) with 0 <= lo < hi, got (50.0, 10.0)",
    ),
    (
        "prepare-X-above-1",
        lambda ej: ej.prepare(_api_model(), X=2.0),
        ValueError,
        "X must be finite and in [0.0, 1.0], got [2.0]",
    ),
    (
        "prepare-field-typo",
        lambda ej: ej.prepare(_api_model(), fields=("deflecton",)),
        ValueError,
        "got ('deflecton',)",
    ),
    # resource guards of the entry points that had none (efn_jax._core._resources)
    (
        "prepare-M-1e5",
        lambda ej: ej.prepare(ej.Model(n_modes=20, **BIG), X=np.linspace(0, 1, 2000)),
        ResourceError,
        "prepare with N=20, M=100000 (628320 quadrature nodes) at 2000 points would need about",
    ),
    (
        "coupling-M-1e5",
        lambda ej: ej.Model(n_modes=2000, **BIG).coupling(),
        ResourceError,
        "Model.coupling with N=2000, M=100000 (628320 quadrature nodes) would need about",
    ),
    (
        "pressure-1e6-times",
        lambda ej: ej.pressure(
            ej.Model(n_modes=20, **BIG),
            ej.Step(),
            np.linspace(0, 1, 10**6),
            X=np.linspace(0, 1, 100),
        ),
        ResourceError,
        "pressure at 1e+06 times and 100 points would need about",
    ),
    (
        "modal-excitation-M-1e5",
        lambda ej: ej.modal_excitation(ej.Model(n_modes=2000, **BIG), np.linspace(0, 10, 10**5)),
        ResourceError,
        "modal_excitation with N=2000, M=100000 at 1e+05 frequencies would need about",
    ),
]


@pytest.mark.parametrize(("call", "kind", "expected"), api_params(API_CASES))
def test_bad_api_argument_raises_naming_it(call, kind, expected):
    """Every bad API argument raises the stated type; its first line names it and its range."""
    check_raises_naming_it(call, kind, expected)


@pytest.mark.slow
def test_jit_response_with_a_negative_tau_fails_naming_it():
    """Under ``jax.jit`` the whole response (not only ``Model.checked``) fails with the name."""
    import jax

    import efn_jax as ej

    def tip(t):
        model = ej.Model(tau=t, zeta=0.1, n_modes=4, n_pressure_modes=8)
        return ej.response(model, ej.Bump(1.0, 0.5), T5, method="lti").tip

    with pytest.raises(Exception, match=r"Model\.tau must be finite and in \(0\.0, inf\), got"):
        jax.jit(tip)(-1.0)
    with pytest.raises(Exception, match=r"Bump\.width must be finite"):
        jax.jit(lambda w: ej.response(_api_model(), ej.Bump(1.0, w), T5, method="lti").tip)(-1.0)


@pytest.mark.slow
def test_ode_under_jvp_says_it_is_reverse_mode_only():
    """``method='ode'`` (diffrax, checkpointed adjoint) has no forward mode: a clear error."""
    import jax

    import efn_jax as ej

    def tip(tau):
        model = ej.Model(tau=tau, zeta=0.2, n_modes=4, n_pressure_modes=8)
        return ej.response(model, ej.SmoothedStep(1.0, 0.5), T5, method="ode").tip[-1]

    with pytest.raises(TypeError, match=r"method='ode' supports reverse-mode derivatives only"):
        jax.jvp(tip, (0.5,), (1.0,))


# -- run-time checks under the user's own jax.jit: one line (issue 12, session 6) -------------
JIT_LINES = [
    # (id, wrapper, arguments, the one line); "jit" shares one compilation
    ("response-tau-negative", "jit", (-1.0, 0.1), TAU_LINE),
    ("response-zeta-1.5", "jit", (0.1, 1.5),
     "Model.zeta must be finite and in [0.0, 1.0), got a value >= 1.0 (traced)"),
    ("response-tau-nan", "jit", (NAN, 0.1),
     "Model.tau must be finite and in (0.0, inf), got NaN (traced)"),
    ("response-zeta-inf", "jit", (0.1, INF),
     "Model.zeta must be finite and in [0.0, 1.0), got inf (traced)"),
    pytest.param("frf-zeta-negative-vmap", "jit-vmap", ([0.1, -0.5],),
     "Model.zeta must be finite and in [0.0, 1.0), got a value < 0.0 (traced)",
     marks=pytest.mark.slow),
    pytest.param("response-tau-negative-filter-jit", "filter_jit", (-1.0, 0.1), TAU_LINE,
     marks=pytest.mark.slow),
]  # fmt: skip


@pytest.mark.parametrize(
    ("wrapper", "values", "line"),
    [
        pytest.param(*c.values[1:], id=c.values[0], marks=c.marks)
        if hasattr(c, "marks")
        else pytest.param(*c[1:], id=c[0])
        for c in JIT_LINES
    ],
)
def test_jit_error_is_one_line_naming_parameter_value_and_range(wrapper, values, line):
    """An invalid traced value under the user's own ``jax.jit`` (or vmap, or
    ``eqx.filter_jit``) fails at run time; :func:`efn_jax.error_line` returns exactly the
    check's one line (parameter, what is wrong with the value, allowed range).

    The error's own first line is jaxlib's (``INTERNAL: CpuCallback error calling callback:
    Traceback …``) or equinox's (a stack banner); no library can set it, hence the helper and
    the CLI's mapping (below)."""
    import efn_jax as ej

    error = _run_time_error(wrapper, *values)
    assert line in str(error)
    assert ej.error_line(error) == line
    assert "\n" not in line and "np.float64" not in line


def test_error_line_is_none_for_other_errors():
    import efn_jax as ej

    assert ej.error_line(RuntimeError("INTERNAL: something else")) is None
    assert ej.error_line(ValueError("Model.tau must be finite")) is None  # not a traced check
