"""The fast core: pole–residue evaluation (efn_jax._solvers._poles) against the full-state evaluation.

Reference: :meth:`efn_jax._core._system.DiagonalSystem.closed` / ``.hold`` + ``assemble_outputs``
form the whole modal state ``(a, b)`` on the grid (divided differences per time, pole and
inlet rate) and project it afterwards — the same mathematics by a different algorithm, with a
different cancellation structure, so agreement to ~1e-13 checks the residues, the masks of the
nearest-pole terms, the blocked uniform-grid products and the chunking (tests/README.md).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej
from efn_jax._core._solution import inlet_values
from efn_jax._core._system import DiagonalSystem, assemble_outputs
from efn_jax._solvers import _poles
from efn_jax._solvers._lti import _hold_grid

N, M = 6, 40
X = jnp.array([0.0, 0.3, 0.7, 1.0])
T_UNIFORM = jnp.linspace(0.0, 20.0, 161)
T_GEOMETRIC = jnp.concatenate([jnp.zeros(1), jnp.geomspace(1e-7, 1e4, 120)])
FIELDS = ("deflection", "elastic", "quasi_static", "pressure")

INLETS = {
    "step": ej.Step(1.0),
    "smoothed": ej.SmoothedStep(1.0, 0.3),
    "sine": ej.Sine(0.7, 2.0),
    "release": ej.Release(1.0),
    "smoothed_release": ej.SmoothedRelease(1.0, 0.3),
}
LAYOUTS = {
    "uniform": ej.Uniform(1.0),
    "isolating": ej.ModeIsolating(2),
    "chebyshev": ej.Chebyshev(jnp.array([1.0, -0.6, 0.3])),
    "segments": ej.Segments(jnp.array([1.0, -1.0, 0.5])),
}


@jax.jit
def _full_state_closed(model, inlet, T, X):
    system = DiagonalSystem.from_model(model)
    a, b = system.closed(inlet.exponential_terms(), inlet.initial_level, T)
    return assemble_outputs(system, model.output_operators(X), a, b, inlet_values(inlet, T))


def _reference(model, inlet, T, X):
    return dict(zip(FIELDS, _full_state_closed(model, inlet, T, X), strict=True))


def _max_difference(response, reference):
    return max(float(jnp.max(jnp.abs(getattr(response, f) - reference[f]))) for f in FIELDS)


# The default run keeps the step on the uniform grid; the other inlets and the geometric grid
# (each compiles its own full-state reference) run with the slow tests.
@pytest.mark.parametrize(
    "inlet", [pytest.param(k, marks=() if k == "step" else pytest.mark.slow) for k in INLETS]
)
@pytest.mark.parametrize("grid", ["uniform", pytest.param("geometric", marks=pytest.mark.slow)])
def test_closed_equals_full_state_on_every_inlet(inlet, grid):
    """Tolerance 1e-13 absolute on outputs of size O(1): both are float64 closed forms."""
    T = T_UNIFORM if grid == "uniform" else T_GEOMETRIC
    worst = 0.0
    for tau, zeta in [(1e-2, 0.11), (1.0, 0.0), (1e-8, 0.5), (1e6, 0.11)]:
        model = ej.Model(tau=tau, zeta=zeta, n_modes=N, n_pressure_modes=M)
        r = ej.response(model, INLETS[inlet], T, X)
        worst = max(worst, _max_difference(r, _reference(model, INLETS[inlet], T, X)))
    assert worst < 1e-13


@pytest.mark.parametrize(
    "layout",
    [pytest.param(name, marks=() if name == "chebyshev" else pytest.mark.slow) for name in LAYOUTS],
)
@pytest.mark.slow
def test_closed_equals_full_state_on_every_layout(layout):
    model = ej.Model(tau=0.05, zeta=0.11, layout=LAYOUTS[layout], n_modes=N, n_pressure_modes=M)
    for inlet in (INLETS["step"], INLETS["sine"]):
        r = ej.response(model, inlet, T_UNIFORM, X)
        assert _max_difference(r, _reference(model, inlet, T_UNIFORM, X)) < 1e-13


@pytest.mark.slow
def test_long_horizon_and_undamped():
    """T = 1e4 with ζ = 0: the ringing never decays; phases of size ω_N T ~ 1e4 rad."""
    model = ej.Model(tau=1e-2, zeta=0.0, n_modes=N, n_pressure_modes=M)
    T = jnp.linspace(0.0, 1e4, 2001)
    for inlet in (INLETS["step"], INLETS["sine"]):
        r = ej.response(model, inlet, T, X)
        # The phase ω_N T ≈ 1e4 carries an absolute rounding of ~1e-12 in either method.
        assert _max_difference(r, _reference(model, inlet, T, X)) < 1e-11


@pytest.mark.slow
def test_prepared_reuse_and_fields():
    model = ej.Model(tau=0.1, zeta=0.2, layout=LAYOUTS["chebyshev"], n_modes=N, n_pressure_modes=M)
    prepared = ej.prepare(model, X)
    r1 = ej.response(prepared, INLETS["sine"], T_UNIFORM)
    r2 = ej.response(model, INLETS["sine"], T_UNIFORM, X)
    for f in FIELDS:
        np.testing.assert_allclose(getattr(r1, f), getattr(r2, f), rtol=0, atol=1e-14)
    only = ej.response(
        ej.prepare(model, X, fields="deflection"), INLETS["sine"], T_UNIFORM, fields="deflection"
    )
    assert only.pressure is None and only.elastic is None
    np.testing.assert_allclose(only.deflection, r2.deflection, rtol=0, atol=1e-14)
    with pytest.raises(ValueError, match="without the fields"):
        ej.response(ej.prepare(model, X, fields="deflection"), INLETS["step"], T_UNIFORM)
    with pytest.raises(ValueError, match="X cannot be given"):
        ej.response(prepared, INLETS["step"], T_UNIFORM, X=0.5)


@pytest.mark.slow
def test_chunked_equals_single_table(monkeypatch):
    """Chunking of long grids (memory bound) changes nothing but the order of the sums."""
    model = ej.Model(tau=0.1, zeta=0.11, n_modes=N, n_pressure_modes=M)
    reference = ej.response(model, INLETS["smoothed"], T_UNIFORM, X)
    reference_geo = ej.response(model, INLETS["smoothed"], T_GEOMETRIC, X)
    monkeypatch.setattr(_poles, "_TABLE_ENTRIES", 97)
    chunked = _poles.closed_columns(
        ej.prepare(model, X, FIELDS), INLETS["smoothed"], T_UNIFORM, True
    )
    chunked_geo = _poles.closed_columns(
        ej.prepare(model, X, FIELDS), INLETS["smoothed"], T_GEOMETRIC, False
    )
    P = X.shape[0]
    np.testing.assert_allclose(
        chunked[:, :P] + chunked[:, P : 2 * P], reference.deflection, atol=1e-14
    )
    np.testing.assert_allclose(
        chunked_geo[:, :P] + chunked_geo[:, P : 2 * P], reference_geo.deflection, atol=1e-14
    )


def test_confluent_smoothed_step_pressure_pole():
    """δ = τ/β_m² puts the inlet rate exactly on pressure pole m: T e^{μT} limit, no 0/0."""
    tau = 0.5
    beta2 = (3 * np.pi / 2) ** 2
    model = ej.Model(tau=tau, zeta=0.11, n_modes=N, n_pressure_modes=M)
    inlet = ej.SmoothedStep(1.0, tau / beta2)
    r = ej.response(model, inlet, T_UNIFORM, X)
    assert np.all(np.isfinite(r.deflection))
    # Reference: the same model by the first-order hold on a fine grid (second method).
    lti = ej.response(model, inlet, T_UNIFORM, X, method="lti", max_step=2e-3)
    # FOH error O(Δ²·max|u''|) with u'' = e^{−T/δ}/δ² ≈ 2e3 near T = 0, filtered by the beam:
    # measured 2.4e-5 at Δ = 2e-3 (the exact comparison is the full-state one below).
    assert float(jnp.max(jnp.abs(r.deflection - lti.deflection))) < 1e-4
    assert _max_difference(r, _reference(model, inlet, T_UNIFORM, X)) < 1e-12


@pytest.mark.slow
def test_undamped_resonance_grows_linearly():
    """ζ = 0, Sine at ν = ω_1: mode 1 grows like T sin; the closed form stays exact."""
    model = ej.Model(tau=1e-6, zeta=0.0, n_modes=N, n_pressure_modes=M)
    omega1 = float(ej.cantilever_eigenvalues(1)[0]) ** 2
    inlet = ej.Sine(1.0, omega1)
    T = jnp.linspace(0.0, 200.0, 801)
    r = ej.response(model, inlet, T, X)
    assert _max_difference(r, _reference(model, inlet, T, X)) < 1e-11
    envelope = jnp.max(jnp.abs(r.tip[-100:])) / jnp.max(jnp.abs(r.tip[100:200]))
    assert 3.0 < float(envelope) < 12.0  # linear growth: ≈ 200/40


@eqx.filter_jit
def _full_state_hold(model, samples, grid, kept, T):
    # The full-state first-order hold on the grid, as one compiled function (op by op, its
    # coupling, hold and projection compiled each of their primitives on their own).
    system = DiagonalSystem.from_model(model)
    left = jnp.concatenate([grid[1:] == grid[:-1], jnp.zeros(1, bool)])
    u_grid = jnp.where(left, jnp.where(grid == 0, 0.0, 0.0), samples(grid))
    a, b = system.hold(grid, u_grid)
    return assemble_outputs(
        system, model.output_operators(X), a[kept], b[kept], inlet_values(samples, T)
    )


@pytest.mark.slow
def test_lti_equals_full_state_hold():
    model = ej.Model(tau=0.05, zeta=0.11, layout=LAYOUTS["segments"], n_modes=N, n_pressure_modes=M)
    samples = ej.Samples(jnp.linspace(0.0, 5.0, 11), jnp.sin(jnp.linspace(0.0, 5.0, 11)))
    T = jnp.linspace(0.0, 6.0, 61)
    r = ej.response(model, samples, T, X, method="lti")
    grid, keep = _hold_grid(samples, np.asarray(T), None)
    ref = _full_state_hold(model, samples, jnp.asarray(grid), jnp.asarray(keep), T)
    for f, value in zip(FIELDS, ref, strict=True):
        np.testing.assert_allclose(getattr(r, f), value, rtol=0, atol=1e-13)


def test_frf_equals_paper_formula():
    """frf by residues vs (30)–(31) evaluated directly from the coupling (DiagonalSystem)."""
    model = ej.Model(
        tau=0.05, zeta=0.11, layout=LAYOUTS["chebyshev"], n_modes=N, n_pressure_modes=M
    )
    nu = jnp.concatenate([jnp.zeros(1), jnp.geomspace(1e-3, 1e4, 200)])
    H = ej.frf(model, nu, X)
    # The reference operators as two compiled functions: op by op they cost ~8 s more of
    # dispatch and small compiles (the formulas below are unchanged).
    system = eqx.filter_jit(DiagonalSystem.from_model)(model)
    psi, i2phi, d, sines = eqx.filter_jit(lambda m: m.output_operators(X))(model)
    K = model.gain
    b = (system.lam * system.c)[None, :] / (system.lam[None, :] + 1j * nu[:, None])
    q = K * (system.h[None, :] + b @ system.j.T)
    qs = -K * ((i2phi - d @ system.c)[None, :] + b @ d.T)
    resonance = (2j * model.zeta * nu[:, None] - nu[:, None] ** 2) / (
        system.omega[None, :] ** 2 - nu[:, None] ** 2 + 2j * model.zeta * nu[:, None]
    )
    modal = q * resonance
    field = 1.0 + (b - system.c[None, :]) @ sines.T
    expected = {"modal": modal, "elastic": modal @ psi.T, "quasi_static": qs, "pressure": field}
    expected["deflection"] = expected["elastic"] + qs
    for f, value in expected.items():
        np.testing.assert_allclose(getattr(H, f), value, rtol=0, atol=1e-13)
    np.testing.assert_allclose(ej.modal_excitation(model, nu), q, rtol=0, atol=1e-14)


# -- transformations ---------------------------------------------------------------------------


def test_jit_with_traced_times_points_and_frequencies():
    model = ej.Model(tau=0.1, zeta=0.11, n_modes=N, n_pressure_modes=M)
    eager = ej.response(model, INLETS["step"], T_UNIFORM, X)
    traced = jax.jit(lambda T, X: ej.response(model, ej.Step(1.0), T, X).deflection)(T_UNIFORM, X)
    np.testing.assert_allclose(traced, eager.deflection, rtol=0, atol=1e-14)
    nu = jnp.linspace(0.0, 50.0, 33)
    H = jax.jit(lambda nu, X: ej.frf(model, nu, X).deflection)(nu, X)
    np.testing.assert_allclose(H, ej.frf(model, nu, X).deflection, rtol=0, atol=1e-14)
    q = jax.jit(lambda nu: ej.modal_excitation(model, nu))(nu)
    np.testing.assert_allclose(q, ej.modal_excitation(model, nu), rtol=0, atol=1e-15)
    p = jax.jit(lambda T, X: ej.pressure(model, ej.Step(1.0), T, X))(T_UNIFORM[1:], X)
    np.testing.assert_allclose(p, ej.pressure(model, ej.Step(1.0), T_UNIFORM[1:], X), atol=1e-14)


def test_time_grid_is_uniform_under_jit_and_equals_the_array(monkeypatch):
    # A traced array of times takes the direct (n_T, Z) path; a TimeGrid keeps the blocked
    # uniform products under jit and vmap. Reference: the same times as a concrete linspace.
    from efn_jax._solvers import _poles

    seen = []
    pole_sum = _poles._pole_sum

    def spy(*args):
        seen.append(args[-1])
        return pole_sum(*args)

    monkeypatch.setattr(_poles, "_pole_sum", spy)
    model = ej.Model(tau=0.1, zeta=0.11, n_modes=N, n_pressure_modes=M)
    n_T = 157  # a length no other test compiles, so the spy sees the first trace

    def deflection(t0, t1):
        return ej.response(model, INLETS["smoothed"], ej.TimeGrid(t0, t1, n_T), X).deflection

    traced = jax.jit(deflection)(0.0, 20.0)
    assert seen and all(seen)  # every pole sum took the uniform path
    eager = ej.response(model, INLETS["smoothed"], jnp.linspace(0.0, 20.0, n_T), X).deflection
    # t0 + iΔ and linspace's values differ by an ulp of T (≤ 4e-15 here), the response by
    # its slope times that
    np.testing.assert_allclose(traced, eager, rtol=0, atol=1e-13)
    batched = jax.vmap(deflection, in_axes=(None, 0))(0.0, jnp.asarray([10.0, 20.0]))
    np.testing.assert_allclose(batched[1], eager, rtol=0, atol=1e-13)
    with pytest.raises(Exception, match="TimeGrid.stop"):
        jax.block_until_ready(jax.jit(deflection)(5.0, 1.0))
    with pytest.raises(ValueError, match=r"TimeGrid.start must be finite and >= 0, got -1.0"):
        ej.TimeGrid(-1.0, 2.0, 10)
    with pytest.raises(ValueError, match=r"TimeGrid.num must be in \[1, 1e9\], got 0"):
        ej.TimeGrid(0.0, 2.0, 0)
    single = ej.response(model, ej.Step(1.0), ej.TimeGrid(3.0, 3.0, 1)).tip
    np.testing.assert_allclose(single, ej.response(model, ej.Step(1.0), 3.0).tip, atol=1e-15)


def test_eager_programs_have_no_host_callbacks_and_edited_models_are_checked():
    # Run-time checks (equinox.error_if) are host callbacks, and JAX never writes a program
    # with one to its persistent compilation cache. A concrete model is checked eagerly, so its
    # compiled preparation carries none; a traced one keeps them (the test can fail both ways).
    from efn_jax._core._validate import checked_inputs
    from efn_jax._solvers import _poles

    model = ej.Model(tau=0.1, zeta=0.11, n_modes=N, n_pressure_modes=M)
    fields = ("deflection",)

    def hlo(checks):
        return _poles._prepare.lower(model, X, fields, checks).as_text()

    assert model.needs_run_time_checks() is False
    assert "callback" not in hlo(False) and "callback" in hlo(True)
    seen = []

    def traced(tau):
        m = eqx.tree_at(lambda m: m.tau, model, tau)
        seen.append(m.needs_run_time_checks())
        with checked_inputs():
            seen.append(m.needs_run_time_checks())
        return tau

    jax.jit(traced)(0.1)
    assert seen == [True, False]
    # eqx.tree_at bypasses __check_init__: the entry points check the concrete values
    bad = eqx.tree_at(lambda m: m.tau, model, jnp.asarray(-1.0))
    with pytest.raises(ValueError, match="Model.tau"):
        ej.response(bad, ej.Step(1.0), T_UNIFORM)
    with pytest.raises(ValueError, match="Model.tau"):
        ej.frf(bad, 1.0)


def test_traced_invalid_values_raise_with_the_parameter_name():
    T = T_UNIFORM

    def tip(tau, zeta):
        return ej.response(
            ej.Model(tau=tau, zeta=zeta, n_modes=N, n_pressure_modes=M), ej.Step(1.0), T
        ).tip

    f = jax.jit(tip)
    assert np.isfinite(float(f(0.1, 0.1)[-1]))
    with pytest.raises(Exception, match="Model.tau"):
        jax.block_until_ready(f(-1.0, 0.1))
    with pytest.raises(Exception, match="Model.zeta"):
        jax.block_until_ready(f(0.1, 1.5))
    with pytest.raises(Exception, match="X must be finite and in"):
        jax.block_until_ready(
            jax.jit(
                lambda X: (
                    ej.frf(ej.Model(tau=0.1, zeta=0.1, n_modes=N, n_pressure_modes=M), 1.0, X).tip
                )
            )(jnp.array([1.5]))
        )
    with pytest.raises(ValueError, match="scalar or a non-empty 1-D"):
        jax.jit(lambda T: ej.response(ej.Model(tau=0.1, zeta=0.1), ej.Step(1.0), T).tip)(
            jnp.ones((2, 2))
        )


def test_vmap_over_models_and_inlets_equals_the_loop():
    taus = jnp.array([1e-3, 0.1, 3.0])
    zetas = jnp.array([0.0, 0.11, 0.5])
    gains = jnp.array([1.0, -0.5, 2.0])
    coefficients = jnp.array([[1.0, -0.6, 0.3], [0.5, 0.2, 0.0], [1.0, 1.0, -0.5]])
    deltas = jnp.array([0.1, 0.5, 1.0])

    def tip(tau, zeta, gain, c, delta):
        model = ej.Model(
            tau=tau, zeta=zeta, gain=gain, layout=ej.Chebyshev(c), n_modes=N, n_pressure_modes=M
        )
        return ej.response(model, ej.SmoothedStep(1.0, delta), T_UNIFORM).tip

    batched = jax.vmap(tip)(taus, zetas, gains, coefficients, deltas)
    for i in range(3):
        single = tip(taus[i], zetas[i], gains[i], coefficients[i], deltas[i])
        np.testing.assert_allclose(batched[i], single, rtol=0, atol=1e-13)


@pytest.mark.slow
def test_sweep_over_layouts_is_public_and_equals_the_loop():
    nu = jnp.linspace(0.0, 40.0, 21)
    coefficients = jnp.stack([jnp.array([1.0, -0.6, 0.3]) * s for s in (1.0, 0.5, -1.0, 2.0)])

    def tip(c):
        model = ej.Model(tau=1e-2, zeta=0.11, layout=ej.Chebyshev(c), n_modes=N, n_pressure_modes=M)
        return ej.frf(model, nu, fields="deflection").tip

    out = ej.sweep(tip, coefficients)
    for i in range(coefficients.shape[0]):
        np.testing.assert_allclose(out[i], tip(coefficients[i]), rtol=0, atol=1e-14)


def test_second_call_does_not_recompile(monkeypatch):
    """A new τ, ζ or T value of the same shapes reuses the compiled function."""
    traces = []
    original = _poles.build_prepared

    def counting(*args, **kwargs):
        traces.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(_poles, "build_prepared", counting)
    for tau, zeta in [(0.1, 0.1), (0.2, 0.3), (5.0, 0.0)]:
        ej.response(
            ej.Model(tau=tau, zeta=zeta, n_modes=3, n_pressure_modes=7),
            ej.Step(1.0),
            jnp.linspace(0, 1, 9 + 0),
        )
    assert len(traces) == 1


@pytest.mark.parametrize(
    "parameter",
    [
        "tau",
        pytest.param("zeta", marks=pytest.mark.slow),
        pytest.param("gain", marks=pytest.mark.slow),
    ],
)
@pytest.mark.slow
def test_gradients_match_central_differences(parameter):
    """∂ tip(T)/∂p by reverse mode vs a central difference (h = 1e-6 relative, error O(h²))."""
    base = {"tau": 0.05, "zeta": 0.11, "gain": 1.0}
    T = jnp.linspace(0.0, 5.0, 41)

    def tip_sum(value):
        kwargs = dict(base, **{parameter: value})
        model = ej.Model(layout=LAYOUTS["chebyshev"], n_modes=N, n_pressure_modes=M, **kwargs)
        r = ej.response(model, ej.SmoothedStep(1.0, 0.2), T)
        return jnp.sum(r.tip * jnp.linspace(0.0, 1.0, T.shape[0]))

    p = base[parameter]
    h = 1e-6 * p
    fd = (tip_sum(p + h) - tip_sum(p - h)) / (2 * h)
    grad = jax.grad(tip_sum)(p)
    assert abs(float(grad) - float(fd)) <= 1e-6 * max(1.0, abs(float(fd)))


@pytest.mark.slow
def test_float32_agrees_with_float64(float32):
    """float32 closed form and FRF within float32 accuracy.

    Time response: 2e-5 (≈ 300 ε₃₂ on outputs of size 1/2, summed over ~50 poles). FRF: 1e-4;
    near ν = 0 the direct term and Σ_m C_m c_m are O(1) each and cancel to the truncation
    remainder, so rounding is ~M·ε₃₂·max|term| (measured 2.6e-5 at M = 40).
    """
    model = ej.Model(tau=0.05, zeta=0.11, n_modes=N, n_pressure_modes=M)
    r = ej.response(model, ej.Step(1.0), jnp.linspace(0.0, 20.0, 161), X)
    assert r.deflection.dtype == jnp.float32
    H = ej.frf(model, jnp.linspace(0.0, 50.0, 51), X)
    with jax.enable_x64(True):
        model64 = ej.Model(tau=0.05, zeta=0.11, n_modes=N, n_pressure_modes=M)
        r64 = ej.response(model64, ej.Step(1.0), jnp.linspace(0.0, 20.0, 161), X)
        H64 = ej.frf(model64, jnp.linspace(0.0, 50.0, 51), X)
        assert float(jnp.max(jnp.abs(r.deflection - r64.deflection))) < 2e-5
        assert float(jnp.max(jnp.abs(H.deflection - H64.deflection))) < 1e-4


def test_non_numeric_parameters_are_named():
    with pytest.raises(TypeError, match="Model.tau must be a real number"):
        ej.Model(tau="abc", zeta=0.1)
    with pytest.raises(TypeError, match="Model.zeta must be a real number"):
        ej.Model(tau=1.0, zeta=None)


def _tip_gradient(parameter, value, method="closed"):
    T = jnp.linspace(0.0, 20.0, 41)

    def tip(p):
        kwargs = {"tau": 1e-2, "zeta": 0.11, parameter: p}
        model = ej.Model(n_modes=N, n_pressure_modes=M, **kwargs)
        return ej.response(model, ej.Step(1.0), T, method=method, fields="deflection").tip[20]

    return float(jax.grad(tip)(jnp.asarray(value)))


GRADIENT_CASES = [
    ("tau", 1e-8, "closed"),
    ("tau", 1e-12, "closed"),
    ("tau", 1e-2, "closed"),
    ("zeta", 0.999, "closed"),
    ("tau", 1e-4, "lti"),
]


@pytest.mark.slow
def test_float32_gradients_agree_with_float64(float32):
    """∂tip/∂τ and ∂tip/∂ζ in float32 within 2e-3 relative of float64 (issue 12).

    Before, ``λ c · 1/(s + λ)`` was differentiated as a product whose two terms (size 1/λ)
    cancel; times ``dλ/dτ = −λ/τ`` that left ε/τ: 2.7e7 at τ = 1e-8 and 1.2e12 at τ = 1e-12
    (float64: 0.095), and NaN for lti. Measured now: ≤ 1e-3 relative (ζ = 0.999 the worst).
    """
    values32 = [_tip_gradient(*case) for case in GRADIENT_CASES]
    with jax.enable_x64(True):
        values64 = [_tip_gradient(*case) for case in GRADIENT_CASES]
    for case, g32, g64 in zip(GRADIENT_CASES, values32, values64, strict=True):
        assert np.isfinite(g32), case
        assert abs(g32 - g64) <= 2e-3 * abs(g64), (case, g32, g64)


def test_replace_derives_models_concrete_and_traced():
    # Model.replace is the one way to derive a model: leaves swapped (traced values and a
    # layout of another type accepted), concrete values checked, static changes rebuilt.
    model = ej.Model(tau=1e-2, zeta=0.11, n_modes=4, n_pressure_modes=8)
    assert float(model.replace(gain=2.0).static_deflection(1.0)) == pytest.approx(-1.0, abs=1e-14)
    assert model.replace(n_modes=3).n_modes == 3
    T = jnp.linspace(0.0, 1.0, 3)

    def tip(tau):
        derived = model.replace(tau=tau, layout=ej.ModeIsolating(2))
        return ej.response(derived, ej.Step(1.0), T).tip

    eager = tip(0.02)
    np.testing.assert_allclose(jax.jit(tip)(0.02), eager, rtol=1e-13, atol=1e-15)
    direct = ej.Model(
        tau=0.02, zeta=0.11, n_modes=4, n_pressure_modes=8, layout=ej.ModeIsolating(2)
    )
    np.testing.assert_array_equal(eager, ej.response(direct, ej.Step(1.0), T).tip)
    with pytest.raises(
        ValueError, match=r"Model\.tau must be finite and in \(0\.0, inf\), got -1\.0"
    ):
        model.replace(tau=-1.0)
    with pytest.raises(TypeError, match="no field named 'taux'"):
        model.replace(taux=1.0)
    with pytest.raises(TypeError, match="must be an efn_jax Layout"):
        model.replace(layout=1.0)
