"""Limits of the linear theory: references in tests/README.md ("Validity")."""

import jax.numpy as jnp
import mpmath as mp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import efn_jax as ej
from efn_jax._analysis._validity import (
    LINEARITY_LIMITS,
    beam_theory_error_estimate,
    elastica,
    linearity_report,
)


def test_uniform_layout_is_a_circular_arc():
    model = ej.Model(tau=1.0, zeta=0.1, gain=3.0, layout=ej.Uniform(0.8), n_pressure_modes=8)
    X = np.linspace(0, 1, 11)
    shape = elastica(model, 0.25, X, thickness_ratio=0.5)
    theta1 = -0.5 * 3.0 * 0.8 * 0.25  # (h/L) κ: θ = θ₁ X
    np.testing.assert_allclose(shape.theta, theta1 * X, atol=1e-14)
    np.testing.assert_allclose(shape.x, np.sin(theta1 * X) / theta1, atol=1e-13)
    np.testing.assert_allclose(shape.z, (1 - np.cos(theta1 * X)) / theta1, atol=1e-13)
    R = 1 / theta1
    np.testing.assert_allclose(np.hypot(shape.x, shape.z - R), abs(R), rtol=1e-13)
    np.testing.assert_allclose(shape.z_linear, theta1 * X**2 / 2, atol=1e-13)
    # Small-deflection limit: tip error Θ²/(2(1 − cos Θ)) − 1 = Θ²/12 + O(Θ⁴).
    expected = theta1**2 / (2 * (1 - np.cos(theta1))) - 1
    np.testing.assert_allclose(shape.tip_error, expected, rtol=1e-10)


@pytest.mark.slow
def test_general_layout_and_pressure_against_solve_ivp():
    layout = ej.Chebyshev(jnp.array([0.5, -0.4, 0.3]))
    model = ej.Model(tau=1.0, zeta=0.1, gain=2.0, layout=layout, n_pressure_modes=8)
    pressure = lambda X: 0.3 * (1 - 0.5 * X**2)  # a quasi-static field P(X)
    X = np.linspace(0, 1, 6)
    shape = elastica(model, pressure, X, thickness_ratio=0.8)

    def field(s, y):
        kappa = -2.0 * float(layout(jnp.asarray(s))) * pressure(s)
        return [0.8 * kappa, np.cos(y[0]), np.sin(y[0])]

    sol = solve_ivp(field, (0, 1), [0, 0, 0], t_eval=X, rtol=1e-12, atol=1e-14, method="DOP853")
    np.testing.assert_allclose(shape.theta, sol.y[0], atol=1e-10)
    np.testing.assert_allclose(shape.x, sol.y[1], atol=1e-10)
    np.testing.assert_allclose(shape.z, sol.y[2], atol=1e-10)


def test_table_i_thresholds():
    """d/L passes 0.1 at 1.0667 bar; the linear tip is within 1 % of the elastica to 1.842 bar.

    Independent: uniform Φ̄ gives a tip angle Θ = (h/L) K Φ̄ p/E, linear tip Θ/2, exact
    (1 − cos Θ)/Θ; solved with mpmath. The issue quotes 1.07 bar and "about 1.85" bar.
    """
    act = ej.Actuator.gamus2018()
    model = ej.Model.from_actuator(act, "water", n_pressure_modes=8)
    hL = float(act.h / act.L)
    per_bar = hL * float(act.gain) * float(act.phi_bar) * 1e5 / float(act.E)  # Θ per bar
    with mp.workdps(30):
        p10 = 0.2 / per_bar
        p1 = float(
            mp.findroot(lambda p: (p * per_bar) ** 2 / (2 * (1 - mp.cos(p * per_bar))) - 1.01, 1.8)
        )
    assert p10 == pytest.approx(1.0667, abs=5e-4)
    assert p1 == pytest.approx(1.842, abs=1e-3)
    P = lambda bar: bar * 1e5 / float(act.E)
    d_over_L = hL * abs(float(model.static_deflection(1.0, P(p10))))
    assert d_over_L == pytest.approx(0.1, rel=1e-9)
    err = lambda bar: float(elastica(model, P(bar), [1.0], thickness_ratio=hL).tip_error)
    assert err(p1) == pytest.approx(0.01, rel=1e-8)
    assert err(0.99 * p1) < 0.01 < err(1.01 * p1)


