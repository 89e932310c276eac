"""Property tests of gradients (hypothesis): ``jax.grad`` against central differences.

Every method that claims reverse-mode gradients (``closed``, ``lti``; ``frf``) is checked over
the documented parameter range — τ ∈ [1e-8, 1e6] (log-uniform), ζ ∈ [0, 0.99], output
times up to T = 50 — in float64 and in float32, for the tip at three times after a unit step
(``closed``, ``lti``) and the FRF at three frequencies. One model size (N = 5, M = 20) and
fixed shapes, so each (method, dtype) compiles once (about 5 s each: the default suite
runs closed and lti in both dtypes, 4 examples each; the FRF and 60 examples are ``slow``).

References and tolerances (``S = |K|/2``, the static tip, is the scale of every output):

* float64: central differences of the float64 function, in ``log τ`` (step ``h = 1e-4``) and
  in ζ (``h = 1e-5``, one-sided at ζ = 0 would be needed only below h: ζ is drawn ≥ 0 and
  the central step stays ≥ 0 by shifting the centre to h). Truncation ``O(h²) ≈ 1e-8``,
  rounding ``ε/h ≈ 1e-12``: tolerance ``1e-6·S`` per unit log τ or unit ζ, plus ``1e-6`` of
  the gradient's own size.
* float32: the float32 gradient against the same float64 central differences. Its error is
  the float32 rounding of the outputs propagated through the modal sum: the phases
  ``ω_N T`` (ω_5 ≈ 0.48e3, T ≤ 50, so ≤ 2.4e4 rad) carry ``ε₃₂ ω_N T ≈ 3e-3`` of rounding,
  and ``∂/∂ζ`` of a ringing mode is ``T`` times its amplitude. Tolerance
  ``2e-3·S·(1 + T)``: a tenth of the 24–40 % errors the issue reported, far above float32's
  own ``ε·ω_N T``.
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
    """``(value, jacobian)`` of ``f(log τ, ζ, grid)``, jitted: every example of a dtype reuses
    one compilation (the grid is a traced argument of fixed shape)."""
    f = FUNCTIONS[kind]
    return jax.jit(f), jax.jit(jax.jacrev(f, argnums=(0, 1)))


def _check(kind, log_tau, zeta, grid, tol, dtype):
    """``jax.jacrev`` in ``dtype`` against float64 central differences, within ``tol``."""
    value, jacobian = _compiled(kind)
    z = max(zeta, H_ZETA)  # keep ζ − h ≥ 0
    with jax.enable_x64(True):
        g = jnp.asarray(grid, jnp.float64)

        def f(a, b):
            return np.asarray(value(jnp.float64(a), jnp.float64(b), g))

        ft = (f(log_tau + H_LOG_TAU, zeta) - f(log_tau - H_LOG_TAU, zeta)) / (2 * H_LOG_TAU)
        fz = (f(log_tau, z + H_ZETA) - f(log_tau, z - H_ZETA)) / (2 * H_ZETA)
    g = jnp.asarray(grid, dtype)
    jt, _ = jacobian(jnp.asarray(log_tau, dtype), jnp.asarray(zeta, dtype), g)
    _, jz = jacobian(jnp.asarray(log_tau, dtype), jnp.asarray(z, dtype), g)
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
    _check("closed", log_tau * np.log(10), zeta, _times(T), 1e-6 * SCALE, jnp.float64)


@SETTINGS
@given(log_tau=log_taus, zeta=zetas)
def test_lti_gradient_float64(log_tau, zeta):
    _check("lti", log_tau * np.log(10), zeta, LTI_TIMES, 1e-6 * SCALE, jnp.float64)


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_taus, zeta=st.floats(0.02, 0.99), nu=st.floats(0.0, 40.0))
def test_frf_gradient_float64(log_tau, zeta, nu):
    # ζ ≥ 0.02: the resonance peak (height ω/2ζ) makes ∂/∂ζ ~ 1/ζ² at ν = ω_n
    grid = np.array([0.5 * nu, nu, 1.5 * nu])
    _check("frf", log_tau * np.log(10), zeta, grid, 1e-6 * SCALE / zeta**2, jnp.float64)


# -- float32 ---------------------------------------------------------------------------------


@SETTINGS
@given(log_tau=log_taus, zeta=zetas, T=horizons)
def test_closed_gradient_float32(float32, log_tau, zeta, T):
    tol = 2e-3 * SCALE * (1 + T)
    _check("closed", log_tau * np.log(10), zeta, _times(T), tol, jnp.float32)


@SETTINGS
@given(log_tau=log_taus, zeta=zetas)
def test_lti_gradient_float32(float32, log_tau, zeta):
    tol = 2e-3 * SCALE * (1 + LTI_TIMES[-1])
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
    _check(method, log_tau * np.log(10), zeta, grid, 1e-6 * SCALE, jnp.float64)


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
    tol = 2e-3 * SCALE * (1 + grid[-1])
    _check(method, log_tau * np.log(10), zeta, grid, tol, jnp.float32)
