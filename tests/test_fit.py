"""Calibration (`efn_jax._fit._fit`): recovery of ζ, K, τ (and δ) from noisy synthetic data.

References and tolerances:

* Synthetic data are the model's own closed-form response (or, for the independent check, the
  appendix finite-difference scheme) plus Gaussian noise with σ = 1% of the steady tip
  deflection. A correct estimator with correct Gauss–Newton errors has each estimate within
  3 standard errors of the truth with probability ≈ 99.7% (the seeds are fixed, so the tests
  are deterministic); "within 2%" is the issue's accuracy target, met where the data carry
  the information (the standard error is then ≲ 0.7%).
* τ = 1e-2 from a step response: the fluid lag τ/β₁² ≈ 4e-3 is far below the first period
  (≈ 1.8), so the step response barely depends on τ and its standard error is ~10% with
  400 samples; ζ and K are still within 2%, τ within 3 standard errors. The stepped-sine FRF
  up to ν = 300 (past the pressure cut-off β₁²/τ ≈ 250) recovers τ = 1e-2 within 2%.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import efn_jax as ej
from efn_jax import (
    DataError,
    FrequencyData,
    SmoothedRelease,
    TimeSeries,
    fit,
    read_data,
    run_fit_scene,
    write_data,
)

N, M = 8, 32  # beam and pressure modes of the fitted (and data-generating) model
T_GRID = np.linspace(0.0, 15.0, 400)
TRUTH = {"zeta": 0.11, "gain": 1.0}
NOISE = 0.01 * 0.5  # 1% of the steady tip deflection K/2


def _model(tau, zeta=0.11, gain=1.0):
    return ej.Model(tau=tau, zeta=zeta, gain=gain, n_modes=N, n_pressure_modes=M)


def _start(tau):
    """A deliberately wrong starting point: τ ×1.5, ζ = 0.15, K = 0.8."""
    return _model(1.5 * tau, zeta=0.15, gain=0.8)


def _noisy(clean, seed, scale=NOISE):
    return clean + scale * np.random.default_rng(seed).standard_normal(clean.shape)


def _check(result, truth, rel=0.02, k=3.0, names=None):
    for name in names or result.names:
        est, se, true = result.estimates[name], result.stderr[name], truth[name]
        assert abs(est - true) <= k * se, (name, est, se, true)
        if rel is not None:
            assert abs(est - true) <= rel * abs(true), (name, est, true)


@pytest.fixture(scope="module")
def step_tau1():
    clean = np.asarray(ej.response(_model(1.0), ej.Step(1.0), T_GRID).tip)
    return clean


@pytest.mark.slow
def test_step_tau_1_recovered(step_tau1):
    data = TimeSeries(T_GRID, _noisy(step_tau1, 0))
    result = fit(data, _start(1.0), ej.Step(1.0))
    assert result.converged
    _check(result, {**TRUTH, "tau": 1.0})
    # σ estimate ≈ the injected noise (χ² with 397 dof: ±7% at 2σ)
    assert abs(result.sigma / NOISE - 1) < 0.1
    assert np.allclose(np.diag(result.correlation), 1.0)


@pytest.mark.slow
def test_step_tau_small_and_frf():
    tau = 1e-2
    clean = np.asarray(ej.response(_model(tau), ej.Step(1.0), T_GRID).tip)
    result = fit(TimeSeries(T_GRID, _noisy(clean, 1)), _start(tau), ej.Step(1.0))
    _check(result, {**TRUTH, "tau": tau}, names=("zeta", "gain"))
    _check(result, {**TRUTH, "tau": tau}, rel=None, names=("tau",))
    assert result.stderr["tau"] / tau > 0.03  # the step barely sees τ = 1e-2

    # stepped sine: 1% complex multiplicative noise on D/P̄
    nu = np.geomspace(0.3, 300.0, 60)
    H = np.asarray(ej.frf(_model(tau), nu).tip)
    rng = np.random.default_rng(2)
    noise = 0.01 * (rng.standard_normal(nu.size) + 1j * rng.standard_normal(nu.size))
    Hn = H * (1.0 + noise)
    data = FrequencyData(nu, np.abs(Hn), np.angle(Hn))
    frf_fit = fit(data, _start(tau))
    _check(frf_fit, {**TRUTH, "tau": tau})
    assert abs(frf_fit.sigma / 0.01 - 1) < 0.15


@pytest.fixture(scope="module")
def fd_release():
    """Smoothed release (paper §V) computed by the appendix finite differences."""
    inlet = SmoothedRelease(1.0, 0.3)
    r = ej.response(_model(1.0), inlet, T_GRID, method="fd", n_grid=48)
    return np.asarray(r.tip)


@pytest.mark.slow
def test_release_smoothed_fd_data(fd_release):
    """fd (independent of the modal solution) release data → ζ, K, τ, δ by the closed form.

    fd's discretisation error at n_grid = 48 (O(ΔX²), ~1e-4 of the tip) is well below the
    1% noise, so it does not bias the estimates beyond their standard errors.
    """
    data = TimeSeries(T_GRID, _noisy(fd_release, 3))
    inlet = SmoothedRelease(1.0, 0.2)
    result = fit(data, _start(1.0), inlet, params=("zeta", "gain", "tau", "delta"))
    print({n: (result.estimates[n], result.stderr[n]) for n in result.names})
    _check(result, {**TRUTH, "tau": 1.0, "delta": 0.3}, rel=None)
    _check(result, {**TRUTH, "tau": 1.0}, names=("zeta", "gain"))
    # τ and δ both low-pass the inlet (correlated): τ is determined to ~1.5% here, within 3%
    assert result.stderr["tau"] < 0.02
    _check(result, {**TRUTH, "tau": 1.0}, rel=0.03, names=("tau",))
    # the sharp release (δ → 0) cannot fit these data as well
    sharp = fit(data, _start(1.0), ej.Release(1.0))
    assert sharp.rss > 1.5 * result.rss


@pytest.mark.slow
def test_smoothed_release_is_steady_minus_smoothed_step():
    model = _model(0.5)
    T = np.linspace(0, 5, 30)
    rel = ej.response(model, SmoothedRelease(0.7, 0.2), T).tip
    step = ej.response(model, ej.SmoothedStep(0.7, 0.2), T).tip
    steady = float(model.static_deflection(1.0, 0.7))
    np.testing.assert_allclose(rel, steady - step, atol=1e-10)


@pytest.mark.slow
def test_sampled_inlet_from_file_si(tmp_path):
    """A file with a p_in column (SI) → Samples inlet, exact first-order hold (lti)."""
    act = ej.Actuator.gamus2018()
    params = act.model_parameters("water")
    model = ej.Model(
        tau=params["tau"],
        zeta=params["zeta"],
        gain=params["gain"],
        layout=ej.Uniform(params["phi_bar"]),
        length_ratio=params["length_ratio"],
        n_modes=N,
        n_pressure_modes=M,
    )
    P = 0.05 * (-np.expm1(-T_GRID / 0.3))  # 1 bar, smoothed
    clean = np.asarray(ej.response(model, ej.SmoothedStep(0.05, 0.3), T_GRID).tip)
    steady = abs(float(model.static_deflection(1.0, 0.05)))
    data = TimeSeries(T_GRID, _noisy(clean, 4, 0.01 * steady), P)
    path = tmp_path / "sampled.csv"
    write_data(path, data, actuator=act, units="si", comments=["fluid: water"])
    back = read_data(path, actuator=act)
    np.testing.assert_allclose(back.T, data.T, rtol=1e-9)
    start = ej.Model(
        tau=2 * params["tau"],
        zeta=0.2,
        gain=0.7 * params["gain"],
        layout=ej.Uniform(params["phi_bar"]),
        length_ratio=params["length_ratio"],
        n_modes=N,
        n_pressure_modes=M,
    )
    result = fit(back, start, actuator=act, fluid="water")
    truth = {"zeta": params["zeta"], "gain": params["gain"], "tau": params["tau"]}
    _check(result, truth)
    # implied physical parameters: the actuator's own λ and A_P, within the same 2%
    assert abs(result.physical["lam"]["value"] / float(act.lam) - 1) < 0.02
    assert abs(result.physical["A_P"]["value"] / float(act.A_P) - 1) < 0.02
    assert abs(result.physical["mu"]["value"] / 1e-3 - 1) < 0.02

    paths = ej.write_fit(result, tmp_path / "out")
    summary = json.loads(open(paths["summary"]).read())
    assert summary["estimates"]["tau"] == pytest.approx(result.estimates["tau"])
    assert summary["physical"]["lam"]["unit"] == "1"
    assert (tmp_path / "out" / "fit.png").stat().st_size > 1000


@pytest.mark.slow
def test_time_offset():
    """A step applied at T₀ = 0.37 on the data clock: fit T₀ with ζ, K, τ."""
    clean = np.asarray(ej.response(_model(1.0), ej.Step(1.0), np.maximum(T_GRID - 0.37, 0)).tip)
    data = TimeSeries(T_GRID, _noisy(clean, 5))
    result = fit(
        data, _start(1.0), ej.Step(1.0), params=("zeta", "gain", "tau", "t0"), initial={"t0": 0.2}
    )
    print({n: (result.estimates[n], result.stderr[n]) for n in result.names})
    _check(result, {**TRUTH, "tau": 1.0, "t0": 0.37}, rel=None)
    _check(result, {**TRUTH, "t0": 0.37}, names=("zeta", "gain", "t0"))
    # T₀ and τ both delay the response (correlated): τ within 3%
    _check(result, {"tau": 1.0}, rel=0.03, names=("tau",))


# ----------------------------------------------------------------------------------------
# bad data files

GOOD = "# units: nondimensional\nT,D\n0,0\n0.1,-0.01\n0.2,-0.02\n0.3,-0.03\n0.4,-0.04\n"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("T,D\n0,0\n", "missing the units line"),
        ("# units: metric\nT,D\n0,0\n", "units 'metric' unknown"),
        (GOOD.replace("0.2,-0.02", "0.2,nan"), r"line 5: column 'D' is not finite"),
        (GOOD.replace("0.2,-0.02", "0.2,"), r"line 5: column 'D': '' is not a number"),
        (GOOD.replace("0.3,-0.03", "0.15,-0.03"), r"line 6: T = 0.15 does not exceed"),
        (GOOD.replace("T,D", "T,Dx"), r"unknown column 'Dx' \(did you mean 'D'\?\)"),
        (GOOD.replace("T,D", "t,D"), r"unknown column 't' \('t' is a column of '# units: si'"),
        (GOOD.replace("T,D", "T,phase"), "mixes time-series columns"),
        (GOOD.replace("T,D", "T,P_in"), r"missing column\(s\) \['D'\]"),
        (GOOD.replace("0.1,-0.01", "0.1,-0.01,3"), "line 4: 3 fields, the header has 2"),
        (GOOD.replace("0,0\n", "-1,0\n"), "line 3: T = -1.0 is negative"),
        (GOOD.replace("nondimensional", "si").replace("T,D", "t,d"), "need an actuator"),
        ("# units: nondimensional\nnu,magnitude,phase\n1,0,0\n", "line 3: magnitude must be > 0"),
    ],
)
def test_bad_files(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=match) as info:
        read_data(path)
    assert str(path) in str(info.value)


def test_too_few_points(tmp_path):
    path = tmp_path / "few.csv"
    path.write_text("# units: nondimensional\nT,D\n0,0\n0.1,-0.01\n0.2,-0.02\n0.3,-0.03\n")
    data = read_data(path)
    with pytest.raises(DataError, match=r"4 data points are too few to fit 3 parameters"):
        fit(data, _model(1.0), ej.Step(1.0))


@pytest.mark.slow
def test_bad_parameters(step_tau1):
    data = TimeSeries(T_GRID, step_tau1)
    with pytest.raises(ValueError, match=r"unknown fit parameter 'zta' \(did you mean 'zeta'"):
        fit(data, _model(1.0), ej.Step(1.0), params=("zta",))
    with pytest.raises(ValueError, match="'delta' needs a SmoothedStep or SmoothedRelease"):
        fit(data, _model(1.0), ej.Step(1.0), params=("delta",))
    with pytest.raises(ValueError, match="initial zeta must be in"):
        fit(data, _model(1.0), ej.Step(1.0), initial={"zeta": 1.5})


# ----------------------------------------------------------------------------------------
# coverage of the 1σ intervals (50 noise seeds per τ)


@pytest.mark.slow
@pytest.mark.parametrize("tau", [1e-2, 1.0])
def test_coverage_50_seeds(tau):
    """Fraction of |θ̂ − θ| ≤ se over 50 seeds: ≈ 68% for correct standard errors.

    Binomial(50, 0.683) has a standard deviation of 6.6%, so 0.683 ± 3·0.066 is accepted for
    each parameter.
    """
    clean = np.asarray(ej.response(_model(tau), ej.Step(1.0), T_GRID).tip)
    truth = {**TRUTH, "tau": tau}
    hits = {n: 0 for n in truth}
    for seed in range(50):
        result = fit(TimeSeries(T_GRID, _noisy(clean, 100 + seed)), _start(tau), ej.Step(1.0))
        for n in truth:
            hits[n] += abs(result.estimates[n] - truth[n]) <= result.stderr[n]
    coverage = {n: h / 50 for n, h in hits.items()}
    print(f"tau={tau}: 1σ coverage {coverage}")
    for n, c in coverage.items():
        assert abs(c - 0.683) <= 0.2, (n, c)


# ----------------------------------------------------------------------------------------
# scenes


def test_fit_table_errors():
    from efn_jax._app._schema import SceneError, validate

    with pytest.raises(SceneError) as info:
        validate(
            {"fit": {"parms": ["zeta"], "params": ["zeta", "gian"], "release": "smooth"}},
            "s.toml",
            Path("."),
        )
    lines = str(info.value).splitlines()
    assert "s.toml: [fit] parms: unknown key (did you mean 'params'?)" in lines[0]
    assert "unknown parameter 'gian' (did you mean 'gain'?)" in lines[1]
    assert "[fit] release: unknown value 'smooth' (did you mean 'smoothed'?)" in lines[2]


@pytest.mark.slow
def test_run_fit_scene(tmp_path, step_tau1):
    scene = tmp_path / "s.toml"
    scene.write_text(
        "[model]\ntau = 1.5\nzeta = 0.15\ngain = 0.8\n[inlet]\nkind = 'step'\n"
        f"[fit]\nn_modes = {N}\nn_pressure_modes = {M}\ndata = 'd.csv'\n"
    )
    write_data(tmp_path / "d.csv", TimeSeries(T_GRID, _noisy(step_tau1, 0)))
    out = run_fit_scene(scene, out_dir=tmp_path / "out")
    _check(out["result"], {**TRUTH, "tau": 1.0})
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["scene"]["name"] == "s" and summary["converged"]
