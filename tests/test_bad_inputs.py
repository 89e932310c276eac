"""Bad inputs, as a hostile user gives them: every one is exit 2 and one line naming the fault.

Each case of :data:`CASES` runs the CLI in-process (``efn_jax.cli.main``) in a fresh folder and
must give exit code 2, exactly one line on stderr, no traceback, and the stated text (the
table, the key or file, and what is allowed). The table of cases with their messages is in
tests/README.md ("Bad inputs"); ``python tests/test_bad_inputs.py`` prints it, with the
verdict of each case (clean / wrong code / silent) for the efn_jax on ``sys.path``.

The reference is the CLI contract of the project (exit 2 + one line for an input fault,
exit 1 only for internal errors, never a file from a failed run), not a computed value.
Cases that need a computation use tiny sizes (N ≤ 4, M ≤ 8, ≤ 41 time points).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: --set options for tiny, fast computations.
TINY = [
    "--set",
    "solver.n_modes=4",
    "--set",
    "solver.n_pressure_modes=8",
    "--set",
    "output.n_times=11",
    "--set",
    "output.frf=false",
    "--set",
    "output.plots=false",
    "--set",
    "solver.error_estimate=false",
]
MODEL = "[model]\ntau = 0.01\n"
DESIGN = (
    "[model]\ntau = 1e-6\nzeta = 0.11\n[solver]\nn_modes = 5\nn_pressure_modes = 10\n"
    "[design]\nmode = 2\nband = [0.0, 91.0]\ndegree = 4\nsteps = 2\nverify = false\n"
    "figures = false\n"
)
FIT = (
    "[model]\ntau = 0.5\nzeta = 0.2\n[inlet]\nkind = 'step'\n"
    "[fit]\nn_modes = 4\nn_pressure_modes = 8\n"
)
SI_FIT = (
    "[actuator]\npreset = 'gamus2018'\n[fluid]\nname = 'water'\n[inlet]\nkind = 'step'\n"
    "pressure_pa = 1e5\n[solver]\nn_modes = 4\nn_pressure_modes = 8\n"
    "[fit]\nparams = ['zeta', 'gain']\nn_modes = 4\nn_pressure_modes = 8\n"
)


def _mm_data(folder):
    """A step response of the Table I actuator in millimetres, labelled ``# units: si``."""
    import numpy as np

    import efn_jax as ej

    act = ej.Actuator.gamus2018()
    model = ej.Model.from_actuator(act, ej.fluid("water"), n_modes=4, n_pressure_modes=8)
    T = np.linspace(0.0, 40.0, 41)
    D = np.asarray(ej.response(model, ej.Step(1e5 / float(act.E)), T).tip)
    t_s, d_mm = T / float(act.omega), D * float(act.h) * 1e3  # D·h metres, ×1e3 millimetres
    text = "# units: si\nt,d\n" + "".join(f"{t:.10g},{d:.10g}\n" for t, d in zip(t_s, d_mm))
    (folder / "mm.csv").write_text(text)
    return folder / "mm.csv"


def _file(name, content):
    def make(folder):
        path = folder / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
        return path

    return make


# Each case: id, a function folder -> argv (list), and the text the one stderr line must hold.
CASES = []


def case(ident, expected, slow=False):
    """Register a case; ``slow`` for the few that must compute a whole scene to fail."""

    def register(make):
        marks = (pytest.mark.slow,) if slow else ()
        CASES.append(pytest.param(make, expected, id=ident, marks=marks))
        return make

    return register


def _scene(folder, text, name="s.toml"):
    (folder / name).write_text(text)
    return str(folder / name)


# -- scene files ---------------------------------------------------------------------------


@case("scene-not-utf8", "not a UTF-8 text file")
def _(f):
    (f / "s.toml").write_bytes(b"[model]\ntau = 0.1 # \xff\xfe\n")
    return ["run", str(f / "s.toml")]


@case("scene-missing", "scene file not found")
def _(f):
    return ["run", str(f / "absent.toml")]


@case("scene-is-a-folder", "is a folder")
def _(f):
    return ["run", str(f)]


@case("scene-invalid-toml", "invalid TOML")
def _(f):
    return ["run", _scene(f, "[model\ntau = 1\n")]


