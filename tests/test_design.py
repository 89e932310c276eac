"""Layout design (efn_jax._design._optimise): objectives, gradients, the optax loop, scenes, studies.

Fast tests use small models (N ≤ 8 beam modes, M ≤ 24 pressure modes); the full studies of
design/*.toml are marked slow.
"""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej
from efn_jax._app import _runs
from efn_jax._design import _loop, _objective, _objectives

ROOT = Path(__file__).resolve().parents[1]
BAND = (0.0, 91.0)  # holds ω_1..ω_3 = 3.5, 22.0, 61.7; below ω_4 = 120.9


def _model(tau=1e-6, n_modes=6, n_pressure_modes=20, layout=None):
    return ej.Model(
        tau=tau,
        zeta=0.11,
        n_modes=n_modes,
        n_pressure_modes=n_pressure_modes,
        layout=layout or ej.Uniform(1.0),
    )


def _corr(layout, mode=2):
    X = jnp.linspace(0.0, 1.0, 401)
    a = np.asarray(layout(X))
    b = np.asarray(ej.ModeIsolating(mode)(X))
    return abs(np.corrcoef(a, b)[0, 1])


# -- measures against independent references ---------------------------------------------


@pytest.mark.slow
def test_mode_isolating_layout_has_no_inviscid_leakage():
    # Ψ_k'' orthogonality: g_n ∝ ∫Ψ_2''Ψ_n'' = α⁴δ — zero leakage up to quadrature.
    model = _model(layout=ej.ModeIsolating(2))
    assert ej.leakage(model, 2, band=BAND, inviscid=True) < 1e-20
    # and the inviscid g equals the model's own coupling (a different quadrature rule)
    np.testing.assert_allclose(
        _objectives._inviscid_g(model), model.coupling().g, rtol=1e-10, atol=1e-14
    )


@pytest.mark.slow
def test_viscous_energies_reduce_to_inviscid_as_tau_vanishes():
    nu, w = _objectives.frequency_rule(
        np.asarray(ej.cantilever_eigenvalues(6)) ** 2, 0.11, band=BAND
    )
    model = _model(tau=1e-7, n_pressure_modes=24)
    viscous = _objectives.modal_energies(model, nu, w, inviscid=False)
    inviscid = _objectives.modal_energies(model, nu, w, inviscid=True)
    np.testing.assert_allclose(viscous, inviscid, rtol=1e-4)


def test_frequency_rule_integrates_a_resonance():
    # ∫₀^∞ |H|² dν for H = ω²/(ω² − ν² + 2iζν) is πω³/(4ζ(ω² − ... )) — compare with a
    # brute-force trapezoid on a very fine grid instead of a formula.
    omega = np.asarray(ej.cantilever_eigenvalues(3)) ** 2
    nu, w = _objectives.frequency_rule(omega, 0.11, band=(0.0, 90.0))
    H = lambda v: omega[1] ** 2 / (omega[1] ** 2 - v**2 + 0.22j * v)
    fine = np.linspace(0.0, 90.0, 2_000_001)
    ref = np.trapezoid(np.abs(H(fine)) ** 2, fine)
    np.testing.assert_allclose(np.sum(w * np.abs(H(nu)) ** 2), ref, rtol=1e-7)


@pytest.mark.slow
@pytest.mark.parametrize("tau", [None, 0.1])
def test_verify_leakage_time_domain_agrees_with_closed_form(tau):
    # Second path: lti response to a Bump, deflection projected on the modes by GL quadrature.
    # Tolerance 1e-2: Simpson on 16 samples per period of ω_N, a 40-unit horizon and the FOH
    # of the bump (max_step = w/64) each contribute < 1e-3.
    theta = ej.SmoothChebyshev(5).init("mode:2")
    layout = ej.Chebyshev(theta + 0.3)  # an imperfect isolator: leakage ~1e-4..1e-1
    model = _model(tau=tau or 1e-6, n_modes=4, n_pressure_modes=16, layout=layout)
    out = ej.verify_leakage(model, 2, inviscid=tau is None, horizon=30.0)
    assert 1e-6 < out["closed"] < 10
    assert out["relative_difference"] < 1e-2, out


# -- gradients ------------------------------------------------------------------------------


