"""Tests of the appendix finite-difference scheme (efn_jax._solvers._fd).

Reference: the exact modal ``closed`` response with M = 1000 pressure modes (its pressure
truncation is far below the FD errors). Tolerances are ~2x the errors measured when the tests
were written (tip deflection, max over T in [0, 20], uniform layout, ζ = 0.11, K = 1; the steady
tip is −0.5):

| τ | n_grid 32 | 64 | 128 | 256 | observed orders |
| --- | --- | --- | --- | --- | --- |
| 1e-4 | 1.12e-2 | 3.73e-3 | 1.82e-3 | 8.67e-4 | 1.58, 1.04, 1.07 |
| 1e-2 | 1.19e-2 | 3.49e-3 | 1.28e-3 | 6.72e-4 | 1.77, 1.45, 0.93 |
| 1 | 4.64e-3 | 2.63e-3 | 8.82e-4 | 3.95e-4 | 0.82, 1.58, 1.16 |
| 100 | 1.53e-3 | 6.94e-4 | 2.04e-4 | 7.27e-5 | 1.14, 1.76, 1.49 |

A smoothed step (δ = 0.5) converges at order 2 (9.4e-3, 2.1e-3, 4.4e-4 at 16/32/64), and so do
the discrete natural frequencies (3.5044, 3.5131, 3.5153 → α₁² = 3.5160).

A step excites every beam mode with amplitude ~α_n⁻³; the grid's relative frequency error
O((α_n ΔX)²) accumulates in phase over T, and summing the modes whose phase error has reached
O(1) gives an error ~ΔX·√T: the observed order of a step response is between 1 and 2 however
good the stencil. A smooth inlet is not affected and shows order 2.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej

T_CONV = np.linspace(0.0, 20.0, 21)
TAUS = (1e-4, 1e-2, 1.0, 100.0)
# (τ, n_grid) -> max |tip error| asserted on T_CONV (about 2x measured; see module docstring).
FAST_TOL = {
    (1e-4, 32): 2.5e-2,
    (1e-4, 64): 8e-3,
    (1e-2, 32): 2e-2,
    (1e-2, 64): 8e-3,
    (1.0, 32): 1e-2,
    (1.0, 64): 5e-3,
    (100.0, 32): 3e-3,
    (100.0, 64): 1.5e-3,
}


def _model(tau, **kwargs):
    return ej.Model(
        tau=tau, zeta=kwargs.pop("zeta", 0.11), n_modes=20, n_pressure_modes=1000, **kwargs
    )


def _tip_error(model, inlet, T, n_grid, **options):
    ref = ej.response(model, inlet, T, method="closed")
    fd = ej.response(model, inlet, T, method="fd", n_grid=n_grid, **options)
    return float(np.max(np.abs(np.asarray(fd.tip - ref.tip)))), fd, ref


#: The step convergence runs, (τ, n_grid) -> (error, fd, ref), shared by the two convergence
#: tests (the same file runs in one process, `--dist loadfile`): the fine-grid test reuses the
#: 32- and 64-point runs instead of repeating them.
_STEP_RUNS: dict = {}


def _step_run(tau, n_grid):
    if (tau, n_grid) not in _STEP_RUNS:
        _STEP_RUNS[tau, n_grid] = _tip_error(_model(tau), ej.Step(1.0), T_CONV, n_grid)
    return _STEP_RUNS[tau, n_grid]


@pytest.mark.slow
@pytest.mark.parametrize("tau", TAUS)
def test_convergence_against_closed(tau):
    errors = []
    for n in (32, 64):
        err, fd, ref = _step_run(tau, n)
        errors.append(err)
        assert err < FAST_TOL[(tau, n)], (tau, n, err)
        # pressure at the tip: linear interpolation of the FD pressure grid, backward Euler
        assert float(np.max(np.abs(np.asarray(fd.pressure - ref.pressure)))) < 0.05
    print(f"tau={tau:g}: errors {errors}, order {np.log2(errors[0] / errors[1]):.2f}")
    assert errors[1] < errors[0]


@pytest.mark.slow
@pytest.mark.parametrize("tau", TAUS)
def test_convergence_fine_grids(tau):
    # Three grids (the 256-point grid, 8× the work of 128 for an explicit ∂⁴ scheme, is in the
    # docstring's table): the errors fall monotonically, the 128-point error is below 4e-3
    # (≈ 2× the largest measured, 1.82e-3 at τ = 1e-4), and the mean order over 32 → 128 is
    # above 1 (measured 1.31, 1.61, 1.20, 1.45 for the four τ).
    grids = (32, 64, 128)
    errors = [_step_run(tau, n)[0] for n in grids]
    orders = np.log2(np.asarray(errors[:-1]) / np.asarray(errors[1:]))
    print(f"tau={tau:g}: errors {dict(zip(grids, errors))}, orders {orders}")
    assert np.all(np.diff(errors) < 0)
    assert errors[-1] < 4e-3
    assert np.log2(errors[0] / errors[-1]) / 2 > 1.0  # mean order over 32 -> 128


def test_rest_state_at_zero():
    X = np.linspace(0.0, 1.0, 5)
    r = ej.response(
        _model(1e-2), ej.Step(1.0), np.array([0.0, 0.0, 0.5]), X, method="fd", n_grid=16
    )
    assert np.all(np.asarray(r.deflection[:2]) == 0.0)
    assert np.all(np.asarray(r.pressure[:2]) == 0.0)
    assert np.all(np.isfinite(np.asarray(r.deflection)))


@pytest.mark.slow
def test_release_starts_in_steady_state():
    model = _model(1e-2, gain=1.7)
    X = np.array([0.3, 0.77, 1.0])
    r = ej.response(model, ej.Release(0.6), np.array([0.0]), X, method="fd", n_grid=16)
    np.testing.assert_allclose(r.deflection[0], -1.7 * 0.6 * X**2 / 2, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(r.elastic[0], 0.0, atol=1e-12)


@pytest.mark.slow
def test_steady_state_long_run():
    # ζ = 0.5: transients decay like e^{−ζT} = e^{−20} by T = 40.
    model = _model(1e-2, zeta=0.5, gain=2.0)
    X = np.array([0.25, 0.5, 0.8, 1.0])
    r = ej.response(model, ej.Step(0.3), np.array([40.0]), X, method="fd", n_grid=16)
    expected = -2.0 * 0.3 * X**2 / 2
    np.testing.assert_allclose(r.deflection[0], expected, rtol=1e-6)
    np.testing.assert_allclose(r.deflection[0], model.static_deflection(X, 0.3), rtol=1e-6)
    np.testing.assert_allclose(r.quasi_static[0], expected, rtol=1e-6)
    np.testing.assert_allclose(r.pressure[0], 0.3, rtol=1e-8)


@pytest.mark.slow
def test_corrected_vs_homogeneous_boundary_conditions():
    """The free-end conditions of D = D_e + D_p: D''(1) = −KΦP, D'''(1) = −K(ΦP)'.

    With (5b) applied to D instead (D'' = D''' = 0) the uniform layout has F_XX = 0 and the
    steady state is D ≡ 0 instead of −K X²/2 (100% wrong at every point).
    """
    model = _model(1e-2, zeta=0.5)
    X = np.array([0.5, 1.0])
    T = np.array([40.0])
    good = ej.response(model, ej.Step(1.0), T, X, method="fd", n_grid=16)
    bad = ej.response(model, ej.Step(1.0), T, X, method="fd", n_grid=16, boundary="homogeneous")
    print("steady tip: corrected", float(good.tip[0]), "homogeneous", float(bad.tip[0]))
    np.testing.assert_allclose(good.deflection[0], -(X**2) / 2, rtol=1e-6)
    assert float(np.max(np.abs(np.asarray(bad.deflection[0])))) < 1e-6


def test_horizon_too_long_raises_before_running():
    with pytest.raises(ValueError, match=r"max_steps.*|.*max_steps"):
        ej.response(_model(1e-2), ej.Step(1.0), np.array([0.0, 1e4]), method="fd", n_grid=64)
    with pytest.raises(ValueError, match="max_steps"):
        ej.response(
            _model(1e-2), ej.Step(1.0), np.array([1.0]), method="fd", n_grid=16, max_steps=100
        )


def test_bad_options():
    model, inlet, T = _model(1e-2), ej.Step(1.0), np.array([0.1])
    with pytest.raises(ValueError, match="courant"):
        ej.response(model, inlet, T, method="fd", courant=0.6)
    with pytest.raises(ValueError, match="boundary"):
        ej.response(model, inlet, T, method="fd", boundary="free")
    with pytest.raises(ValueError, match="n_grid"):
        ej.response(model, inlet, T, method="fd", n_grid=2)
    with pytest.raises(TypeError):
        ej.response(model, inlet, T, method="fd", n_gird=32)


@pytest.mark.slow
def test_segments_layout():
    """Discontinuous Φ: F_XX has delta functions; δ²(Φ̄P) of hat-averaged node values.

    Dynamic error against closed (order ≈ 2 measured from 16 to 32) and the steady state
    (exact at the nodes: the hat-averaged Φ makes the discrete double sum exact for a
    piecewise-constant Φ; between nodes cubic interpolation of a C¹ piecewise quadratic).
    """
    layout = ej.Segments([1.0, -0.5, 2.0])  # edges at 1/3, 2/3: not grid nodes
    model = ej.Model(tau=1.0, zeta=0.5, layout=layout, n_modes=20, n_pressure_modes=1000)
    X = np.array([0.2, 0.5, 1.0])
    T = np.concatenate([np.linspace(0.0, 10.0, 11), [40.0]])
    ref = ej.response(model, ej.Step(1.0), T, X, method="closed")
    errors = []
    for n in (16, 32):
        fd = ej.response(model, ej.Step(1.0), T, X, method="fd", n_grid=n)
        errors.append(float(np.max(np.abs(np.asarray(fd.deflection - ref.deflection)))))
    print("Segments errors (16, 32):", errors, "order", np.log2(errors[0] / errors[1]))
    static = np.asarray(model.static_deflection(X))
    assert errors[1] < errors[0]
    assert errors[1] < 0.05 * float(np.max(np.abs(static)))
    np.testing.assert_allclose(fd.deflection[-1], static, atol=2e-3)
    np.testing.assert_allclose(fd.deflection[-1, -1], static[-1], rtol=1e-6)


@pytest.mark.slow
def test_segments_steady_state():
    layout = ej.Segments([1.0, -0.5, 2.0])
    model = ej.Model(tau=1e-2, zeta=0.5, layout=layout, n_modes=5, n_pressure_modes=20)
    X = np.array([0.2, 0.5, 1.0])
    r = ej.response(model, ej.Step(1.0), np.array([40.0]), X, method="fd", n_grid=16)
    static = np.asarray(model.static_deflection(X))
    np.testing.assert_allclose(r.deflection[0], static, atol=2e-3)
    np.testing.assert_allclose(r.deflection[0, -1], static[-1], rtol=1e-6)


@pytest.mark.slow
def test_tiny_tau_pressure_quasi_uniform():
    """τ = 1e-8: backward Euler damps every pressure mode within a step (L-stable)."""
    model = _model(1e-8)
    err, fd, _ = _tip_error(model, ej.Step(1.0), T_CONV, 32)
    assert float(np.max(np.abs(np.asarray(fd.pressure[1:]) - 1.0))) < 1e-10
    assert err < 2e-2


@pytest.mark.slow
def test_crank_nicolson_large_tau():
    model = _model(100.0)
    T = np.linspace(0.0, 20.0, 5)
    err_cn, _, _ = _tip_error(model, ej.Step(1.0), T, 32, pressure_scheme="crank-nicolson")
    assert err_cn < 2e-3


@pytest.mark.slow
def test_parts_add_up():
    X = np.array([0.4, 1.0])
    r = ej.response(_model(1.0), ej.Sine(1.0, 3.0), np.linspace(0, 2, 5), X, method="fd", n_grid=16)
    np.testing.assert_allclose(r.elastic + r.quasi_static, r.deflection, atol=1e-14)
    assert r.method == "fd"


@pytest.mark.slow
def test_float32_finite(float32):
    for tau in (1e-8, 1.0):
        model = ej.Model(tau=tau, zeta=0.11, n_modes=5, n_pressure_modes=20)
        r = ej.response(model, ej.Step(1.0), jnp.linspace(0.0, 2.0, 3), method="fd", n_grid=16)
        assert r.deflection.dtype == jnp.float32
        assert np.all(np.isfinite(np.asarray(r.deflection)))
        assert np.all(np.isfinite(np.asarray(r.pressure)))
        assert abs(float(r.tip[-1])) < 2.0


@pytest.mark.slow
def test_forward_mode_derivative():
    def tip(tau):
        model = ej.Model(tau=tau, zeta=0.11, n_modes=5, n_pressure_modes=20)
        return ej.response(model, ej.Step(1.0), jnp.array([0.5]), method="fd", n_grid=8).tip[0]

    _, slope = jax.jvp(tip, (jnp.asarray(1.0),), (jnp.asarray(1.0),))
    fd_slope = (tip(1.0 + 1e-4) - tip(1.0 - 1e-4)) / 2e-4
    np.testing.assert_allclose(slope, fd_slope, rtol=1e-4)


# Two grids and three, both with the slow tests (the explicit scheme's cost grows like
# n_grid³, so n_grid = 64 costs more than the other two together); same assertion.
@pytest.mark.slow
@pytest.mark.parametrize("grids", [(16, 32), (16, 32, 64)])
def test_second_order_for_a_smooth_inlet(grids):
    """With a smoothed step (no mode left unresolved by the grid) the scheme shows order 2."""
    model = _model(1.0)
    inlet = ej.SmoothedStep(1.0, 0.5)
    T = np.linspace(0.0, 10.0, 11)
    errors = [_tip_error(model, inlet, T, n)[0] for n in grids]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"fd, smoothed step: errors {errors}, observed orders {orders}")
    assert np.all(orders > 1.8)


@pytest.mark.slow
def test_reverse_mode_gradient_matches_central_differences():
    """``jax.grad`` through fd (custom JVP: forward-mode Jacobian, transposable tangent)
    equals central differences of fd itself (h = 1e-5: truncation ~1e-10, rounding ~1e-11)."""

    def tip(params):
        tau, zeta = params[0], params[1]
        model = ej.Model(tau=tau, zeta=zeta, n_modes=5, n_pressure_modes=20)
        T = jnp.array([0.25, 0.5])
        return jnp.sum(ej.response(model, ej.Step(1.0), T, method="fd", n_grid=8).tip)

    x = jnp.array([1.0, 0.11])
    grad = np.asarray(jax.grad(tip)(x))
    h = 1e-5
    central = [(tip(x + h * e) - tip(x - h * e)) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(grad, np.asarray(central), rtol=1e-6, atol=1e-9)
    _, slope = jax.jvp(tip, (x,), (jnp.array([1.0, 0.0]),))  # forward mode still works
    np.testing.assert_allclose(slope, central[0], rtol=1e-6)


def test_float32_refused_where_rounding_dominates(float32):
    """Issue 12: float32 fd was 24 % off at n_grid = 64, T = 20, without a word."""
    model = ej.Model(tau=1e-2, zeta=0.11, n_modes=5, n_pressure_modes=20)
    with pytest.raises(ValueError, match=r"in float32 would lose about .* enable float64"):
        ej.response(model, ej.Step(1.0), jnp.linspace(0.0, 20.0, 3), method="fd")