@case("unknown-table", "[modle]: unknown table (did you mean [model]?)")
def _(f):
    return ["run", _scene(f, "[modle]\ntau = 1\n")]


@case("unknown-key", "[output] t_ned: unknown key (did you mean 't_end'?)")
def _(f):
    return ["run", _scene(f, "[output]\nt_ned = 3.0\n")]


@case("unknown-choice", "[inlet] kind: unknown value 'stpe' (did you mean 'step'?)")
def _(f):
    return ["run", _scene(f, "[inlet]\nkind = 'stpe'\n")]


@case("tau-negative-one-line", "[model] tau: must be > 0, got -1")
def _(f):
    return ["run", _scene(f, "[model]\ntau = -1\n")]


@case("tau-string", "[model] tau: expected a number, got the string 'abc'")
def _(f):
    return ["run", _scene(f, "[model]\ntau = 'abc'\n")]


@case("tau-missing", "[model] tau: missing")
def _(f):
    return ["run", _scene(f, "[model]\nzeta = 0.1\n")]


@case("zeta-one", "[model] zeta: must be <= 1")
def _(f):
    return ["run", _scene(f, MODEL + "zeta = 1.5\n")]


@case("E-tiny", "[actuator] E: must be in [1, 1e+13], got 1e-300")
def _(f):
    return ["run", _scene(f, "[actuator]\nE = 1e-300\n")]


@case("L-negative", "[actuator] L: must be > 0, got -0.2")
def _(f):
    return ["run", _scene(f, "[actuator]\nL = -0.2\n")]


@case("h_f-above-h", "[actuator]: ")
def _(f):
    return ["run", _scene(f, "[actuator]\nh_f = 0.5\n")]


@case("fluid-unknown", "[fluid] name: unknown value 'watr' (did you mean 'water'?)")
def _(f):
    return ["run", _scene(f, "[fluid]\nname = 'watr'\n")]


@case("model-and-actuator", "give either [model]")
def _(f):
    return ["run", _scene(f, MODEL + "[actuator]\nE = 2e6\n")]


@case("segments-edges-under-layout", "[layout] (segments): ")
def _(f):
    return [
        "run",
        _scene(f, MODEL + "[layout]\nkind='segments'\nvalues=[1, 2]\nedges=[0, 0.7, 0.5]\n"),
    ]


@case("sampled-X-under-layout", "[layout] (sampled): ")
def _(f):
    return ["run", _scene(f, MODEL + "[layout]\nkind='sampled'\nX=[0.5, 0.2]\nvalues=[1, 2]\n")]


@case("bump-width-1e-300", "[inlet] width: must be >= 1e-09, got 1e-300")
def _(f):
    return ["run", _scene(f, MODEL + "[inlet]\nkind = 'bump'\nwidth = 1e-300\n")]


@case("samples-file-missing", "[inlet] file: file not found")
def _(f):
    return ["run", _scene(f, MODEL + "[inlet]\nkind='samples'\nfile='nope.csv'\n")]


@case("samples-file-not-utf8", "not a UTF-8 text file")
def _(f):
    (f / "in.csv").write_bytes(b"T,P\n0,0\n1,\xff\n")
    return ["run", _scene(f, MODEL + "[inlet]\nkind='samples'\nfile='in.csv'\n"), *TINY]


@case("samples-file-not-numbers", "line 3: not a number")
def _(f):
    (f / "in.csv").write_text("T,P\n0,0\n1,x\n")
    return ["run", _scene(f, MODEL + "[inlet]\nkind='samples'\nfile='in.csv'\n"), *TINY]


@case("closed-needs-exponential-inlet", "[solver] method: 'closed' needs")
def _(f):
    return ["run", _scene(f, MODEL + "[inlet]\nkind='bump'\n[solver]\nmethod='closed'\n")]


@case("n-times-one", "[output] n_times: must be >= 2, got 1")
def _(f):
    return ["run", _scene(f, MODEL), "--set", "output.n_times=1"]


@case("n-pressure-modes-zero", "[solver] n_pressure_modes: must be >= 1, got 0")
def _(f):
    return ["run", _scene(f, MODEL), "--set", "solver.n_pressure_modes=0"]


@case("nu-min-above-max", "[output] nu_max: must exceed nu_min")
def _(f):
    return ["run", _scene(f, MODEL + "[output]\nnu_min = 10.0\nnu_max = 1.0\n")]


