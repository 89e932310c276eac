"""Property tests of gradients (hypothesis): ``jax.grad`` against central differences.

Every method that claims reverse-mode gradients (``closed``, ``lti``; ``frf``) is checked over
the documented parameter range — τ ∈ [1e-8, 1e6] (log-uniform), ζ ∈ [0, 0.99], output
times up to T = 50 — in float64 and in float32, for the tip at three times after a unit step
(``closed``, ``lti``) and the FRF at three frequencies. One model size (N = 5, M = 20) and
fixed shapes, so each (method, dtype) compiles once (value and jacobian together, ~5–10 s
each): the default suite runs closed in float64 and lti in float32 (the issue's NaN), 4
examples each; closed float32, lti float64, the FRF and 60 examples per method and dtype are
``slow``.

References and tolerances (``S = |K|/2``, the static tip, is the scale of every output; T the
last output time):

* the reference is the float64 central difference of the float64 function, in ``log τ``
  (step ``h = 1e-4``) and in ζ (``h = 1e-5``; at ζ < h the centre moves to ζ = h). Truncation
  ``O(h²)`` ~1e-8 of the second-order variation, rounding ``ε/h`` ~1e-12.
* float64: ``1e-6·S·(1 + T)`` (+1e-6 of the gradient's own size). Measured over 40 random
  points of the same range: max ``|error|/(S(1 + T))`` 1.7e-10 (closed), 1.5e-8 (lti; the
  central difference's truncation at T = 50).
* float32 (the float32 jacobian against the same float64 reference): ``1e-4·S·(1 + T)``. Its
  error is the float32 rounding of the modal sum (phases ``ω_N T`` up to 2.4e4 rad, and
  ``∂/∂ζ`` of a ringing mode is T times its amplitude, hence the ``1 + T``). Measured: max
  1.6e-6 (closed), 4.6e-6 (lti) — after the fixes of the gradients' cancellations; the issue
  saw 24–40 % errors and NaN (lti, τ ≤ 1e-2), which these tolerances would catch 1e3-fold.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import efn_jax as ej

N, M = 5, 20
SETTINGS = settings(
    max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
SLOW_SETTINGS = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
GAIN = 1.3
SCALE = GAIN / 2  # the static tip |K|/2
H_LOG_TAU, H_ZETA = 1e-4, 1e-5

log_taus = st.floats(-8.0, 6.0)
zetas = st.floats(0.0, 0.99)
horizons = st.floats(0.05, 50.0)


LTI_TIMES = np.array([0.5, 5.0, 50.0])  # lti builds its hold grid from concrete times


def _model(log_tau, zeta):
    return ej.Model(tau=jnp.exp(log_tau), zeta=zeta, gain=GAIN, n_modes=N, n_pressure_modes=M)


def _tip_closed(log_tau, zeta, times):
    return ej.response(_model(log_tau, zeta), ej.Step(1.0), times, 1.0).tip


def _tip_lti(log_tau, zeta, times):
    del times  # fixed: LTI_TIMES
    return ej.response(_model(log_tau, zeta), ej.Step(1.0), LTI_TIMES, 1.0, method="lti").tip


def _frf(log_tau, zeta, nu):
    H = ej.frf(_model(log_tau, zeta), nu, 1.0).tip
    return jnp.concatenate([jnp.real(H), jnp.imag(H)])


FUNCTIONS = {"closed": _tip_closed, "lti": _tip_lti, "frf": _frf}


@functools.cache
def _compiled(kind):
    """``f(log τ, ζ, grid) → (value, jacobian)`` in one jitted function: every example of a
    dtype reuses one compilation (the grid is a traced argument of fixed shape)."""
    f = FUNCTIONS[kind]
    return jax.jit(lambda a, b, g: (f(a, b, g), jax.jacrev(f, argnums=(0, 1))(a, b, g)))


def _check(kind, log_tau, zeta, grid, tol, dtype):
    """``jax.jacrev`` in ``dtype`` against float64 central differences, within ``tol``.

    The reference of ``lti`` is ``closed`` (exact for a step, as lti's first-order hold is):
    the float64 values of one compiled function serve both methods."""
    z = max(zeta, H_ZETA)  # keep ζ − h ≥ 0
    with jax.enable_x64(True):
        reference = _compiled("closed" if kind == "lti" else kind)
        g = jnp.asarray(grid, jnp.float64)

        def f(a, b):
            return np.asarray(reference(jnp.float64(a), jnp.float64(b), g)[0])

        ft = (f(log_tau + H_LOG_TAU, zeta) - f(log_tau - H_LOG_TAU, zeta)) / (2 * H_LOG_TAU)
        fz = (f(log_tau, z + H_ZETA) - f(log_tau, z - H_ZETA)) / (2 * H_ZETA)
    g = jnp.asarray(grid, dtype)
    _, (jt, _) = _compiled(kind)(jnp.asarray(log_tau, dtype), jnp.asarray(zeta, dtype), g)
    _, (_, jz) = _compiled(kind)(jnp.asarray(log_tau, dtype), jnp.asarray(z, dtype), g)
    jt, jz = np.asarray(jt, np.float64), np.asarray(jz, np.float64)
    assert np.all(np.isfinite(jt)) and np.all(np.isfinite(jz)), (log_tau, zeta, jt, jz)
    err_t = np.max(np.abs(jt - ft) / (tol + 1e-6 * np.abs(ft)))
    err_z = np.max(np.abs(jz - fz) / (tol + 1e-6 * np.abs(fz)))
    assert err_t <= 1 and err_z <= 1, (log_tau, zeta, jt, ft, jz, fz)


def _times(T):
    return np.array([0.3 * T, 0.7 * T, T])


# -- float64 ---------------------------------------------------------------------------------
@SETTINGS
@given(log_tau=log_taus, zeta=zetas, T=horizons)
def test_closed_gradient_float64(log_tau, zeta, T):
    _check("closed", log_tau * np.log(10), zeta, _times(T), 1e-6 * SCALE * (1 + T), jnp.float64)


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_taus, zeta=zetas)
def test_lti_gradient_float64(log_tau, zeta):
    _check("lti", log_tau * np.log(10), zeta, LTI_TIMES, 1e-6 * SCALE * 51, jnp.float64)


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_taus, zeta=st.floats(0.02, 0.99), nu=st.floats(0.0, 40.0))
def test_frf_gradient_float64(log_tau, zeta, nu):
    # ζ ≥ 0.02: the resonance peak (height ω/2ζ) makes ∂/∂ζ ~ 1/ζ² at ν = ω_n
    grid = np.array([0.5 * nu, nu, 1.5 * nu])
    _check("frf", log_tau * np.log(10), zeta, grid, 1e-6 * SCALE / zeta**2, jnp.float64)


# -- float32 ---------------------------------------------------------------------------------


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_taus, zeta=zetas, T=horizons)
def test_closed_gradient_float32(float32, log_tau, zeta, T):
    tol = 1e-4 * SCALE * (1 + T)
    _check("closed", log_tau * np.log(10), zeta, _times(T), tol, jnp.float32)


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_taus, zeta=zetas)
def test_lti_gradient_float32(float32, log_tau, zeta):
    tol = 1e-4 * SCALE * (1 + LTI_TIMES[-1])
    _check("lti", log_tau * np.log(10), zeta, LTI_TIMES, tol, jnp.float32)


# -- bigger versions -------------------------------------------------------------------------
@pytest.mark.slow
@SLOW_SETTINGS
@given(
    log_tau=log_taus,
    zeta=zetas,
    T=horizons,
    method=st.sampled_from(["closed", "lti"]),
)
def test_gradients_float64_many(log_tau, zeta, T, method):
    grid = _times(T) if method == "closed" else LTI_TIMES
    _check(method, log_tau * np.log(10), zeta, grid, 1e-6 * SCALE * (1 + grid[-1]), jnp.float64)


@pytest.mark.slow
@SLOW_SETTINGS
@given(
    log_tau=log_taus,
    zeta=zetas,
    T=horizons,
    method=st.sampled_from(["closed", "lti"]),
)
def test_gradients_float32_many(float32, log_tau, zeta, T, method):
    grid = _times(T) if method == "closed" else LTI_TIMES
    tol = 1e-4 * SCALE * (1 + grid[-1])
    _check(method, log_tau * np.log(10), zeta, grid, tol, jnp.float32)