def _fd_check(objective, base, parametrisation, theta, weight=0.0, budget="fixed", h=1e-5):
    objective = objective.check(base)

    def f(t):
        model = ej.constrained_model(base, parametrisation, t, budget)
        return objective(model) + parametrisation.penalty(t, weight)

    grad = jax.jit(jax.grad(f))(theta)
    direction = jnp.asarray(np.random.default_rng(0).standard_normal(theta.shape))
    fj = jax.jit(f)
    fd = (fj(theta + h * direction) - fj(theta - h * direction)) / (2 * h)
    exact = jnp.dot(grad, direction)
    assert abs(exact - fd) <= 1e-5 * abs(exact), (float(exact), float(fd))


@pytest.mark.slow
def test_gradients_match_central_differences():
    cheb = ej.SmoothChebyshev(5)
    theta = cheb.init("uniform") + 0.1 * jnp.arange(6.0)
    _fd_check(ej.Isolate(2, band=BAND, inviscid=True), _model(), cheb, theta)
    _fd_check(
        ej.Isolate(2, band=BAND, inviscid=False),
        _model(tau=0.1, n_pressure_modes=16),
        cheb,
        theta,
    )
    _fd_check(ej.Isolate(2, inviscid=False), _model(tau=1.0, n_pressure_modes=16), cheb, theta)
    _fd_check(ej.Eliminate(1, band=BAND), _model(), cheb, theta)
    _fd_check(ej.Eliminate(1, keep_stroke=0.9, band=BAND), _model(), cheb, theta)
    segments = ej.ChannelCounts(8, 3)
    theta_s = segments.init("mode:2") + 0.05
    _fd_check(
        ej.Isolate(2, band=BAND, inviscid=False),
        _model(tau=1e-2, n_pressure_modes=16),
        segments,
        theta_s,
        weight=0.5,
        budget="follow",
    )


# -- the loop --------------------------------------------------------------------------------


@pytest.mark.slow
def test_inviscid_isolation_from_uniform_without_recompiling():
    """Study 1 (N = 10, degree 9): leakage <= 1e-6 and Φ ∝ Ψ_2''; one trace only."""
    before = _loop.TRACE_COUNT["step"]
    objective = ej.Isolate(2, band=BAND, inviscid=True)
    result = ej.optimise(
        objective,
        _model(n_modes=10),
        ej.SmoothChebyshev(9),
        steps=300,
        target=-8.0,
        progress=False,
    )
    assert _loop.TRACE_COUNT["step"] - before == 1  # compiled once for all steps
    assert result.steps >= 5
    assert objective.report(result.model)["leakage"] <= 1e-6
    assert _corr(result.layout) >= 0.999


@pytest.mark.slow
def test_elimination_matches_the_analytic_optimum():
    """Max stroke with ∫Φ² = 1 and ⟨Φ, Ψ_1''⟩ = 0 in P_J: f* = 2 sqrt(1/3 − ⟨u,v⟩²/‖P_J v‖²).

    u = 1 − X (the stroke functional), v = Ψ_1''; ⟨u, v⟩ = Ψ_1(1) (integrate by parts twice).
    The penalty method (weight 1e4) leaves an O(1/weight) excess in f.
    """
    J = 7
    x, w = np.polynomial.legendre.leggauss(64)
    X = 0.5 * (x + 1)
    w = 0.5 * w
    v = np.asarray(ej.mode_shape(jnp.asarray(X), 1, derivative=2))[:, 0]
    basis = np.polynomial.legendre.legvander(x, J) * np.sqrt(2 * np.arange(J + 1) + 1)
    vJ = basis.T @ (w * v)  # coefficients in an orthonormal basis of P_J
    u_dot_v = float(np.sum(w * (1 - X) * v))
    f_star = 2 * np.sqrt(1 / 3 - u_dot_v**2 / np.sum(vJ**2))
    objective = ej.Eliminate(1, penalty=1e4, band=BAND)
    result = ej.optimise(objective, _model(), ej.SmoothChebyshev(J), steps=200, progress=False)
    report = objective.report(result.model)
    assert report["participation_mode"] < 1e-4
    np.testing.assert_allclose(report["stroke_fraction"], f_star, rtol=2e-3)


@pytest.mark.slow
def test_manufacturable_counts_are_rounded_integers():
    counts = ej.ChannelCounts(25, 3)
    result = ej.design(
        ej.Isolate(2, band=BAND, inviscid=True),
        _model(),
        counts,
        "uniform",
        optimizer="adam",
        learning_rate=0.05,
        steps=60,
        rounding=1.0,
        progress=False,
        verify=False,
    )
    c = np.asarray(result.summary["layout"]["counts"])
    assert c.dtype.kind == "i" and np.all(np.abs(c) <= 3) and np.any(c)
    relaxed = np.asarray(result.summary["layout"]["relaxed_counts"])
    assert np.all(np.abs(relaxed) < 3)
    assert result.summary["rounded"]["leakage"] < 0.1 * result.summary["initial"]["leakage"]