# -- overrides -----------------------------------------------------------------------------


@case("set-without-equals", "expected KEY=VALUE")
def _(f):
    return ["run", "--set", "fluid.name"]


@case("set-into-a-value", "'name' is not a table")
def _(f):
    return ["run", "--set", "fluid.name.x=1"]


# -- output folders --------------------------------------------------------------------------


@case("out-below-a-file", "is a file, not a folder")
def _(f):
    (f / "README.md").write_text("x")
    return ["run", "--out", str(f / "README.md" / "sub"), *TINY]


@case("out-in-proc", "cannot write in /proc")
def _(f):
    return ["run", "--out", "/proc/x", *TINY]


@case("out-is-a-file", "exists and is not a folder")
def _(f):
    (f / "o").write_text("x")
    return ["run", "--out", str(f / "o"), *TINY]


@case("out-not-empty", "use --force")
def _(f):
    (f / "o").mkdir()
    (f / "o" / "mine.txt").write_text("x")
    return ["run", "--out", str(f / "o"), *TINY]


# -- computations that cannot give a result ------------------------------------------------


@case("gain-1e308-non-finite", "non-finite values", slow=True)
def _(f):
    return ["run", _scene(f, MODEL), "--out", str(f / "o"), "--set", "model.gain=1e308", *TINY]


@case("fd-horizon-guard", "[solver]: method='fd' needs about")
def _(f):
    text = MODEL + "[solver]\nmethod = 'fd'\n[output]\nt_end = 1e7\nfrf = false\n"
    return ["run", _scene(f, text), "--out", str(f / "o"), "--set", "output.n_times=3"]


# -- resource guards (efn_jax._budget): refused before anything is allocated or run ---------
GUARD = ["--set", "output.n_times=11", "--set", "output.plots=false"]


@case("n-pressure-modes-1e5-closed", "more than the work budget")
def _(f):
    text = MODEL + "[solver]\nn_modes = 4\nn_pressure_modes = 100000\n[output]\nfrf = false\n"
    return ["run", _scene(f, text), "--out", str(f / "o"), *GUARD]


@case("n-pressure-modes-1e5-frf", "lower n_pressure_modes (M=100000)")
def _(f):
    text = (
        MODEL + "[solver]\nn_modes = 4\nn_pressure_modes = 100000\n"
        "[output]\ntime_response = false\nn_nu = 11\n"
    )
    return ["run", _scene(f, text), "--out", str(f / "o"), *GUARD]


@case("lti-max-step-1e-12", "GB of memory, more than the budget")
def _(f):
    text = MODEL + "[solver]\nmethod = 'lti'\nn_modes = 4\nn_pressure_modes = 8\nmax_step = 1e-12\n"
    return ["run", _scene(f, text + "[output]\nfrf = false\n"), "--out", str(f / "o"), *GUARD]


@case("ode-stiff-tau-1e-8", "too stiff for the ode solver")
def _(f):
    text = (
        "[model]\ntau = 1e-8\n[solver]\nmethod = 'ode'\nn_modes = 20\nn_pressure_modes = 200\n"
        "[output]\nt_end = 20\nfrf = false\n"
    )
    return ["run", _scene(f, text), "--out", str(f / "o"), *GUARD]


@case("pde-horizon-20", "method='pde' with N=8, n_grid=200 up to T = 20")
def _(f):
    text = (
        MODEL + "[solver]\nmethod = 'pde'\nn_modes = 8\nn_pressure_modes = 32\n"
        "[output]\nt_end = 20\nfrf = false\n"
    )
    return ["run", _scene(f, text), "--out", str(f / "o"), *GUARD]


# -- design ----------------------------------------------------------------------------------


@case("design-start-mode-x", "[design] start: expected 'uniform' or 'mode:K'")
def _(f):
    return ["design", _scene(f, DESIGN), "--out", str(f / "o"), "--set", "design.start=mode:x"]


@case("design-learning-rate-negative", "[design] learning_rate: must be > 0, got -1")
def _(f):
    return ["design", _scene(f, DESIGN), "--out", str(f / "o"), "--set", "design.learning_rate=-1"]


@case("design-key-typo", "[design] mdoe: unknown key (did you mean 'mode'?)")
def _(f):
    return ["design", _scene(f, DESIGN.replace("mode = 2", "mdoe = 2")), "--out", str(f / "o")]


