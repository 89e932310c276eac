"""The ``efn-jax`` command end to end, in temporary folders.

The commands run in process (``efn_jax.cli.main``, its output captured), so they share the
test session's compiled functions; one test starts the real ``python -m efn_jax.cli`` process
to check the entry point, its exit code and its stderr. That subprocess reads the session's
persistent compilation cache (``conftest.py`` exports its location).
"""

import contextlib
import csv
import io
import json
import struct
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import efn_jax as ej
from efn_jax import cli
from efn_jax._app._scene import load_scene

ROOT = Path(__file__).parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
SMALL = ["--set", "output.n_times=41", "--set", "output.n_nu=30"]


def efn(*args):
    """Run ``efn-jax ARGS`` in process; the exit code and what it printed."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main([str(a) for a in args])
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def png_size(path):
    with open(path, "rb") as handle:
        head = handle.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "default"
    result = efn("run", "--out", out, *SMALL, "--set", "output.X=[0.5, 1.0]")
    assert result.returncode == 0, result.stderr
    return out


def test_help_on_every_subcommand(capsys):
    for args in ([], ["run"], ["reproduce"], ["info"]):
        with pytest.raises(SystemExit) as info:
            cli.main([*args, "--help"])
        assert info.value.code == 0 and "usage: efn-jax" in capsys.readouterr().out


def test_run_default_writes_files(default_run):
    names = {p.name for p in default_run.iterdir()}
    assert {
        "response.csv",
        "response_si.csv",
        "frf.csv",
        "frf_si.csv",
        "summary.json",
        "response.png",
        "frf.png",
        "layout.png",
    } <= names
    assert not [n for n in names if n.endswith(".tmp")]
    assert png_size(default_run / "response.png") == (960, 600)
    assert png_size(default_run / "frf.png") == (960, 750)
    assert png_size(default_run / "layout.png") == (960, 630)
    summary = json.loads((default_run / "summary.json").read_text())
    assert summary["model"]["method"] == "closed"
    assert summary["derived"]["tau"] == pytest.approx(1e-2)
    # Table I is Timoshenko here: f1 = ω₁Ω/(2π) with the Timoshenko ω₁ (0.31 % below EB's 2.0664)
    from efn_jax._core._timoshenko import timoshenko_frequencies

    omega1 = timoshenko_frequencies(1, 3.0e-4, 1.05e-3)[0]
    scale = summary["derived"]["omega_rad_per_s"] / (2 * np.pi)
    assert summary["derived"]["f1_hz"] == pytest.approx(omega1 * scale, rel=1e-6)
    assert summary["derived"]["f1_hz"] == pytest.approx(2.0600, rel=1e-4)
    assert summary["error_estimate"]["time_response"]["estimate"] <= 1e-3
    # Table I is thick (h/L = 0.06): the planner chose Timoshenko and says why (issue 13)
    assert summary["model"]["beam"] == "timoshenko"
    assert summary["model"]["beam_choice"]["estimate"] > 1e-3
    assert summary["wall_s"]["total"] > 0


@pytest.mark.slow
def test_csv_matches_python_api(default_run):
    with open(default_run / "response.csv") as handle:
        header = next(csv.reader(handle))
    assert header == ["T", "D(X=0.5)", "D(X=1)"]
    data = np.loadtxt(default_run / "response.csv", delimiter=",", skiprows=1)
    plan = load_scene(overrides=["output.n_times=41", "output.n_nu=30", "output.X=[0.5, 1.0]"])
    r = ej.response(plan.model, plan.inlet, plan.T, plan.X, method=plan.method)
    np.testing.assert_allclose(data[:, 0], plan.T, rtol=1e-11)
    np.testing.assert_allclose(data[:, 1:], np.asarray(r.deflection), rtol=1e-10, atol=1e-12)

    with open(default_run / "frf.csv") as handle:
        header = next(csv.reader(handle))
    assert header == ["nu", "|D|(X=0.5)", "arg D(X=0.5)", "|D|(X=1)", "arg D(X=1)"]
    data = np.loadtxt(default_run / "frf.csv", delimiter=",", skiprows=1)
    f = np.asarray(ej.frf(plan.model, plan.nu, plan.X).deflection)
    np.testing.assert_allclose(data[:, 0], plan.nu, rtol=1e-11)
    np.testing.assert_allclose(data[:, 3], np.abs(f[:, 1]), rtol=1e-10)
    np.testing.assert_allclose(data[:, 4], np.angle(f[:, 1]), rtol=1e-9, atol=1e-10)


@pytest.mark.slow
def test_existing_output_folder(default_run):
    result = efn("run", "--out", default_run, *SMALL)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "--force" in result.stderr
    (default_run / "mine.txt").write_text("keep")
    result = efn(
        "run",
        "--out",
        default_run,
        "--force",
        *SMALL,
        "--set",
        "output.frf=false",
        "--set",
        "output.plots=false",
        "--set",
        "solver.error_estimate=false",
    )
    assert result.returncode == 0, result.stderr
    names = {p.name for p in default_run.iterdir()}
    assert "mine.txt" in names and "frf.csv" not in names and "response.csv" in names
    assert "response.png" not in names


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[output]\nt_ned = 3.0\n", "[output] t_ned: unknown key (did you mean 't_end'?)"),
        ('[actuator]\nE = "soft"\n', "[actuator] E: expected a number"),
        ("[actuator]\nL = -0.2\n", "[actuator] L: must be > 0, got -0.2"),
        ('[inlet]\nkind = "samples"\nfile = "missing.csv"\n', "[inlet] file: file not found"),
    ],
    ids=["unknown-key", "wrong-type", "negative-length", "missing-file"],
)
def test_bad_scene_exits_2(tmp_path, text, expected):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    result = efn("run", scene, "--out", tmp_path / "out")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"{scene}: ") and expected in lines[0]
    assert "Traceback" not in result.stderr


def test_info():
    result = efn("info", "--set", "fluid.name=glycerol", "--set", "fluid.tau_source=table")
    assert result.returncode == 0, result.stderr
    assert "regime: quasi-static" in result.stdout and "method = closed" in result.stdout
    # The planner chooses Timoshenko for Table I: f₁ = ω₁Ω/(2π) = 2.05998 Hz (EB: 2.066)
    assert "f₁ = 2.06 Hz, f₂ = 12.68 Hz, timoshenko beam" in result.stdout
    result = efn("info", "--json")
    info = json.loads(result.stdout)
    assert info["model"]["method"] == "closed" and info["derived"]["regime"] == "coupled"


def test_internal_error_exits_1(monkeypatch, capsys, tmp_path):
    def boom(plan):
        raise RuntimeError("kaboom")

    monkeypatch.setattr("efn_jax._app._execute.execute", boom)
    assert cli.main(["run", "--out", str(tmp_path / "o"), *SMALL]) == 1
    err = capsys.readouterr().err
    assert "internal error: RuntimeError: kaboom" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "path", [None, *EXAMPLES], ids=lambda p: "default" if p is None else p.stem
)
@pytest.mark.slow
def test_every_scene_runs(path, tmp_path):
    # In-process (shares the jit cache); small grids, few modes, no figures or error estimate.
    args = [
        "run",
        *([str(path)] if path else []),
        "--out",
        str(tmp_path / "o"),
        *SMALL,
        "--set",
        "solver.n_modes=6",
        "--set",
        "solver.n_pressure_modes=40",
        "--set",
        "solver.error_estimate=false",
        "--set",
        "output.plots=false",
    ]
    assert cli.main(args) == 0
    assert (tmp_path / "o" / "summary.json").exists()


@pytest.mark.slow
def test_reproduce(tmp_path):
    result = efn("reproduce", "--out", tmp_path / "rep")
    assert result.returncode == 0, result.stderr
    for name in (
        "fig2_step_response",
        "fig3_frf",
        "fig4a_snapshots",
        "fig4b_frf",
        "fig4_layout",
        "fig6_stepped_sine",
    ):
        assert png_size(tmp_path / "rep" / f"{name}.png")[0] >= 900
        note = json.loads((tmp_path / "rep" / f"{name}.json").read_text())
        assert note["wall_s"] > 0
    note = json.loads((tmp_path / "rep" / "fig6_stepped_sine.json").read_text())
    assert note["max_relative_difference"] < 1e-2


@pytest.mark.slow
def test_fit_command_recovers_the_example_and_rejects_bad_data(tmp_path):
    scene = ROOT / "examples" / "data" / "release_water.toml"
    data = ROOT / "examples" / "data" / "release_water_si.csv"
    done = efn("fit", scene, "--data", data, "--out", tmp_path / "fit")
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "fit" / "summary.json").read_text())
    # make_data.py generated the file with ζ = 0.11 (fd, Table I water, 1% noise).
    assert abs(summary["estimates"]["zeta"] - 0.11) < 3 * summary["stderr"]["zeta"] + 2e-3
    # The fitted model's static linearity at the 1 bar release. Reference: the closed forms of
    # the uniform layout, |d|/L = (h/L)·K·Φ̄·P/2 at the tip (D_s = −K Φ̄ P X²/2) and A_P·P, with
    # the fitted K, Table I's h/L = 0.06, A_P·E = 9.7 and Φ̄ (P = 1e5 Pa / E).
    lin = summary["linearity"]
    act = ej.Actuator.gamus2018()
    P = 1e5 / float(act.E)
    K = summary["estimates"]["gain"]
    phi_bar = float(ej.Model.from_actuator(act, "water").layout.value)
    assert lin["basis"] == "static"
    expected = 0.06 * K * phi_bar * P / 2
    assert lin["peak_deflection_over_length"] == pytest.approx(expected, rel=1e-9)
    assert lin["area_strain"] == pytest.approx(float(act.A_P) * P, rel=1e-12)
    bad = tmp_path / "bad.csv"
    bad.write_text("# units: si\nt,d\n0.0,0.0\n0.1,nan\n0.2,0.001\n")
    done = efn("fit", scene, "--data", bad, "--out", tmp_path / "fit2")
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "line 4" in done.stderr


@pytest.mark.slow
def test_design_command_isolates_mode_2(tmp_path):
    scene = ROOT / "design" / "01_isolate_mode2_inviscid.toml"
    done = efn("design", scene, "--out", tmp_path / "d")
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert summary["final"]["leakage"] < 1e-6
    assert summary["verification"]["relative_difference"] < 1e-2
    assert (tmp_path / "d" / "layout.csv").exists()


def test_design_command_bad_scene_exits_2(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text(
        (ROOT / "design" / "01_isolate_mode2_inviscid.toml")
        .read_text()
        .replace("\nmode =", "\nmdoe =", 1)
    )
    done = efn("design", scene, "--out", tmp_path / "d")
    assert done.returncode == 2, done.stderr
    assert "bad.toml" in done.stderr and "\n" not in done.stderr.strip()


def test_entry_point_in_a_subprocess(tmp_path):
    # The installed command as a user starts it: exit 2 and one line on stderr for a bad scene,
    # no traceback (the in-process tests above check every other behaviour).
    scene = tmp_path / "bad.toml"
    scene.write_text("[output]\nt_ned = 3.0\n")
    result = subprocess.run(
        [sys.executable, "-m", "efn_jax.cli", "run", str(scene), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"{scene}: ")
    assert "[output] t_ned: unknown key (did you mean 't_end'?)" in lines[0]
    assert "Traceback" not in result.stderr and result.stdout == ""