@pytest.mark.slow
def test_checkpoint_resume_continues_the_same_run(tmp_path):
    objective = ej.Isolate(2, band=BAND, inviscid=True)
    par = ej.SmoothChebyshev(4)
    kw = dict(optimizer="adam", learning_rate=0.05, tol=0.0, progress=False, checkpoint_every=2)
    full = ej.optimise(objective, _model(), par, steps=6, **kw)
    ej.optimise(objective, _model(), par, steps=4, out_dir=tmp_path, **kw)
    assert (tmp_path / "checkpoint.eqx").exists() and (tmp_path / "history.json").exists()
    resumed = ej.optimise(objective, _model(), par, steps=6, out_dir=tmp_path, resume=True, **kw)
    assert resumed.steps == 6 and len(resumed.history) == 6
    np.testing.assert_allclose(resumed.params, full.params, rtol=1e-12, atol=1e-14)


@pytest.mark.slow
def test_nonfinite_step_stops_and_keeps_last_good(tmp_path):
    def blows_up(model):
        c0 = model.layout.coefficients[0]
        return jnp.where(c0 > 1.3, jnp.nan, -c0)

    result = ej.optimise(
        blows_up,
        _model(),
        ej.SmoothChebyshev(2, normalise="none"),
        optimizer="adam",
        learning_rate=0.1,
        steps=50,
        out_dir=tmp_path,
        progress=False,
        checkpoint_every=1,
    )
    assert result.status.startswith("nonfinite")
    assert np.all(np.isfinite(result.params)) and float(result.params[0]) <= 1.3
    again = ej.optimise(
        lambda m: -m.layout.coefficients[0],
        _model(),
        ej.SmoothChebyshev(2, normalise="none"),
        optimizer="adam",
        steps=result.steps,
        out_dir=tmp_path,
        resume=True,
        progress=False,
    )
    np.testing.assert_allclose(again.params, result.params)


@pytest.mark.slow
def test_keyboard_interrupt_saves(tmp_path):
    def callback(step, value):
        if step == 3:
            raise KeyboardInterrupt

    result = ej.optimise(
        ej.Isolate(2, band=BAND, inviscid=True),
        _model(),
        ej.SmoothChebyshev(4),
        optimizer="adam",
        steps=20,
        out_dir=tmp_path,
        progress=False,
        callback=callback,
        checkpoint_every=100,
    )
    assert result.status == "interrupted" and result.steps == 3
    assert (tmp_path / "checkpoint.eqx").exists()


# -- the objects and the one loop (quick: objectives of the layout's coefficients) --------


def test_objectives_and_parametrisations_are_abstract_and_their_subclasses_final():
    with pytest.raises(TypeError, match="abstract"):
        ej.AbstractObjective()
    with pytest.raises(TypeError, match="abstract"):
        ej.AbstractParametrisation()
    with pytest.raises(TypeError, match="Isolate is final"):

        class _MyIsolate(ej.Isolate):
            pass

    with pytest.raises(TypeError, match="SmoothChebyshev is final"):

        class _MyChebyshev(ej.SmoothChebyshev):
            pass

    for objective in (
        ej.Isolate(2),
        ej.Eliminate(1),
        ej.PeakAt(22.0),
        ej.StrokeFloor(ej.Isolate(2), 0.5),
    ):
        assert isinstance(objective, ej.AbstractObjective)
    assert isinstance(ej.Isolate(2), ej.AbstractModalMeasure)
    for family in (ej.SmoothChebyshev(3), ej.ChannelCounts(4, 2), ej.BoundedChebyshev(3)):
        assert isinstance(family, ej.AbstractParametrisation)
    # the honest defaults: nothing to prepare, the value as the report, no penalty or rounding
    objective = _objective.as_objective(lambda m: jnp.sum(m.layout.coefficients))
    model = _model(layout=ej.Chebyshev([1.0, 0.5]))
    assert objective.check(model) is objective and objective.describe() == "callable"
    assert objective.report(model) == {"objective": 1.5}
    assert ej.SmoothChebyshev(2).rounded_layout(jnp.ones(3)) is None
    assert float(ej.SmoothChebyshev(2).penalty(jnp.ones(3), 1.0)) == 0.0
    with pytest.raises(TypeError, match="objective must be an objective or a callable"):
        _objective.as_objective(1.0)