@case("design-steps-zero", "[design] steps: must be >= 1, got 0")
def _(f):
    return ["design", _scene(f, DESIGN), "--out", str(f / "o"), "--set", "design.steps=0"]


@case("design-band-reversed", "[design] band: expected lo < hi")
def _(f):
    return ["design", _scene(f, DESIGN), "--out", str(f / "o"), "--set", "design.band=[50, 10]"]


@case("design-mode-beyond-n", "[design]: mode 8 is not among")
def _(f):
    return ["design", _scene(f, DESIGN), "--out", str(f / "o"), "--set", "design.mode=8"]


@case("design-no-table", "[design]: missing table")
def _(f):
    return ["design", _scene(f, MODEL), "--out", str(f / "o")]


@case("design-resume-no-checkpoint", "no checkpoint")
def _(f):
    return ["design", _scene(f, DESIGN), "--out", str(f / "o"), "--resume"]


# -- design studies (issue 14): fronts, networks, FRF shaping, fabrication -------------------

FRONT = DESIGN.replace("degree = 4", "degree = 4\nparametrisation = 'bounded_chebyshev'") + (
    "[front]\nfloors = [1.0, 0.5]\n"
)
ACTUATOR_FIXED = (
    "[actuator]\npreset = 'gamus2018'\n[fluid]\nname = 'water'\n[layout]\nkind = "
    "'mode_isolating'\nmode = 2\n[solver]\nn_modes = 5\nn_pressure_modes = 8\n[design]\n"
    "band = [0.0, 91.0]\nregime = 'inviscid'\nparametrisation = 'fixed'\nverify = false\n"
    "[fabrication]\n"
)
NETWORKS = DESIGN + "[[network]]\nmode = 1\n[[network]]\nmode = 2\n"


@case(
    "study-objective-typo", "[design] objective: unknown value 'peak_a' (did you mean 'peak_at'?)"
)
def _(f):
    return ["design", _scene(f, DESIGN), "--out", str(f / "o"), "--set", "design.objective=peak_a"]


@case("study-stroke-floor-negative", "[design] stroke_floor: must be > 0, got -0.1")
def _(f):
    return ["design", _scene(f, DESIGN), "--out", str(f / "o"), "--set", "design.stroke_floor=-0.1"]


@case("study-resonance-bound-range", "[design] resonance_bound: must be <= 1, got 2")
def _(f):
    argv = ["design", _scene(f, DESIGN), "--out", str(f / "o")]
    return [*argv, "--set", "design.objective=peak_at", "--set", "design.resonance_bound=2"]


@case("study-nu-star-beyond-n", "[design]: nu_star = 500 is not below the model's highest")
def _(f):
    argv = ["design", _scene(f, DESIGN), "--out", str(f / "o")]
    return [*argv, "--set", "design.objective=peak_at", "--set", "design.nu_star=500"]


@case("study-match-target-length", "[design] target_db: has 2 values but target_nu has 3")
def _(f):
    text = DESIGN.replace("mode = 2", "objective = 'match_magnitude'") + (
        "target_nu = [0.0, 10.0, 91.0]\ntarget_db = [0.0, -3.0]\n"
    )
    return ["design", _scene(f, text), "--out", str(f / "o")]


@case("study-phi-max-below-reference", "[design]: phi_max = 0.5 must exceed the uniform")
def _(f):
    text = FRONT.replace("[front]", "phi_max = 0.5\n[front]")
    return ["design", _scene(f, text), "--out", str(f / "o")]


@case("study-front-key-typo", "[front] flors: unknown key (did you mean 'floors'?)")
def _(f):
    text = FRONT.replace("floors = [1.0, 0.5]", "floors = [1.0, 0.5]\nflors = [0.3]")
    return ["design", _scene(f, text), "--out", str(f / "o")]


@case("study-front-floor-range", "[front] floors: entry 1: must be <= 10, got 20")
def _(f):
    return ["design", _scene(f, FRONT), "--out", str(f / "o"), "--set", "front.floors=[1.0, 20]"]


@case("study-front-needs-bounded", "[front]: needs [design] parametrisation = 'bounded_chebyshev'")
def _(f):
    text = FRONT.replace("parametrisation = 'bounded_chebyshev'", "parametrisation = 'chebyshev'")
    return ["design", _scene(f, text), "--out", str(f / "o")]


