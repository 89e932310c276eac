"""Property-based tests at the extremes (hypothesis).

τ ∈ [1e-8, 1e6] (log-uniform), ζ ∈ [0, 0.99], T ∈ [0, 1e4], mode numbers up to 2000, float64
and float32. References are identities of the model, not other code paths:

* ``D(X, 0) = 0`` from rest (``−K I₂[Φ] P̄`` for the release, which starts pressurised);
* the steady state ``−K I₂[Φ] P̄`` once both the beam (``ζT ≫ 1``) and the channel
  (``T/τ ≫ 1``) have settled — exact for any truncation, since the mode-acceleration split
  keeps the quasi-static part whole;
* the FRF at ``ν → 0`` is the static value, to ``O(ν(τ + ζ + 1/ω₁²·ν))``;
* clamped-free boundary conditions of ``Ψ_n`` and the asymptote ``α_n → (2n − 1)π/2``.

Model sizes are small (N = 6, M = 32) and shapes are fixed so each dtype compiles once.
"""

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import efn_jax as ej
from efn_jax._solvers._closed import _closed

SETTINGS = settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
N, M = 6, 32
X = np.array([0.0, 0.5, 1.0])

log_tau = st.floats(-8.0, 6.0)
zetas = st.floats(0.0, 0.99)
horizons = st.floats(0.0, 1e4)
inlet_kinds = st.sampled_from(["step", "smoothed", "sine", "release"])


def _inlet(kind, amplitude=1.0):
    return {
        "step": ej.Step(amplitude),
        "smoothed": ej.SmoothedStep(amplitude, 0.3),
        "sine": ej.Sine(amplitude, 2.0),
        "release": ej.Release(amplitude),
    }[kind]


def _model(tau, zeta, gain=1.0, layout=None):
    return ej.Model(
        tau=tau,
        zeta=zeta,
        gain=gain,
        layout=layout or ej.Uniform(1.0),
        n_modes=N,
        n_pressure_modes=M,
    )


def _times(horizon):
    return np.linspace(0.0, horizon, 5)


# -- modes ---------------------------------------------------------------------------------
@SETTINGS
@given(n=st.integers(1, 2000))
def test_eigenvalues_finite_increasing_asymptotic(n):
    alpha = np.asarray(ej.cantilever_eigenvalues(n))
    assert np.all(np.isfinite(alpha)) and np.all(np.diff(alpha) > 0)
    k = np.arange(1, n + 1)
    # α_n − (2n−1)π/2 = δ with |δ| ≈ 2e^{−α}: below 0.31 for n = 1, tiny beyond.
    assert np.all(np.abs(alpha - (2 * k - 1) * np.pi / 2) < 0.31)
    assert np.all(np.abs(alpha[k > 12] - ((2 * k - 1) * np.pi / 2)[k > 12]) < 1e-12 * alpha[k > 12])


# ej.mode_shape compiled as one program per n: run eagerly, each of its primitives compiles on
# its own for every new n that hypothesis draws. The same function and values.
_mode_shapes = jax.jit(ej.mode_shape, static_argnums=(1, 2))


@functools.partial(jax.jit, static_argnums=1)
def _last_mode_derivatives(X, n):
    """``Ψ_n^{(k)}(X)`` of the last mode, k = 0 … 3, shape ``(4,) + X.shape``."""
    return jnp.stack([ej.mode_shape(X, n, derivative=k)[:, -1] for k in range(4)])


@pytest.mark.slow
@SETTINGS
@given(n=st.integers(1, 2000))
def test_mode_shape_boundary_conditions(n):
    alpha = float(ej.cantilever_eigenvalues(n)[-1])
    ends = jnp.array([0.0, 1.0])
    shapes = list(np.asarray(_last_mode_derivatives(ends, n)))
    assert all(np.all(np.isfinite(s)) for s in shapes)
    # value scale α^k; float64 rounding of αX costs ~αε relative
    tol = 1e-12 * alpha
    assert abs(shapes[0][0]) < tol and abs(shapes[1][0]) < tol * alpha
    assert abs(shapes[2][1]) < tol * alpha**2 and abs(shapes[3][1]) < tol * alpha**3
    assert abs(abs(shapes[0][1]) - 2.0) < tol


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@pytest.mark.slow
@given(n=st.integers(1, 2000), x=st.floats(0.0, 1.0))
def test_mode_shape_float32_finite_bounded(float32, n, x):
    values = np.asarray(_mode_shapes(jnp.asarray([x], jnp.float32), n))
    assert values.dtype == np.float32
    assert np.all(np.isfinite(values)) and np.all(np.abs(values) < 2.5)


