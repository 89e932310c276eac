"""Layouts: Φ(X), the arc-length channel coordinate and the double integral, against exact values."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from numpy.polynomial import chebyshev as C
from scipy.integrate import quad
from scipy.optimize import brentq

import efn_jax as ej

X = np.linspace(0.0, 1.0, 23)


def test_uniform_is_exact():
    layout = ej.Uniform(1.0)
    np.testing.assert_allclose(layout.channel_coordinate(X), X, atol=1e-15)
    np.testing.assert_allclose(layout.double_integral(X), X**2 / 2, atol=1e-15)
    # L/l enters the channel coordinate; with Φ̄ + L/l = 1 (Table I) X_f = X again.
    np.testing.assert_allclose(ej.Uniform(0.9).channel_coordinate(X, 0.1), X, atol=1e-15)


def _segments_reference(values, edges, x):
    """Exact arc length and I₂ for piecewise-constant Φ (piecewise linear / quadratic)."""
    arc, i1, i2 = 0.0, 0.0, 0.0
    for v, a, b in zip(values, edges[:-1], edges[1:]):
        if x <= a:
            break
        d = min(x, b) - a
        arc += abs(v) * d
        i2 += i1 * d + v * d * d / 2  # I₂' = I₁, I₁' = Φ
        i1 += v * d
    return arc, i2


def test_segments_are_exact():
    values = [1.0, -2.0, 0.5, 3.0, -0.25]
    edges = np.array([0.0, 0.1, 0.35, 0.6, 0.61, 1.0])
    layout = ej.Segments(values, edges)
    arc = np.asarray(layout.arc_length(X))
    i2 = np.asarray(layout.double_integral(X))
    ref = np.array([_segments_reference(values, edges, x) for x in X])
    np.testing.assert_allclose(arc, ref[:, 0], atol=1e-14)
    np.testing.assert_allclose(i2, ref[:, 1], atol=1e-14)
    assert float(layout(0.2)) == -2.0 and float(layout(0.0)) == 1.0 and float(layout(1.0)) == -0.25


def test_chebyshev_polynomial_is_exact_through_its_zero():
    coefficients = np.array([0.1, 1.0, 0.3, -0.2])
    layout = ej.Chebyshev(jnp.asarray(coefficients))
    poly = C.Chebyshev(coefficients, domain=[0, 1])
    np.testing.assert_allclose(layout(X), poly(X), atol=1e-15)
    antiderivative2 = poly.integ(2, lbnd=0)
    np.testing.assert_allclose(layout.double_integral(X), antiderivative2(X), atol=1e-14)
    # ∫|Φ|: split at the real zeros in (0, 1) and integrate the polynomial exactly.
    roots = np.sort([r.real for r in poly.roots() if abs(r.imag) < 1e-12 and 0 < r.real < 1])
    assert len(roots) >= 1
    anti = poly.integ(1, lbnd=0)

    def exact_arc(x):
        pts = [0.0] + [r for r in roots if r < x] + [x]
        return sum(abs(anti(b) - anti(a)) for a, b in zip(pts[:-1], pts[1:]))

    np.testing.assert_allclose(layout.arc_length(X), [exact_arc(x) for x in X], atol=1e-14)


def test_mode_isolating_against_adaptive_quadrature():
    layout = ej.ModeIsolating(3)
    # Independent evaluation: the printed form (15), twice differentiated (fine for n = 3).
    a = float(ej.cantilever_eigenvalues(3)[-1])
    Cn = (np.cos(a) + np.cosh(a)) / (np.sin(a) + np.sinh(a))

    def f(x):
        return np.cosh(a * x) + np.cos(a * x) - Cn * (np.sin(a * x) + np.sinh(a * x))

    grid = np.linspace(0, 1, 401)
    values = np.array([f(x) for x in grid])
    roots = [
        brentq(f, a, b, xtol=1e-15)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:])
        if fa * fb < 0
    ]
    for x in [0.3, 0.77, 1.0]:
        ref = quad(
            lambda y: abs(f(y)),
            0,
            x,
            points=[r for r in roots if r < x],
            epsabs=1e-15,
            epsrel=1e-14,
            limit=200,
        )[0]
        assert abs(float(layout.arc_length(x)) - ref) < 1e-12
    # max |Φ| = 2 with the default scale 1/α_k² (|Ψ_k''(0)| = 2 α_k²).
    np.testing.assert_allclose(abs(float(layout(0.0))), 2.0, rtol=1e-12)
    np.testing.assert_allclose(layout(grid), values, atol=1e-12)


def test_sampled_piecewise_linear_with_sign_change():
    layout = ej.Sampled([0.0, 0.4, 1.0], [1.0, -1.0, 0.5])
    # |Φ| is two triangles then a trapezoid crossing zero at 0.8: exact areas.
    expected = 0.2 * 1 / 2 + 0.2 * 1 / 2 + 0.4 * 1 / 2 + 0.2 * 0.5 / 2
    np.testing.assert_allclose(float(layout.arc_length(1.0)), expected, atol=1e-15)


def test_double_integral_with_a_weight_matches_quadrature():
    layout = ej.Chebyshev(jnp.array([0.5, -1.0, 0.25]))
    f = lambda x: jnp.sin(7.0 * x)
    for x in [0.4, 1.0]:
        ref = quad(lambda y: (x - y) * float(layout(y)) * np.sin(7 * y), 0, x, epsabs=1e-15)[0]
        assert abs(float(layout.double_integral(x, f)) - ref) < 1e-13


def test_channel_coordinate_is_monotone_and_normalised():
    layout = ej.ModeIsolating(2)
    x_f = np.asarray(layout.channel_coordinate(jnp.linspace(0, 1, 101), 0.05))
    assert abs(x_f[0]) < 1e-15 and abs(x_f[-1] - 1.0) < 1e-14
    assert np.all(np.diff(x_f) > 0)


@pytest.mark.slow
def test_arc_length_gradient_is_finite_and_correct_through_zeros():
    def total(c):
        return ej.Chebyshev(c).arc_length(0.9)

    c = jnp.array([0.1, 1.0, 0.3, -0.2])
    grad = np.asarray(jax.grad(total)(c))
    h = 1e-6
    fd = [(total(c.at[i].add(h)) - total(c.at[i].add(-h))) / (2 * h) for i in range(4)]
    np.testing.assert_allclose(grad, fd, rtol=1e-7, atol=1e-9)
    # A segment with no channel and a sample at exactly zero: gradients finite, no NaN.
    g = jax.grad(lambda v: ej.Segments(v).arc_length(1.0))(jnp.array([1.0, 0.0, -1.0]))
    assert np.all(np.isfinite(g))
    g = jax.grad(lambda v: ej.Sampled([0, 0.5, 1], v).arc_length(1.0))(jnp.array([1.0, 0.0, -1.0]))
    assert np.all(np.isfinite(g))


def test_rule_is_differentiable_in_layout_through_root():
    # The quadrature nodes move with the zero of Φ; d/dc of a smooth integral must match FD.
    def integral(c):
        layout = ej.Chebyshev(c)
        return layout.double_integral(1.0, lambda x: jnp.cos(3 * x))

    c = jnp.array([0.2, 1.0])
    g = float(jax.grad(integral)(c)[0])
    h = 1e-6
    fd = float((integral(c.at[0].add(h)) - integral(c.at[0].add(-h))) / (2 * h))
    assert abs(g - fd) < 1e-8


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: ej.Uniform(0.0), "Uniform.value"),
        (lambda: ej.Uniform(float("nan")), "Uniform.value"),
        (lambda: ej.Segments([]), "Segments.values"),
        (lambda: ej.Segments([1.0, 2.0], [0.0, 0.7, 0.6]), "Segments.edges"),
        (lambda: ej.Segments([1.0, float("inf")]), "Segments.values"),
        (lambda: ej.Sampled([0.0, 0.5, 0.4], [1, 2, 3]), "Sampled.X"),
        (lambda: ej.Sampled([0.0, 1.5], [1, 2]), "Sampled.X"),
        (lambda: ej.Sampled([0.0, 1.0], [1, 2, 3]), "Sampled.values"),
        (lambda: ej.Chebyshev(jnp.zeros((2, 2))), "Chebyshev.coefficients"),
        (lambda: ej.ModeIsolating(0), "ModeIsolating.mode"),
    ],
)
def test_bad_layouts(make, match):
    with pytest.raises((ValueError, TypeError), match=match):
        make()


@pytest.mark.slow
def test_float32_layouts(float32):
    layout = ej.ModeIsolating(2)
    x_f = layout.channel_coordinate(jnp.linspace(0, 1, 11, dtype=jnp.float32))
    assert x_f.dtype == jnp.float32 and bool(jnp.all(jnp.isfinite(x_f)))
    with jax.enable_x64(True):
        ref = ej.ModeIsolating(2).channel_coordinate(jnp.linspace(0, 1, 11))
    assert float(jnp.max(jnp.abs(x_f - ref))) < 1e-5


def test_integral_weights_equal_the_cumulative_integrals():
    # cumulative_weights / double_integral_weights are the same linear functionals as
    # cumulative / double_integral_from_nodes, written as node weights: equal to rounding.
    from efn_jax._core._layouts import double_integral_from_nodes, double_integral_weights

    layout = ej.Chebyshev(jnp.asarray([0.3, 1.0, -0.4]))
    rule = layout.rule(16, 12)
    X = jnp.asarray([0.0, 0.05, 0.31, 0.5, 0.999, 1.0])
    values = jnp.cos(3.0 * rule.nodes) * layout(rule.nodes)
    by_weights = jnp.einsum("pkq,kq->p", rule.cumulative_weights(X), values)
    np.testing.assert_allclose(by_weights, rule.cumulative(values, X), rtol=0, atol=1e-15)
    double = jnp.einsum("pkq,kq->p", double_integral_weights(rule, X), values)
    np.testing.assert_allclose(double, double_integral_from_nodes(rule, values, X), atol=1e-15)