def test_linear_range_of_table_i_in_closed_form():
    """Where the uniform Table I layout leaves linear theory, per unit pressure.

    Independent: the tip angle Θ = (h/L) K Φ̄ p/E is both the tip slope and twice the tip's
    d/L, so |d|/L = 0.1 and slope = 0.2 rad are both reached at Θ = 0.2 (1.0667 bar, as
    above); the channel strain A_P p/E = 0.25 at p = 0.25 E/A_P (A_P = 9.7: 0.515 bar).
    """
    act = ej.Actuator.gamus2018()
    model = ej.Model.from_actuator(act, "water", n_pressure_modes=8)
    per_pa = float(act.h / act.L) * float(act.gain) * float(act.phi_bar) / float(act.E)
    r = ej.linear_range(model, act)
    assert r["basis"] == "static"
    assert r["pressure_pa"]["deflection_over_length"] == pytest.approx(0.2 / per_pa, rel=1e-12)
    assert r["pressure_pa"]["tip_slope_rad"] == pytest.approx(0.2 / per_pa, rel=1e-9)
    strain = 0.25 * float(act.E) / float(act.A_P)
    assert r["pressure_pa"]["area_strain"] == pytest.approx(strain, rel=1e-12)
    assert r["first"] == "area_strain" and r["first_pressure_pa"] == r["pressure_pa"]["area_strain"]
    assert strain / 1e5 == pytest.approx(0.515, abs=1e-3)


@pytest.mark.slow
def test_linearity_report_table_i():
    act = ej.Actuator.gamus2018()
    model = ej.Model.from_actuator(act, "water", n_modes=6, n_pressure_modes=20)
    T = jnp.linspace(0, 20, 401)
    bar = 1e5 / float(act.E)
    big = linearity_report(model, ej.Step(10 * bar), T, act)
    assert set(big.exceeded) == set(LINEARITY_LIMITS)
    assert big.area_strain == pytest.approx(9.7 * 10 * bar, rel=1e-12)  # A_P·P: 0.485 per bar
    # The peak exceeds the static |d|/L = 0.9375 at 10 bar (overshoot, ζ = 0.11).
    assert 0.9375 < big.peak_deflection_over_length < 2 * 0.9375
    line = big.warning()
    assert "|d|/L" in line and "tip slope" in line and "area strain" in line
    small = linearity_report(model, ej.Step(0.1 * bar), T, act)
    assert small.exceeded == () and small.warning() is None
    np.testing.assert_allclose(
        small.peak_deflection_over_length, big.peak_deflection_over_length / 100, rtol=1e-12
    )
    summary = big.as_dict()
    assert set(summary) >= {"peak_deflection_over_length", "peak_tip_slope_rad", "area_strain"}


def test_linearity_points_and_precomputed_deflection_shape():
    from efn_jax._analysis._validity import linearity_points

    points = linearity_points()
    np.testing.assert_array_equal(points[:21], np.linspace(0.0, 1.0, 21))
    np.testing.assert_allclose(points[21:], [0.998, 0.999, 1.0], rtol=0, atol=1e-15)
    model = ej.Model(tau=0.01, zeta=0.11)
    T = np.linspace(0.0, 1.0, 5)
    with pytest.raises(ValueError, match=r"deflection must have shape .*\(5, 24\).*\(5, 21\)"):
        linearity_report(
            model,
            ej.Step(1.0),
            T,
            thickness_ratio=0.1,
            area_compliance=1.0,
            deflection=np.zeros((5, 21)),
        )