# -- time responses ------------------------------------------------------------------------
def _check_response(tau, zeta, horizon, kind, rtol_zero):
    model = _model(tau, zeta)
    inlet = _inlet(kind)
    r = ej.response(model, inlet, _times(horizon), X)
    for field in (r.deflection, r.elastic, r.quasi_static, r.pressure):
        assert np.all(np.isfinite(np.asarray(field))), (tau, zeta, horizon, kind)
    d0 = np.asarray(r.deflection[0])
    expected = np.asarray(model.static_deflection(X)) * (1.0 if kind == "release" else 0.0)
    np.testing.assert_allclose(d0, expected, atol=rtol_zero)


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_tau, zeta=zetas, horizon=horizons, kind=inlet_kinds)
def test_response_finite_and_at_rest_float64(log_tau, zeta, horizon, kind):
    _check_response(10.0**log_tau, zeta, horizon, kind, 1e-12)


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_tau, zeta=zetas, horizon=horizons, kind=inlet_kinds)
def test_response_finite_and_at_rest_float32(float32, log_tau, zeta, horizon, kind):
    _check_response(10.0**log_tau, zeta, horizon, kind, 1e-5)


@SETTINGS
@given(
    log_tau=st.floats(-8.0, 2.0),
    zeta=st.floats(0.05, 0.99),
    kind=st.sampled_from(["step", "smoothed"]),
)
@pytest.mark.slow
def test_steady_state(log_tau, zeta, kind):
    tau = 10.0**log_tau
    T_end = 1e4
    assume(zeta * T_end > 60 and 2.4 * T_end / tau > 60)
    model = _model(tau, zeta, gain=1.7)
    r = ej.response(model, _inlet(kind, 0.3), np.array([0.0, T_end]), X)
    np.testing.assert_allclose(
        np.asarray(r.deflection[-1]), 0.3 * np.asarray(model.static_deflection(X)), atol=1e-10
    )


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_tau, zeta=zetas)
def test_frf_tends_to_static(log_tau, zeta):
    tau = 10.0**log_tau
    model = _model(tau, zeta)
    nu = 1e-9 / max(tau, 1.0)
    f = ej.frf(model, np.array([0.0, nu]), X)
    static = np.asarray(model.static_deflection(X))
    assert np.all(np.isfinite(np.asarray(f.deflection)))
    np.testing.assert_allclose(np.asarray(f.deflection[0]), static, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.asarray(f.deflection[1]), static, rtol=1e-7, atol=1e-12)


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_tau, zeta=zetas)
def test_frf_tends_to_static_float32(float32, log_tau, zeta):
    model = _model(10.0**log_tau, zeta)
    f = ej.frf(model, np.array([0.0, 1e-6]), X)
    static = np.asarray(model.static_deflection(X))
    assert np.all(np.isfinite(np.asarray(f.deflection)))
    np.testing.assert_allclose(np.asarray(f.deflection[0]), static, rtol=1e-4, atol=1e-6)


# -- gradients -----------------------------------------------------------------------------
def _tip_grad(tau, zeta, gain, T, kind):
    T = jnp.asarray([T])
    Xj = jnp.ones(1)
    inlet = _inlet(kind)

    def tip(params):
        t, z, k = params
        return _closed(_model(t, z, k), inlet, T, Xj).tip[0]

    return jax.grad(tip)(jnp.asarray([tau, zeta, gain], dtype=jnp.result_type(float)))


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_tau, zeta=zetas, T=horizons, kind=inlet_kinds)
def test_gradients_finite_float64(log_tau, zeta, T, kind):
    g = np.asarray(_tip_grad(10.0**log_tau, zeta, 1.3, T, kind))
    assert np.all(np.isfinite(g)), (log_tau, zeta, T, kind, g)


@pytest.mark.slow
@SETTINGS
@given(log_tau=log_tau, zeta=zetas, T=horizons, kind=inlet_kinds)
def test_gradients_finite_float32(float32, log_tau, zeta, T, kind):
    g = np.asarray(_tip_grad(10.0**log_tau, zeta, 1.3, T, kind))
    assert np.all(np.isfinite(g)), (log_tau, zeta, T, kind, g)


# -- regressions ----------------------------------------------------------------------------
@pytest.mark.slow
def test_large_pressure_mode_count_resolved_by_quadrature():
    # Regression: a fixed 64-panel rule aliased sin(β_m X_f) for m ≳ 500; the default panel
    # count now grows with M.
    coarse = ej.Model(tau=1.0, zeta=0.1, n_modes=2, n_pressure_modes=2000)
    fine = ej.Model(tau=1.0, zeta=0.1, n_modes=2, n_pressure_modes=2000, n_panels=512)
    # The same Model.coupling, compiled (one program per rule) rather than op by op.
    coupling_j = eqx.filter_jit(lambda model: model.coupling().j)
    j_c, j_f = np.asarray(coupling_j(coarse)), np.asarray(coupling_j(fine))
    np.testing.assert_allclose(j_c[:, -1], j_f[:, -1], rtol=1e-6)
