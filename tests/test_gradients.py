"""Property tests of gradients (hypothesis): ``jax.grad`` against central differences.

Every method that claims reverse-mode gradients (``closed``, ``lti``; ``frf``; and, at the
end of the file, ``fd``, ``ode``, ``pde``) is checked over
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

fd, ode, pde (all slow, 2 examples each; their compilations, 20–50 s, are the cost): the
weighted tip ``w·tip(T)`` at T = 0.5, 1, 2 (w = 1, −0.5, 2; one reverse pass), N = 5, M = 20.

* fd (n_grid = 8, 256 explicit steps): the reference is fd's own central differences (its
  step grid depends on T only, so fd is smooth in τ and ζ); τ over the whole range. float64
  ``1e-6·ΣwS(1 + T)`` (measured ≤ 2.7e-4 of it); float32 ``1e-4·ΣwS(1 + T)``, the float32
  rounding accumulated over the steps (measured ≤ 0.38 of it, at ∂/∂ζ).
* ode (tsit5, rtol 1e-10): the reference is closed (the same modal system, exact);
  ``1e-8·ΣwS(1 + T)`` (measured ≤ 4e-3 of it). τ ≥ 1e-3, for cost: one value and gradient
  at τ = 1e-8 took 39 s here (the stiff pressure modes' implicit solve).
* pde (n_grid = 8, rtol 1e-10): its own central differences with h = 1e-3 (truncation
  ~1e-6, step-selection jitter ~rtol/h = 1e-7); ``1e-5·ΣwS(1 + T)`` (measured ≤ 0.02 of it).
  τ ≥ 1e-3, for cost, as for ode.

No float32 property for ode/pde: diffrax at float32's reachable rtol (≳ 1e-5) tests the
solver's tolerance, not rounding.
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


#: fd, ode and pde build their step grids from concrete times, so (like lti) their times are
#: fixed; T ≤ 2 keeps fd at ≤ 256 explicit steps (n_grid = 8) and the diffrax solves short.
STEPPED_TIMES = np.array([0.5, 1.0, 2.0])
#: Solver options. ode: tsit5 (its reverse pass compiles in half the time of dopri8's) at
#: rtol 1e-10; pde: 8 channel intervals, rtol 1e-10, so that its own central differences
#: (the pde's reference, below) are not polluted by step-selection jitter (~rtol/h = 1e-7).
FD_OPTIONS = {"n_grid": 8}
ODE_OPTIONS = {"solver": "tsit5", "rtol": 1e-10, "atol": 1e-12}
PDE_OPTIONS = {"n_grid": 8, "rtol": 1e-10, "atol": 1e-12}


def _stepped(method, options):
    def tip(log_tau, zeta, times):
        del times  # fixed: STEPPED_TIMES
        model = _model(log_tau, zeta)
        return ej.response(model, ej.Step(1.0), STEPPED_TIMES, 1.0, method=method, **options).tip

    return tip


FUNCTIONS = {
    "closed": _tip_closed,
    "lti": _tip_lti,
    "frf": _frf,
    "fd": _stepped("fd", FD_OPTIONS),
    "ode": _stepped("ode", ODE_OPTIONS),
    "pde": _stepped("pde", PDE_OPTIONS),
}
#: The function whose float64 central differences are the reference: closed is exact for lti
#: (first-order hold of a step) and ode (the same modal system, integrated exactly); fd and
#: pde discretise space, so their reference is their own central differences (fd's fixed
#: step grid makes it a smooth function of τ and ζ).
REFERENCE = {"lti": "closed", "ode": "closed"}


@functools.cache
def _compiled(kind):
    """``f(log τ, ζ, grid) → (value, jacobian)`` in one jitted function: every example of a
    dtype reuses one compilation (the grid is a traced argument of fixed shape)."""
    f = FUNCTIONS[kind]
    return jax.jit(lambda a, b, g: (f(a, b, g), jax.jacrev(f, argnums=(0, 1))(a, b, g)))


def _check(kind, log_tau, zeta, grid, tol, dtype, h=(H_LOG_TAU, H_ZETA)):
    """``jax.jacrev`` in ``dtype`` against float64 central differences, within ``tol``.

    The reference of ``lti`` and ``ode`` is ``closed`` (:data:`REFERENCE`): the float64
    values of one compiled function serve several methods. ``h``: the steps in ``log τ``, ζ."""
    h_tau, h_zeta = h
    z = max(zeta, h_zeta)  # keep ζ − h ≥ 0
    with jax.enable_x64(True):
        reference = _compiled(REFERENCE.get(kind, kind))
        g = jnp.asarray(grid, jnp.float64)

        def f(a, b):
            return np.asarray(reference(jnp.float64(a), jnp.float64(b), g)[0])

        ft = (f(log_tau + h_tau, zeta) - f(log_tau - h_tau, zeta)) / (2 * h_tau)
        fz = (f(log_tau, z + h_zeta) - f(log_tau, z - h_zeta)) / (2 * h_zeta)
    g = jnp.asarray(grid, dtype)
    _, (jt, _) = _compiled(kind)(jnp.asarray(log_tau, dtype), jnp.asarray(zeta, dtype), g)
    _, (_, jz) = _compiled(kind)(jnp.asarray(log_tau, dtype), jnp.asarray(z, dtype), g)
    jt, jz = np.asarray(jt, np.float64), np.asarray(jz, np.float64)
    assert np.all(np.isfinite(jt)) and np.all(np.isfinite(jz)), (log_tau, zeta, jt, jz)
    err_t = np.max(np.abs(jt - ft) / (tol + 1e-6 * np.abs(ft)))
    err_z = np.max(np.abs(jz - fz) / (tol + 1e-6 * np.abs(fz)))
    print(f"{kind} {jnp.dtype(dtype).name}: |error|/tol = {err_t:.2e} (log τ), {err_z:.2e} (ζ)")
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


# -- the FRF in float32; fd, ode, pde (session 6) ---------------------------------------------
@pytest.mark.slow
@SETTINGS
@given(log_tau=log_taus, zeta=st.floats(0.02, 0.99), nu=st.floats(0.0, 40.0))
def test_frf_gradient_float32(float32, log_tau, zeta, nu):
    # as test_frf_gradient_float64, at float32's 1e-4 (the modal sum's rounding)
    grid = np.array([0.5 * nu, nu, 1.5 * nu])
    _check("frf", log_tau * np.log(10), zeta, grid, 1e-4 * SCALE / zeta**2, jnp.float32)


#: Weights of the three tips in the scalar checked for fd, ode and pde: one reverse pass
#: (``jax.grad``) instead of a Jacobian's three, which is what their compile time grows with.
WEIGHTS = np.array([1.0, -0.5, 2.0])


@functools.cache
def _stepped_compiled(kind):
    """``(value(log τ, ζ), grad(log τ, ζ))`` of the weighted tip: two jitted functions, so
    the central differences of the reference run the forward solve only."""
    f = FUNCTIONS[kind]

    def scalar(a, b):
        return jnp.sum(jnp.asarray(WEIGHTS, a.dtype) * f(a, b, None))

    return jax.jit(scalar), jax.jit(jax.grad(scalar, argnums=(0, 1)))


def _check_stepped(kind, log_tau, zeta, tol, dtype, h=(H_LOG_TAU, H_ZETA)):
    """``jax.grad`` of the weighted tip in ``dtype`` against float64 central differences of
    :data:`REFERENCE`'s function (closed for ode, the method itself for fd and pde)."""
    h_tau, h_zeta = h
    z = max(zeta, h_zeta)
    with jax.enable_x64(True):
        if kind in REFERENCE:  # closed: its compiled value-and-jacobian, weighted
            ref = _compiled(REFERENCE[kind])
            g = jnp.asarray(STEPPED_TIMES)

            def f(a, b):
                return float(WEIGHTS @ np.asarray(ref(jnp.float64(a), jnp.float64(b), g)[0]))
        else:
            value = _stepped_compiled(kind)[0]

            def f(a, b):
                return float(value(jnp.float64(a), jnp.float64(b)))

        ft = (f(log_tau + h_tau, zeta) - f(log_tau - h_tau, zeta)) / (2 * h_tau)
        fz = (f(log_tau, z + h_zeta) - f(log_tau, z - h_zeta)) / (2 * h_zeta)
    grad = _stepped_compiled(kind)[1]
    jt, _ = grad(jnp.asarray(log_tau, dtype), jnp.asarray(zeta, dtype))
    _, jz = grad(jnp.asarray(log_tau, dtype), jnp.asarray(z, dtype))
    jt, jz = float(jt), float(jz)
    assert np.isfinite(jt) and np.isfinite(jz), (log_tau, zeta, jt, jz)
    err_t = abs(jt - ft) / (tol + 1e-6 * abs(ft))
    err_z = abs(jz - fz) / (tol + 1e-6 * abs(fz))
    print(f"{kind} {jnp.dtype(dtype).name}: |error|/tol = {err_t:.2e} (log τ), {err_z:.2e} (ζ)")
    assert err_t <= 1 and err_z <= 1, (log_tau, zeta, jt, ft, jz, fz)