@pytest.mark.slow
def test_tip_slope_quasi_static():
    """A slow ramp settles to the static slope |D'(1)| = K Φ̄ P̄ (uniform layout)."""
    model = ej.Model(tau=0.01, zeta=0.11, gain=2.0, n_modes=6, n_pressure_modes=20)
    T = jnp.linspace(0, 1000, 201)
    report = linearity_report(
        model, ej.SmoothedStep(0.05, 50.0), T, thickness_ratio=0.1, area_compliance=1.0
    )
    # Quasi-static lag of a ramp with rate 1/δ: ~2ζ/(α₁⁴ δ) ≈ 4e-4 of the slope.
    assert report.peak_tip_slope_rad == pytest.approx(0.1 * 2.0 * 0.05, rel=1e-3)
    with pytest.raises(ValueError, match="thickness_ratio"):
        linearity_report(model, ej.Step(1.0), T)


@pytest.mark.slow
def test_beam_theory_error_estimate_brackets_the_real_difference():
    act = ej.Actuator.gamus2018(zeta=0.03)
    groups = act.beam_parameters()
    kw = {"n_modes": 6, "n_pressure_modes": 10, "tau_source": "paper"}
    eb = ej.Model.from_actuator(act, "air", **kw)
    th = ej.Model.from_actuator(act, "air", beam="timoshenko", **kw)
    T = jnp.linspace(0, 20, 801)
    diff = np.abs(
        np.asarray(ej.response(eb, ej.Step(1.0), T).tip - ej.response(th, ej.Step(1.0), T).tip)
    )
    actual = diff.max() / abs(float(eb.static_deflection(1.0)))
    est = beam_theory_error_estimate(eb, 20.0, **groups)
    assert est["highest_mode"] == 6
    assert actual / 3 < est["estimate"] < 3 * actual
    short = beam_theory_error_estimate(eb, 20.0, nu_max=10.0, **groups)
    assert short["highest_mode"] == 1 and short["estimate"] < est["estimate"]
    assert short["frequency_shift"] == pytest.approx(0.00312, abs=1e-5)


@pytest.mark.slow
def test_linearity_in_summary_and_cli_warning(tmp_path):
    """Table I, 10 bar: |d|/L ≈ 1.7 (> 0.1) → one warning line; ``linearity=error`` → exit 2.

    At 1 bar the static d/L is 0.0937 (it passes 0.1 at 1.067 bar) and the step's overshoot
    (ζ = 0.11, at most 2× the static value) carries the peak past 0.1; the channel strain is
    A_P·P ≈ 0.485 > 0.25 (the issue's figure). One line names both.
    """
    import contextlib
    import io
    import json

    from efn_jax import cli

    small = [
        "--set",
        "output.n_times=41",
        "--set",
        "output.frf=false",
        "--set",
        "output.plots=false",
    ]

    def run(*extra, out):
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            code = cli.main(["run", "--out", str(out), *small, *extra])
        return code, err.getvalue()

    code, err = run(out=tmp_path / "one_bar")
    summary = json.loads((tmp_path / "one_bar" / "summary.json").read_text())
    lin = summary["linearity"]
    assert code == 0
    assert 0.0937 < lin["peak_deflection_over_length"] < 2 * 0.0937
    assert abs(lin["area_strain"] - 0.485) < 0.01
    assert err.count("warning") == 1 and "strain" in err and "|d|/L" in err
    # The run computes the report's response inside the scene's one compiled program (its
    # points appended to the output points); the public function solves it on its own.
    # Reference: that separate solve; 1e-12 allows for the two programs' rounding.
    from efn_jax._app._scene import load_scene

    plan = load_scene(None, [small[k] for k in range(1, len(small), 2)])
    alone = linearity_report(plan.model, plan.inlet, plan.T, plan.actuator).as_dict()
    for key in ("peak_deflection_over_length", "peak_tip_slope_rad", "area_strain"):
        assert lin[key] == pytest.approx(alone[key], rel=1e-12, abs=0), key
    assert lin["exceeded"] == alone["exceeded"]

    code, err = run("--set", "inlet.pressure_pa=1e6", out=tmp_path / "ten_bar")
    lin = json.loads((tmp_path / "ten_bar" / "summary.json").read_text())["linearity"]
    assert code == 0 and lin["peak_deflection_over_length"] > 1.0
    assert err.count("\n") == 1 and "warning" in err

    code, err = run(
        "--set", "inlet.pressure_pa=1e6", "--set", "output.linearity=error", out=tmp_path / "strict"
    )
    assert code == 2 and "linearity" in err
    assert not (tmp_path / "strict" / "summary.json").exists()