def test_check_returns_the_prepared_objective_and_leaves_the_original_alone():
    # objects are immutable: check() returns the measure with its frequency rule; the original
    # still works (it builds the rule from the model it is given), with the same energies.
    model = _model(n_modes=4, n_pressure_modes=8)
    measure = ej.Isolate(2, band=BAND, inviscid=True)
    ready = measure.check(model)
    assert measure.rule is None and ready.rule is not None
    nu, w = _objectives.frequency_rule(np.asarray(model.basis.frequencies()), 0.11, band=BAND)
    np.testing.assert_array_equal(ready.rule[0], nu)
    np.testing.assert_array_equal(
        np.asarray(measure.energies(model)), np.asarray(ready.energies(model))
    )


def _coefficient_objective(model):
    # J = Σ (c_j − 0.3 j)²: its minimum is c = 0.3 j (no model solve: compiles in a moment)
    c = model.layout.coefficients
    return jnp.sum((c - 0.3 * jnp.arange(c.shape[0])) ** 2)


def test_any_optax_transformation_is_an_optimizer():
    import optax

    base, family = _model(), ej.SmoothChebyshev(3, normalise="none")
    named = ej.optimise(
        _coefficient_objective, base, family, optimizer="adam", steps=30, tol=0.0, progress=False
    )
    given = ej.optimise(
        _coefficient_objective,
        base,
        family,
        optimizer=optax.adam(0.05),
        steps=30,
        tol=0.0,
        progress=False,
    )
    # the name is parsed to the same transformation: the same iterates, bit for bit
    assert named.steps == given.steps == 30
    np.testing.assert_array_equal(np.asarray(named.params), np.asarray(given.params))
    lbfgs = ej.optimise(_coefficient_objective, base, family, steps=30, progress=False)
    assert lbfgs.status == "converged"
    np.testing.assert_allclose(lbfgs.params, 0.3 * np.arange(4), atol=1e-8)
    with pytest.raises(TypeError, match="optax.GradientTransformation"):
        _loop.optimizer_from_name(3)


def test_cached_step_compiles_once_for_every_problem_of_one_structure():
    import equinox as eqx

    class Shifted(eqx.Module):
        centre: jax.Array

        def __call__(self, x, args):
            return jnp.sum((x - self.centre) ** 2)

    optimizer = _loop.optimizer_from_name("lbfgs")
    before = _loop.TRACE_COUNT["step"]
    for centre in (1.0, 2.0, -3.0):
        step = _loop.CompiledStep(Shifted(jnp.full(3, centre)), optimizer, cache=True)
        run = _loop.minimise(step, jnp.zeros(3), steps=20, stop=[_loop.converged(1e-14)])
        np.testing.assert_allclose(run.theta, centre, rtol=1e-10)
    assert _loop.TRACE_COUNT["step"] - before == 1  # the centre is traced, not compiled in


def test_loop_stops_and_reports():
    loss = lambda x, args: jnp.sum((x - args) ** 2)
    seen = []
    run = _loop.minimise(
        loss,
        jnp.zeros(2),
        optimizer=_loop.optimizer_from_name("adam", 0.1),
        steps=50,
        args=1.0,
        stop=[_loop.reached(1.5)],
        callbacks=[lambda p: seen.append((p.step, p.value))],
    )
    # J(0) = 2 > 1.5, the first Adam step moves each coordinate by 0.1: J = 1.62, then 1.45
    assert run.status == "target" and run.steps == len(seen) == len(run.history)
    assert [k for k, _ in seen] == list(range(1, run.steps + 1))
    assert seen[0][1] == pytest.approx(2.0) and run.history[-1] <= 1.5

    def stop_at_three(progress):
        if progress.step == 3:
            raise StopIteration

    run = _loop.minimise(
        loss, jnp.zeros(2), optimizer=_loop.optimizer_from_name("adam"), steps=9, args=1.0,
        callbacks=[stop_at_three],
    )  # fmt: skip
    assert run.status == "stopped by callback" and run.steps == 3


def test_projected_descent_stops_on_the_feasible_optimum():
    # minimise |x − (2, −1)|² over the box [0, 1]²: the projection of the optimum, (1, 0); at
    # it no projected step descends (stalled), and every iterate is feasible
    loss = lambda x, args: jnp.sum((x - jnp.asarray([2.0, -1.0])) ** 2)
    box = lambda x: jnp.clip(x, 0.0, 1.0)
    run = _loop.minimise(
        loss,
        jnp.asarray([0.5, 0.5]),
        optimizer=_loop.projected_descent(box, 0.25),
        steps=100,
        callbacks=[lambda p: np.testing.assert_array_equal(box(p.theta), p.theta)],
    )
    assert run.status == "stalled" and run.steps < 100
    np.testing.assert_allclose(run.theta, [1.0, 0.0], atol=1e-12)