STEPPED_SETTINGS = settings(
    max_examples=2, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
#: The scale of the weighted tip: Σ|w|·S.
W_SCALE = float(np.sum(np.abs(WEIGHTS))) * SCALE


@pytest.mark.slow
@STEPPED_SETTINGS
@given(log_tau=log_taus, zeta=zetas)
def test_fd_gradient_float64(log_tau, zeta):
    """fd (custom JVP through its step loop) against its own central differences: the same
    tolerance as closed, 1e-6·S(1 + T)."""
    tol = 1e-6 * W_SCALE * (1 + STEPPED_TIMES[-1])
    _check_stepped("fd", log_tau * np.log(10), zeta, tol, jnp.float64)


@pytest.mark.slow
@STEPPED_SETTINGS
@given(log_tau=log_taus, zeta=zetas)
def test_fd_gradient_float32(float32, log_tau, zeta):
    """float32 fd (n_grid = 8, T ≤ 2: 256 steps, which fd accepts in float32) against the
    float64 central differences: 1e-4·S(1 + T), float32 rounding accumulated over the steps."""
    tol = 1e-4 * W_SCALE * (1 + STEPPED_TIMES[-1])
    _check_stepped("fd", log_tau * np.log(10), zeta, tol, jnp.float32)


@pytest.mark.slow
@STEPPED_SETTINGS
@given(log_tau=st.floats(-3.0, 6.0), zeta=zetas)
def test_ode_gradient_float64(log_tau, zeta):
    """ode (diffrax, checkpointed adjoint) against central differences of closed (exact for
    the same system): 1e-8·S(1 + T), 100× the solve's error at rtol 1e-10 (measured ≤ 4e-11)."""
    tol = 1e-8 * W_SCALE * (1 + STEPPED_TIMES[-1])
    _check_stepped("ode", log_tau * np.log(10), zeta, tol, jnp.float64)


@pytest.mark.slow
@STEPPED_SETTINGS
@given(log_tau=st.floats(-3.0, 6.0), zeta=zetas)
def test_pde_gradient_float64(log_tau, zeta):
    """pde against its own central differences (step 1e-3 in log τ and ζ: truncation ~1e-6,
    step-selection jitter ~rtol/h = 1e-7): 1e-5·S(1 + T)."""
    tol = 1e-5 * W_SCALE * (1 + STEPPED_TIMES[-1])
    _check_stepped("pde", log_tau * np.log(10), zeta, tol, jnp.float64, h=(1e-3, 1e-3))