@pytest.mark.slow
def test_frf_only_physical_scene_reports_static_linearity(tmp_path):
    """A physical scene without a time horizon reports the static numbers at the inlet's peak.

    Table I, uniform Φ̄, 1 bar: the static shape is the parabola D = −KΦ̄P X²/2, so with
    Θ = (h/L)KΦ̄P (0.1875 rad/bar) the peak d/L is Θ/2 (at the tip), the tip slope Θ (the
    one-sided stencil is exact on a parabola), the area strain A_P·P and the elastica tip error
    Θ²/(2(1 − cos Θ)) − 1 (circular arc).
    """
    import contextlib
    import io
    import json

    from efn_jax import cli
    from efn_jax._app._scene import load_scene

    sets = ["output.time_response=false", "output.plots=false", "output.n_nu=5"]
    args = ["run", "--out", str(tmp_path / "frf")]
    for s in sets:
        args += ["--set", s]
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert cli.main(args) == 0
    lin = json.loads((tmp_path / "frf" / "summary.json").read_text())["linearity"]
    plan = load_scene(None, sets)
    assert plan.T is None
    act = plan.actuator
    P = float(plan.inlet.amplitude)
    h_over_L = float(act.h / act.L)
    theta = h_over_L * float(act.gain) * float(act.phi_bar) * P
    assert theta == pytest.approx(0.1875 * P * float(act.E) / 1e5, rel=1e-3)
    assert lin["basis"] == "static"
    assert lin["peak_deflection_over_length"] == pytest.approx(theta / 2, rel=1e-10)
    assert lin["peak_tip_slope_rad"] == pytest.approx(theta, rel=1e-9)
    assert lin["area_strain"] == pytest.approx(float(act.A_P) * abs(P), rel=1e-12)
    exact = theta**2 / (2 * (1 - np.cos(theta))) - 1
    assert lin["elastica_tip_error"] == pytest.approx(exact, rel=1e-6)
    assert lin["exceeded"] == ["area_strain"]  # 0.485 > 0.25 at 1 bar; d/L 0.094 < 0.1


@pytest.mark.slow
def test_run_plots_the_elastica_when_the_linear_tip_is_off_by_more_than_one_percent(tmp_path):
    """``efn-jax run`` (in-process) writes ``elastica.png`` when the linear static tip differs
    from the exact one by > 1 %: at 10 bar (Θ = 1.875 rad, error Θ²/(2(1 − cos Θ)) − 1 = 35 %)
    it does, at 1 bar (0.29 %) it does not."""
    import contextlib
    import io
    import json

    from efn_jax import cli

    def run(out, *extra):
        args = ["run", "--out", str(out), "--set", "output.n_times=41", "--set", "output.frf=false"]
        for s in extra:
            args += ["--set", s]
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            assert cli.main(args) == 0
        return json.loads((out / "summary.json").read_text())

    summary = run(tmp_path / "ten", "inlet.pressure_pa=1e6")
    act = ej.Actuator.gamus2018()
    theta = float(act.h / act.L) * float(act.gain) * float(act.phi_bar) * 1e6 / float(act.E)
    exact = theta**2 / (2 * (1 - np.cos(theta))) - 1
    assert summary["linearity"]["elastica_tip_error"] == pytest.approx(exact, rel=2e-3)
    assert "elastica.png" in summary["files"]
    png = (tmp_path / "ten" / "elastica.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 1000
    summary = run(tmp_path / "one")
    assert summary["linearity"]["elastica_tip_error"] < 0.01
    assert "elastica.png" not in summary["files"]
    assert not (tmp_path / "one" / "elastica.png").exists()
