"""Smoke tests of the benchmark scripts (benchmarks/run.py): they run and write well-formed output.

No timing is asserted here — speed is measured by the benchmarks, not by timed tests. What is
asserted: the baselines' state-space model is the library's model (so the recorded ratios
compare like with like), and ``run.py --tiny`` produces the JSON, CSV and markdown it promises.
"""

import importlib.util
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"


@pytest.fixture(scope="module")
def common():
    sys.path.insert(0, str(BENCH))
    try:
        import _common

        yield _common
    finally:
        sys.path.remove(str(BENCH))


@pytest.mark.slow
def test_state_space_matches_closed_form(common):
    """x' = Ax + Bu with the library's outputs reproduces the closed form (eig superposition)."""
    sys.path.insert(0, str(BENCH))
    try:
        from bench_baselines import _eig_frf, _numpy_closed_step
    finally:
        sys.path.remove(str(BENCH))
    m = common.model(1.0, 4, 30, layout=ej.Chebyshev(jnp.asarray([1.0, -0.5, 0.2])))
    A, B, C, D = common.state_space(m)
    assert A.shape == (38, 38) and B.shape == (38, 1) and C.shape == (1, 38) and D.shape == (1, 1)
    T = np.linspace(0.0, 3.0, 31)
    closed = np.asarray(ej.response(m, ej.Step(1.0), T).tip)
    np.testing.assert_allclose(_numpy_closed_step(A, B, C, D, T), closed, atol=1e-11)
    nu = np.linspace(0.0, 50.0, 7)
    frf = np.asarray(ej.frf(m, nu).tip)
    np.testing.assert_allclose(_eig_frf(A, B, C, D, nu), frf, atol=1e-10)


def test_fit_exponent_and_format(common):
    assert common.fit_exponent([1, 2, 4, 8], [3.0, 6.0, 12.0, 24.0]) == pytest.approx(1.0)
    assert common.fmt(None) == "–"
    assert common.fmt(1.5e-5) == "1.50e-05"
    stats, out = common.bench(lambda: jnp.ones(3) * 2.0, repeats=2)
    assert set(stats) >= {"time_s", "compile_s", "repeats"} and stats["time_s"] > 0
    assert float(out[0]) == 2.0


@pytest.mark.slow
def test_run_tiny_writes_well_formed_output(tmp_path, capsys):
    # In this process (run.main), not a subprocess: the same script, arguments and outputs,
    # without a second interpreter importing jax and efn_jax, and with this process's compiled
    # functions (and the persistent cache's) at hand. The subprocess ran with jax's default
    # rank promotion, so the benchmarks run under the same setting here.
    results_md = tmp_path / "RESULTS.md"
    summary = tmp_path / "results.json"
    path = list(sys.path)
    try:
        spec = importlib.util.spec_from_file_location("_bench_run", BENCH / "run.py")
        run = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(run)  # puts benchmarks/ on sys.path, as the script does
        with jax.numpy_rank_promotion("allow"):
            code = run.main(
                [
                    "--tiny",
                    "--only",
                    "accuracy",
                    "baselines",
                    "throughput",
                    "--out",
                    str(tmp_path / "out"),
                    "--results",
                    str(results_md),
                    "--json",
                    str(summary),
                ]
            )
    finally:
        sys.path[:] = path
    assert code == 0, capsys.readouterr().out[-2000:]
    assert jax.config.jax_enable_x64  # the float32 rows restored float64
    full = json.loads((tmp_path / "out" / "results.json").read_text())
    small = json.loads(summary.read_text())
    for data in (full, small):
        assert data["environment"]["mode"] == "tiny"
        assert {"device", "jax", "cpu_count", "date", "dtype"} <= set(data["environment"])
        assert set(data["targets"]) >= {"step", "frf_state_space", "frf_bound", "gradient"}
    rows = small["accuracy"]["rows"]
    assert {r["method"] for r in rows} == {"closed", "lti", "ode", "pde", "fd"}
    for r in rows:
        assert "skipped" in r or (r["time_s"] > 0 and np.isfinite(r["error"]))
    assert any(r["dtype"] == "float32" for r in rows)
    step = small["baselines"]["step"][0]["rows"]
    assert step["solve_ivp Radau"]["error"] < 1e-6  # equal accuracy: the same system
    assert small["throughput"]["gradient"]["finite"]
    text = results_md.read_text()
    for heading in ("# Benchmark results", "## Targets", "## Baselines", "## Throughput", "jax "):
        assert heading in text
    assert (tmp_path / "out" / "accuracy.csv").read_text().startswith("tau,method,label")
    assert (tmp_path / "out" / "error_vs_time.png").stat().st_size > 0


@pytest.mark.slow
def test_core_numpy_baselines_equal_the_library(common):
    """bench_core's numpy step and FRF baselines compute the same truncated model.

    Reference: efn_jax's closed form and FRF (tested elsewhere against DiagonalSystem, mpmath
    and (30)–(31)); a baseline that computed something else would make every ratio in
    RESULTS.md meaningless. Tolerance 1e-12: both sum the same ~40 residues in float64.
    """
    sys.path.insert(0, str(BENCH))
    try:
        from bench_core import NumpyFRF, NumpyStep, _numpy_projections
    finally:
        sys.path.remove(str(BENCH))
    model = ej.Model(
        tau=0.1,
        zeta=0.11,
        layout=ej.Chebyshev(jnp.asarray([1.0, -0.5, 0.2])),
        n_modes=4,
        n_pressure_modes=30,
    )
    projections = _numpy_projections(model)
    T = np.linspace(0.0, 3.0, 31)
    closed = np.asarray(ej.response(model, ej.Step(1.0), T).tip)
    # From T[1] on: at T = 0 the library returns the rest state, the baseline its limit u = 1.
    np.testing.assert_allclose(NumpyStep(projections)(T)[1:], closed[1:], rtol=0, atol=1e-12)
    nu = np.linspace(0.0, 50.0, 7)
    np.testing.assert_allclose(
        NumpyFRF(projections)(nu), np.asarray(ej.frf(model, nu).tip), rtol=0, atol=1e-12
    )