@case("study-front-report-not-a-floor", "[front] report_at: 0.3 is not one of the floors")
def _(f):
    return ["design", _scene(f, FRONT), "--out", str(f / "o"), "--set", "front.report_at=[0.3]"]


@case("study-fabrication-needs-actuator", "[fabrication]: needs a physical [actuator]")
def _(f):
    return ["design", _scene(f, DESIGN + "[fabrication]\n"), "--out", str(f / "o")]


@case("study-fabrication-wall-zero", "[fabrication] min_wall_mm: must be > 0, got 0")
def _(f):
    argv = ["design", _scene(f, ACTUATOR_FIXED), "--out", str(f / "o")]
    return [*argv, "--set", "fabrication.min_wall_mm=0"]


@case("study-fabrication-write-typo", "[fabrication] write: unknown parameter 'dfx' (did you mean")
def _(f):
    argv = ["design", _scene(f, ACTUATOR_FIXED), "--out", str(f / "o")]
    return [*argv, "--set", 'fabrication.write=["csv", "dfx"]']


@case("study-network-not-an-array", "[[network]]: expected an array of tables")
def _(f):
    return ["design", _scene(f, DESIGN + "[network]\nmode = 1\n"), "--out", str(f / "o")]


@case("study-network-key-typo", "[[network]] 2 sied: unknown key (did you mean 'side'?)")
def _(f):
    return ["design", _scene(f, NETWORKS + "sied = 'far'\n"), "--out", str(f / "o")]


@case("study-network-inlet-kind", "[[network]] 2: [inlet] kind: unknown value 'stpe'")
def _(f):
    return ["design", _scene(f, NETWORKS + "inlet = { kind = 'stpe' }\n"), "--out", str(f / "o")]


# -- fit ---------------------------------------------------------------------------------------


@case("fit-data-missing", "data file not found")
def _(f):
    return ["fit", _scene(f, FIT), "--data", str(f / "nope.csv"), "--out", str(f / "o")]


@case("fit-data-not-utf8", "not a UTF-8 text file")
def _(f):
    (f / "d.csv").write_bytes(b"# units: nondimensional\nT,D\n0,0\n1,\xff\n")
    return ["fit", _scene(f, FIT), "--data", str(f / "d.csv"), "--out", str(f / "o")]


@case("fit-data-no-units", "missing the units line")
def _(f):
    (f / "d.csv").write_text("T,D\n0,0\n1,1\n")
    return ["fit", _scene(f, FIT), "--data", str(f / "d.csv"), "--out", str(f / "o")]


@case("fit-param-typo", "[fit] params: unknown parameter 'gian' (did you mean 'gain'?)")
def _(f):
    (f / "d.csv").write_text("# units: nondimensional\nT,D\n0,0\n1,1\n")
    argv = ["fit", _scene(f, FIT), "--data", str(f / "d.csv"), "--out", str(f / "o")]
    return [*argv, "--set", 'fit.params=["gian"]']


@case("fit-out-below-a-file", "is a file, not a folder")
def _(f):
    (f / "README.md").write_text("x")
    argv = ["fit", _scene(f, FIT), "--data", str(f / "d.csv")]
    return [*argv, "--out", str(f / "README.md" / "sub")]


@case("fit-mm-labelled-si-strict", "implausible for '# units: si'", slow=True)
def _(f):
    data = _mm_data(f)
    return ["fit", _scene(f, SI_FIT), "--data", str(data), "--out", str(f / "o"), "--strict"]


# -- design scenes: tables that cannot go together (issue 14 audit) ---------------------------

_STUDY_MODEL = "[model]\ntau = 0.1\nzeta = 0.11\n[solver]\nn_modes = 4\nn_pressure_modes = 8\n"
_STUDY_ACTUATOR = (
    "[actuator]\npreset = 'gamus2018'\n[fluid]\nname = 'water'\ntau_source = 'paper'\n"
    "[solver]\nbeam = 'euler-bernoulli'\nn_modes = 4\nn_pressure_modes = 8\n"
)
_ISOLATE = (
    "[design]\nobjective = 'isolate'\nmode = 2\nregime = 'inviscid'\nband = [0.0, 91.0]\n"
    "parametrisation = 'bounded_chebyshev'\ndegree = 4\nverify = false\nfigures = false\n"
)
_NETWORK = "[[network]]\nmode = 1\ninlet = { kind = 'step' }\n"