# -- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: ej.ChannelCounts(25, 0), "c_max"),
        (lambda: ej.Isolate(12, band=BAND).check(_model()), "mode 12"),
        (lambda: ej.Isolate(2, band=(0.0, 500.0)).check(_model()), "highest mode"),
        (lambda: ej.Isolate(2, band=(30.0, 50.0)).check(_model()), "resonance"),
        (lambda: ej.Eliminate(1, keep_stroke=1.5), "keep_stroke"),
        (lambda: ej.SmoothChebyshev(3, normalise="l3"), "normalise"),
    ],
)
def test_infeasible_constraints_raise_before_optimising(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_scene_errors_name_file_and_key(tmp_path):
    from efn_jax._app._scene import SceneError

    path = tmp_path / "bad.toml"
    path.write_text("[model]\ntau = 0.1\n[solver]\nn_modes = 6\n[design]\nmdoe = 2\n")
    with pytest.raises(SceneError, match=r"bad.toml: \[design\] mdoe: .*did you mean 'mode'"):
        _runs.run_design_scene(path, tmp_path / "out")
    path.write_text("[model]\ntau = 0.1\n[solver]\nn_modes = 6\n[design]\nc_max = 0\n")
    with pytest.raises(SceneError, match=r"\[design\] c_max"):
        _runs.run_design_scene(path, tmp_path / "out")
    path.write_text(
        "[model]\ntau = 0.1\n[solver]\nn_modes = 6\nn_pressure_modes = 10\n"
        "[design]\nmode = 8\nband = [0, 50]\n"
    )
    with pytest.raises(SceneError, match=r"\[design\]: mode 8"):
        _runs.run_design_scene(path, tmp_path / "out")


@pytest.mark.slow
def test_run_design_scene_writes_outputs(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(
        "[model]\ntau = 1e-6\nzeta = 0.11\n[solver]\nn_modes = 5\nn_pressure_modes = 10\n"
        "[design]\nmode = 2\nband = [0.0, 91.0]\ndegree = 4\nsteps = 5\nverify = false\n"
    )
    summary = _runs.run_design_scene(path, tmp_path / "out")
    for name in (
        "layout.csv",
        "layout.json",
        "summary.json",
        "checkpoint.eqx",
        "layout.png",
        "frf.png",
        "participation.png",
    ):
        assert (tmp_path / "out" / name).exists(), name
    assert summary["steps"] == 5
    csv = np.loadtxt(tmp_path / "out" / "layout.csv", delimiter=",", skiprows=1)
    assert csv.shape == (501, 2)


# -- the studies (design/*.toml), full size ------------------------------------------------


@pytest.mark.slow
def test_study1_scene(tmp_path):
    s = _runs.run_design_scene(ROOT / "design/01_isolate_mode2_inviscid.toml", tmp_path)
    assert s["final"]["leakage"] <= 1e-6
    coefficients = s["layout"]["coefficients"]
    assert _corr(ej.Chebyshev(coefficients)) >= 0.999
    assert s["verification"]["relative_difference"] < 1e-2


@pytest.mark.slow
def test_study2_scene(tmp_path):
    s = _runs.run_design_scene(ROOT / "design/02_eliminate_mode1.toml", tmp_path)
    assert s["final"]["participation_mode"] < 1e-4
    assert s["final"]["stroke_fraction"] > 0.15


@pytest.mark.slow
@pytest.mark.parametrize("name", ["03_isolate_mode2_tau0p1", "03_isolate_mode2_tau1"])
def test_study3_scene(tmp_path, name):
    s = _runs.run_design_scene(ROOT / f"design/{name}.toml", tmp_path)
    # the start is the Chebyshev fit of Ψ_2'': the optimum must beat it
    assert s["final"]["leakage"] < s["initial"]["leakage"]
    assert s["verification"]["relative_difference"] < 1e-2


@pytest.mark.slow
@pytest.mark.parametrize("case", ["inviscid", "water"])
def test_study4_scene(tmp_path, case):
    s = _runs.run_design_scene(ROOT / f"design/04_segments_mode2_{case}.toml", tmp_path)
    assert s["rounded"]["leakage"] < 0.1 * s["initial"]["leakage"]
    assert max(abs(c) for c in s["layout"]["counts"]) <= 3