@case(
    "front-with-peak-at", "[front]: a front isolates a mode: needs [design] objective = 'isolate'"
)
def _(f):
    text = _STUDY_MODEL + _ISOLATE.replace("'isolate'", "'peak_at'") + "[front]\nfloors = [1.0]\n"
    return ["design", _scene(f, text), "--out", str(f / "o")]


@case("front-with-networks", "[[network]]: a scene traces a front or designs networks, not both")
def _(f):
    text = _STUDY_MODEL + _ISOLATE + "[front]\nfloors = [1.0]\n" + _NETWORK
    return ["design", _scene(f, text), "--out", str(f / "o")]


@case(
    "fabrication-with-networks", "[[network]]: [fabrication] of several networks is not supported"
)
def _(f):
    text = _STUDY_ACTUATOR + _ISOLATE + "[fabrication]\nn_chambers = 10\n" + _NETWORK
    return ["design", _scene(f, text), "--out", str(f / "o")]


def run_case(make, folder):
    """Run one case in ``folder``; returns ``(exit code, stderr lines, files left in o/)``."""
    import contextlib
    import io

    from efn_jax.cli import main

    argv = make(folder)
    err = io.StringIO()
    cwd = os.getcwd()
    os.chdir(folder)  # default output folders land here, not in the repository
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exit_:
                code = exit_.code
    finally:
        os.chdir(cwd)
    out = folder / "o"
    left = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    return code, [line for line in err.getvalue().splitlines() if line.strip()], left


@pytest.mark.parametrize(("make", "expected"), CASES)
def test_bad_input_exits_2_with_one_line(make, expected, tmp_path):
    code, lines, left = run_case(make, tmp_path)
    assert code == 2, (code, lines)
    assert len(lines) == 1, lines
    assert expected in lines[0], lines[0]
    assert "Traceback" not in lines[0] and "np.float64" not in lines[0]
    assert lines[0].count("s.toml:") <= 1, lines[0]  # no double file prefix
    assert left in ([], ["mine.txt"]), left  # no result of a refused run was written


# -- the Python API --------------------------------------------------------------------------


def test_api_values_name_the_parameter():
    import efn_jax as ej

    with pytest.raises(TypeError, match="Step.amplitude must be a real number, got 'a'"):
        ej.Step("a")
    with pytest.raises(TypeError, match="Bump.width must be a real number"):
        ej.Bump(1.0, None)


def test_inlet_and_layout_are_abstract_and_their_subclasses_final():
    import efn_jax as ej

    with pytest.raises(TypeError, match="abstract"):
        ej.Inlet()
    with pytest.raises(TypeError, match="abstract"):
        ej.Layout()
    with pytest.raises(TypeError, match="Step is final"):

        class _MyStep(ej.Step):
            pass

    with pytest.raises(TypeError, match="Uniform is final"):

        class _MyUniform(ej.Uniform):
            pass


if __name__ == "__main__":  # pragma: no cover - the table of tests/README.md
    import tempfile

    import jax

    jax.config.update("jax_enable_x64", True)
    counts = {"clean": 0, "wrong code": 0, "silent": 0, "wrong message": 0}
    print("| case | exit | verdict | stderr (first line) |\n| --- | --- | --- | --- |")
    for param in CASES:
        make, expected = param.values
        with tempfile.TemporaryDirectory() as tmp:
            try:
                code, lines, _ = run_case(make, Path(tmp))
            except BaseException as error:  # an escaping exception is a wrong code too
                code, lines = "raised", [f"{type(error).__name__}: {error}"]
        if code == 0:
            verdict = "silent"
        elif code != 2:
            verdict = "wrong code"
        elif len(lines) == 1 and expected in lines[0]:
            verdict = "clean"
        else:
            verdict = "wrong message"
        counts[verdict] += 1
        first = (lines[0] if lines else "").replace("|", "\\|")
        first = first.replace(tmp, "…")[:150]
        print(f"| {param.id} | {code} | {verdict} | `{first}` |")
    print(f"\n{counts}", file=sys.stderr)
