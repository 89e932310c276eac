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


# -- every table and key (issue 12, second round): wrong types, ranges, typos, conflicts -----
# Each row: id, the text the one line must hold, the subcommand, the scene text (None: the
# default scene) and extra argv. All are refused while the scene is read or checked, before
# anything is compiled; a refused ``run`` never reaches its (tiny) computation.
D_CSV = "# units: nondimensional\nT,D\n0,0\n1,0.5\n2,1\n"
TABLE_CASES = [
    # [scene]
    (
        "scene-name-number",
        "[scene] name: expected a string, got 3",
        "run",
        "[scene]\nname = 3\n" + MODEL,
        [],
    ),
    (
        "scene-key-typo",
        "[scene] nmae: unknown key (did you mean 'name'?)",
        "run",
        "[scene]\nnmae = 'x'\n" + MODEL,
        [],
    ),
    ("table-is-a-value", "[model]: expected a table", "run", "model = 3\n", []),
    # [actuator]
    (
        "actuator-preset-typo",
        "[actuator] preset: unknown value 'gamus2019' (did you mean 'gamus2018'?)",
        "run",
        "[actuator]\npreset = 'gamus2019'\n",
        [],
    ),
    (
        "actuator-rho-string",
        "[actuator] rho: expected a number, got the string 'heavy'",
        "run",
        "[actuator]\nrho = 'heavy'\n",
        [],
    ),
    (
        "actuator-h-huge",
        "[actuator] h: must be in [1e-09, 1000], got 10000.0",
        "run",
        "[actuator]\nh = 1e4\n",
        [],
    ),
    ("actuator-w-zero", "[actuator] w: must be > 0, got 0", "run", "[actuator]\nw = 0\n", []),
    (
        "actuator-zeta-one",
        "[actuator]: Actuator.zeta must be a finite damping ratio in [0, 1), got 1.0",
        "run",
        "[actuator]\nzeta = 1.0\n",
        [],
    ),
    (
        "actuator-lam-negative",
        "[actuator] lam: must be > 0, got -1",
        "run",
        "[actuator]\nlam = -1\n",
        [],
    ),
    ("actuator-phi-zero", "[actuator] phi: must be > 0, got 0", "run", "[actuator]\nphi = 0\n", []),
    (
        "actuator-E-boolean",
        "[actuator] E: expected a number, got the boolean true",
        "run",
        "[actuator]\nE = true\n",
        [],
    ),
    ("actuator-E-nan", "[actuator] E: must be finite, got nan", "run", "[actuator]\nE = nan\n", []),
    (
        "actuator-key-typo",
        "[actuator] hf: unknown key (did you mean 'h_f'?)",
        "run",
        "[actuator]\nhf = 0.001\n",
        [],
    ),
    ("actuator-l-below-L", "[actuator]: Actuator.l", "run", "[actuator]\nL = 0.2\nl = 0.1\n", []),
    # [fluid]
    (
        "fluid-viscosity-negative",
        "[fluid] viscosity: must be > 0, got -0.001",
        "run",
        "[actuator]\n[fluid]\nviscosity = -0.001\n",
        [],
    ),
    (
        "fluid-name-number",
        "[fluid] name: expected one of 'air', 'water'",
        "run",
        "[actuator]\n[fluid]\nname = 3\n",
        [],
    ),
    (
        "fluid-key-typo",
        "[fluid] nmae: unknown key (did you mean 'name'?)",
        "run",
        "[actuator]\n[fluid]\nnmae = 'water'\n",
        [],
    ),
    (
        "fluid-tau-source-typo",
        "[fluid] tau_source: unknown value",
        "run",
        "[actuator]\n[fluid]\nname = 'water'\ntau_source = 'papr'\n",
        [],
    ),
    # [model]
    ("zeta-negative", "[model] zeta: must be >= 0, got -0.1", "run", MODEL + "zeta = -0.1\n", []),
    (
        "gain-string",
        "[model] gain: expected a number, got the string 'big'",
        "run",
        MODEL + "gain = 'big'\n",
        [],
    ),
    ("gain-nan", "[model] gain: must be finite, got nan", "run", MODEL + "gain = nan\n", []),
    ("tau-inf", "[model] tau: must be finite, got inf", "run", "[model]\ntau = inf\n", []),
    (
        "tau-array",
        "[model] tau: expected a number, got a list",
        "run",
        "[model]\ntau = [1, 2]\n",
        [],
    ),
    (
        "length-ratio-negative",
        "[model] length_ratio: must be >= 0, got -0.5",
        "run",
        MODEL + "length_ratio = -0.5\n",
        [],
    ),
    (
        "model-key-typo",
        "[model] tua: unknown key (did you mean 'tau'?)",
        "run",
        "[model]\ntua = 0.1\n",
        [],
    ),
    (
        "rotary-inertia-negative",
        "[model] rotary_inertia: must be >= 0, got -1",
        "run",
        MODEL + "rotary_inertia = -1\n",
        [],
    ),
    # [layout]
    (
        "layout-kind-typo",
        "[layout] kind: unknown value 'unifrom' (did you mean 'uniform'?)",
        "run",
        MODEL + "[layout]\nkind = 'unifrom'\n",
        [],
    ),
    (
        "layout-mode-zero",
        "[layout] mode: must be >= 1, got 0",
        "run",
        MODEL + "[layout]\nkind = 'mode_isolating'\nmode = 0\n",
        [],
    ),
    (
        "layout-mode-float",
        "[layout] mode: expected an integer, got 2.5",
        "run",
        MODEL + "[layout]\nkind = 'mode_isolating'\nmode = 2.5\n",
        [],
    ),
    (
        "layout-chebyshev-no-coefficients",
        "[layout] coefficients: missing",
        "run",
        MODEL + "[layout]\nkind = 'chebyshev'\n",
        [],
    ),
    (
        "layout-sampled-X-above-1",
        "[layout] X: entry 1: must be <= 1, got 1.5",
        "run",
        MODEL + "[layout]\nkind = 'sampled'\nX = [0.0, 1.5]\nvalues = [1, 2]\n",
        [],
    ),
    (
        "layout-values-strings",
        "[layout] values: entry 0: expected a number, got the string 'a'",
        "run",
        MODEL + "[layout]\nkind = 'segments'\nvalues = ['a', 'b']\n",
        [],
    ),
    (
        "layout-sampled-length-mismatch",
        "[layout] (sampled): ",
        "run",
        MODEL + "[layout]\nkind = 'sampled'\nX = [0.0, 0.5, 1.0]\nvalues = [1, 2]\n",
        [],
    ),
    (
        "layout-uniform-value-inf",
        "[layout] value: must be finite, got inf",
        "run",
        MODEL + "[layout]\nvalue = inf\n",
        [],
    ),
    (
        "layout-segments-no-values",
        "[layout] values: missing",
        "run",
        MODEL + "[layout]\nkind = 'segments'\n",
        [],
    ),
    # [inlet]
    (
        "inlet-delta-zero",
        "[inlet] delta: must be >= 1e-09, got 0",
        "run",
        MODEL + "[inlet]\nkind = 'smoothed_step'\ndelta = 0\n",
        [],
    ),
    (
        "inlet-frequency-negative",
        "[inlet] frequency: must be >= 0, got -3",
        "run",
        MODEL + "[inlet]\nkind = 'sine'\nfrequency = -3\n",
        [],
    ),
    (
        "inlet-amplitude-string",
        "[inlet] amplitude: expected a number, got the string 'x'",
        "run",
        MODEL + "[inlet]\namplitude = 'x'\n",
        [],
    ),
    (
        "inlet-pressure-pa-without-actuator",
        "[inlet] pressure_pa: needs a physical [actuator]",
        "run",
        MODEL + "[inlet]\npressure_pa = 1e5\n",
        [],
    ),
    (
        "inlet-samples-nothing",
        "[inlet] file: missing (kind 'samples' needs a file, or times and values)",
        "run",
        MODEL + "[inlet]\nkind = 'samples'\n",
        [],
    ),
    (
        "inlet-samples-times-decreasing",
        "Samples.times must be strictly increasing; entry 2 (1.0) does not exceed entry 1 (2.0)",
        "run",
        MODEL + "[inlet]\nkind = 'samples'\ntimes = [0, 2, 1]\nvalues = [0, 1, 1]\n",
        [],
    ),
    (
        "inlet-samples-length-mismatch",
        "[inlet] values: ",
        "run",
        MODEL + "[inlet]\nkind = 'samples'\ntimes = [0, 1, 2]\nvalues = [0, 1]\n",
        [],
    ),
    (
        "inlet-time-unit-typo",
        "[inlet] time_unit: unknown value 'sec'",
        "run",
        MODEL + "[inlet]\nkind = 'samples'\ntimes = [0, 1]\nvalues = [0, 1]\ntime_unit = 'sec'\n",
        [],
    ),
    (
        "inlet-samples-file-is-a-folder",
        "[inlet] file: '.' is a folder, not a CSV file",
        "run",
        MODEL + "[inlet]\nkind = 'samples'\nfile = '.'\n",
        [],
    ),
    (
        "inlet-samples-file-empty",
        "[inlet] file: ",
        "run",
        MODEL + "[inlet]\nkind = 'samples'\nfile = 'e.csv'\n",
        ["+e.csv="],
    ),
    (
        "inlet-samples-file-one-column",
        "[inlet] file: ",
        "run",
        MODEL + "[inlet]\nkind = 'samples'\nfile = 'c.csv'\n",
        ["+c.csv=T\n0\n1\n"],
    ),
    (
        "inlet-samples-file-nan",
        "sample 1 is not finite (T = 1.0, value nan)",
        "run",
        MODEL + "[inlet]\nkind = 'samples'\nfile = 'n.csv'\n",
        ["+n.csv=T,P\n0,0\n1,nan\n"],
    ),
    (
        "inlet-phase-inf",
        "[inlet] phase: must be finite, got inf",
        "run",
        MODEL + "[inlet]\nkind = 'sine'\nfrequency = 1\nphase = inf\n",
        [],
    ),
    (
        "inlet-key-typo",
        "[inlet] widht: unknown key (did you mean 'width'?)",
        "run",
        MODEL + "[inlet]\nkind = 'bump'\nwidht = 1\n",
        [],
    ),
    # [output]
    (
        "n-times-float",
        "[output] n_times: expected an integer, got 10.5",
        "run",
        MODEL + "[output]\nn_times = 10.5\n",
        [],
    ),
    (
        "n-times-huge",
        "[output] n_times: must be <= 1e+06, got 10000000",
        "run",
        MODEL + "[output]\nn_times = 10000000\n",
        [],
    ),
    (
        "output-X-above-1",
        "[output] X: entry 0: must be <= 1, got 2.0",
        "run",
        MODEL + "[output]\nX = [2.0]\n",
        [],
    ),
    (
        "output-times-decreasing",
        "[output] times: must be non-decreasing",
        "run",
        MODEL + "[output]\ntimes = [0, 2, 1]\n",
        [],
    ),
    (
        "output-t-end-negative",
        "[output] t_end: must be > 0, got -5",
        "run",
        MODEL + "[output]\nt_end = -5\n",
        [],
    ),
    (
        "output-dpi-low",
        "[output] dpi: must be >= 30, got 1",
        "run",
        MODEL + "[output]\ndpi = 1\n",
        [],
    ),
    (
        "output-plots-string",
        "[output] plots: expected true or false, got the string 'yes'",
        "run",
        MODEL + "[output]\nplots = 'yes'\n",
        [],
    ),
    (
        "output-nu-min-zero",
        "[output] nu_min: must be > 0, got 0",
        "run",
        MODEL + "[output]\nnu_min = 0\n",
        [],
    ),
    (
        "output-n-nu-zero",
        "[output] n_nu: must be >= 1, got 0",
        "run",
        MODEL + "[output]\nn_nu = 0\n",
        [],
    ),
    (
        "output-t-end-s-without-actuator",
        "[output] t_end_s: needs a physical [actuator]",
        "run",
        MODEL + "[output]\nt_end_s = 1.0\n",
        [],
    ),
    ("output-X-empty", "[output] X: ", "run", MODEL + "[output]\nX = []\n", []),
    # [solver]
    (
        "solver-method-typo",
        "[solver] method: unknown value 'closd' (did you mean 'closed'?)",
        "run",
        MODEL + "[solver]\nmethod = 'closd'\n",
        [],
    ),
    (
        "solver-n-modes-zero",
        "[solver] n_modes: must be >= 1, got 0",
        "run",
        MODEL + "[solver]\nn_modes = 0\n",
        [],
    ),
    (
        "solver-n-modes-string",
        "[solver] n_modes: expected an integer or 'auto', got the string 'many'",
        "run",
        MODEL + "[solver]\nn_modes = 'many'\n",
        [],
    ),
    (
        "solver-n-modes-above-5000",
        "[solver] n_modes: must be <= 5000, got 6000",
        "run",
        MODEL + "[solver]\nn_modes = 6000\n",
        [],
    ),
    (
        "solver-accuracy-negative",
        "[solver] accuracy: must be > 0, got -0.01",
        "run",
        MODEL + "[solver]\naccuracy = -0.01\n",
        [],
    ),
    (
        "solver-beam-typo",
        "[solver] beam: unknown value 'timoshenk' (did you mean 'timoshenko'?)",
        "run",
        MODEL + "[solver]\nbeam = 'timoshenk'\n",
        [],
    ),
    (
        "solver-max-step-negative",
        "[solver] max_step: must be > 0, got -1",
        "run",
        MODEL + "[solver]\nmethod = 'lti'\nmax_step = -1\n",
        [],
    ),
    (
        "solver-frf-pressure-typo",
        "[solver] frf_pressure: unknown value 'exakt' (did you mean 'exact'?)",
        "run",
        MODEL + "[solver]\nfrf_pressure = 'exakt'\n",
        [],
    ),
    # --set
    (
        "set-unknown-table",
        "[modle]: unknown table (did you mean [model]?)",
        "run",
        None,
        ["--set", "modle.tau=1"],
    ),
    ("set-empty-key", "--set '=1': bad key ''", "run", None, ["--set", "=1"]),
    (
        "set-bad-value",
        "[output] X: expected a number, got the string '[1,'",
        "run",
        None,
        ["--set", "output.X=[1,"],
    ),
    (
        "set-key-typo",
        "[solver] n_mode: unknown key (did you mean 'n_modes'?)",
        "run",
        None,
        ["--set", "solver.n_mode=4"],
    ),
    (
        "set-n-times-word",
        "[output] n_times: expected an integer, got the string 'abc'",
        "run",
        None,
        ["--set", "output.n_times=abc"],
    ),
    # paths
    ("out-empty-string", "--out '': empty folder name", "run", None, ["--out", ""]),
    ("scene-is-dev-null-dir", "is a folder", "run", "/", []),
    # [design]
    (
        "design-optimizer-typo",
        "[design] optimizer: unknown value 'adma' (did you mean 'adam'?)",
        "design",
        DESIGN,
        ["--set", "design.optimizer=adma"],
    ),
    (
        "design-degree-negative",
        "[design] degree: must be >= 0, got -1",
        "design",
        DESIGN,
        ["--set", "design.degree=-1"],
    ),
    (
        "design-tol-negative",
        "[design] tol: must be >= 0, got -1",
        "design",
        DESIGN,
        ["--set", "design.tol=-1"],
    ),
    (
        "design-checkpoint-every-zero",
        "[design] checkpoint_every: must be >= 1, got 0",
        "design",
        DESIGN,
        ["--set", "design.checkpoint_every=0"],
    ),
    (
        "design-parametrisation-typo",
        "[design] parametrisation: unknown value 'chebychev' (did you mean 'chebyshev'?)",
        "design",
        DESIGN,
        ["--set", "design.parametrisation=chebychev"],
    ),
    (
        "design-regime-typo",
        "[design] regime: unknown value",
        "design",
        DESIGN,
        ["--set", "design.regime=invisid"],
    ),
    (
        "design-n-segments-zero",
        "[design] n_segments: must be >= 1, got 0",
        "design",
        DESIGN,
        ["--set", "design.n_segments=0"],
    ),
    (
        "design-learning-rate-huge",
        "[design] learning_rate: must be <= 1000, got 10000.0",
        "design",
        DESIGN,
        ["--set", "design.learning_rate=1e4"],
    ),
    (
        "design-learning-rate-nan",
        "[design] learning_rate: must be finite, got nan",
        "design",
        DESIGN,
        ["--set", "design.learning_rate=nan"],
    ),
    ("design-band-one-value", "[design] band: ", "design", DESIGN, ["--set", "design.band=[10]"]),
    (
        "design-start-mode-zero",
        "[design] start: ",
        "design",
        DESIGN,
        ["--set", "design.start=mode:0"],
    ),
    (
        "design-phi-max-zero",
        "[design] phi_max: must be > 0, got 0",
        "design",
        DESIGN,
        ["--set", "design.phi_max=0"],
    ),
    (
        "design-penalty-negative",
        "[design] penalty: must be > 0, got -1",
        "design",
        DESIGN,
        ["--set", "design.penalty=-1"],
    ),
    (
        "design-mode-string",
        "[design] mode: expected an integer, got the string 'two'",
        "design",
        DESIGN,
        ["--set", "design.mode=two"],
    ),
    (
        "design-steps-float",
        "[design] steps: expected an integer, got 2.5",
        "design",
        DESIGN,
        ["--set", "design.steps=2.5"],
    ),
    (
        "design-viscous-n-pressure-modes-1e5",
        "(viscous objective) would",
        "design",
        DESIGN,
        ["--set", "solver.n_pressure_modes=100000", "--set", "design.regime=viscous"],
    ),
    (
        "design-n-pressure-modes-1e5",
        "N=5, M=100000 over 2 optimiser steps and its verification would take about",
        "design",
        DESIGN,
        ["--set", "solver.n_pressure_modes=100000", "--set", "design.verify=true"],
    ),
    # [front], [fabrication], [[network]]
    ("front-floors-empty", "[front] floors: ", "design", FRONT, ["--set", "front.floors=[]"]),
    (
        "front-rounds-zero",
        "[front] rounds: must be >= 1, got 0",
        "design",
        FRONT,
        ["--set", "front.rounds=0"],
    ),
    (
        "front-constraint-typo",
        "[front] constraint: unknown value",
        "design",
        FRONT,
        ["--set", "front.constraint=strok"],
    ),
    (
        "fabrication-key-typo",
        "[fabrication] min_wal_mm: unknown key (did you mean 'min_wall_mm'?)",
        "design",
        ACTUATOR_FIXED + "min_wal_mm = 1\n",
        [],
    ),
    (
        "fabrication-n-chambers-zero",
        "[fabrication] n_chambers: must be >= 1, got 0",
        "design",
        ACTUATOR_FIXED,
        ["--set", "fabrication.n_chambers=0"],
    ),
    (
        "network-mode-zero",
        "[[network]] 1 mode: must be >= 1, got 0",
        "design",
        DESIGN + "[[network]]\nmode = 0\n",
        [],
    ),
    (
        "network-side-typo",
        "[[network]] 1 side: unknown value 'farr'",
        "design",
        DESIGN + "[[network]]\nmode = 1\nside = 'farr'\n",
        [],
    ),
    # fit
    (
        "fit-key-typo",
        "[fit] parms: unknown key (did you mean 'params'?)",
        "fit",
        FIT + "parms = ['zeta']\n",
        ["--data", "@d.csv=" + D_CSV],
    ),
    (
        "fit-n-modes-zero",
        "[fit] n_modes: must be >= 1, got 0",
        "fit",
        FIT,
        ["--data", "@d.csv=" + D_CSV, "--set", "fit.n_modes=0"],
    ),
    (
        "fit-X-above-1",
        "[fit] X: must be <= 1, got 2",
        "fit",
        FIT,
        ["--data", "@d.csv=" + D_CSV, "--set", "fit.X=2"],
    ),
    (
        "fit-initial-typo",
        "[fit] initial: zet: unknown parameter (did you mean 'zeta'?)",
        "fit",
        FIT + "initial = { zet = 0.1 }\n",
        ["--data", "@d.csv=" + D_CSV],
    ),
    (
        "fit-params-empty",
        "[fit] params: expected a name or a non-empty list of names, got []",
        "fit",
        FIT,
        ["--data", "@d.csv=" + D_CSV, "--set", "fit.params=[]"],
    ),
    (
        "fit-initial-nan",
        "[fit] initial: zeta: expected a finite number, got nan",
        "fit",
        FIT + "initial = { zeta = nan }\n",
        ["--data", "@d.csv=" + D_CSV],
    ),
    ("fit-data-is-a-folder", "--data .: is a folder, not a data file", "fit", FIT, ["--data", "."]),
    ("fit-data-empty", "d.csv: ", "fit", FIT, ["--data", "@d.csv="]),
    (
        "fit-data-one-column",
        "d.csv: ",
        "fit",
        FIT,
        ["--data", "@d.csv=# units: nondimensional\nT\n0\n1\n"],
    ),
    (
        "fit-data-times-decreasing",
        "d.csv: ",
        "fit",
        FIT,
        ["--data", "@d.csv=# units: nondimensional\nT,D\n0,0\n2,1\n1,1\n"],
    ),
    (
        "fit-data-nan",
        "d.csv: ",
        "fit",
        FIT,
        ["--data", "@d.csv=# units: nondimensional\nT,D\n0,0\n1,nan\n2,1\n"],
    ),
    (
        "fit-data-units-unknown",
        "d.csv: ",
        "fit",
        FIT,
        ["--data", "@d.csv=# units: furlongs\nT,D\n0,0\n1,1\n"],
    ),
    (
        "fit-data-one-row",
        "d.csv: ",
        "fit",
        FIT,
        ["--data", "@d.csv=# units: nondimensional\nT,D\n0,0\n"],
    ),
]


def _table_case(command, text, extra):
    """The argv of a :data:`TABLE_CASES` row.

    In ``extra``, ``+name=content`` writes a file beside the scene and ``@name=content`` also
    passes its path.
    """

    def make(folder):
        argv = [command]
        if text == "/":
            argv.append(str(folder))
        elif text is not None:
            argv.append(_scene(folder, text))
        for item in extra:
            if item[:1] in "@+" and "=" in item:
                name, content = item[1:].split("=", 1)
                (folder / name).write_text(content)
                if item[0] == "+":
                    continue
                item = str(folder / name)
            argv.append(item)
        if "--out" not in argv:
            argv += ["--out", str(folder / "o")]
        return argv

    return make


for _ident, _expected, _command, _text, _extra in TABLE_CASES:
    case(_ident, _expected)(_table_case(_command, _text, _extra))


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
    only = set(sys.argv[1:])  # case ids, or "table" for the rows of TABLE_CASES
    if "table" in only:
        only |= {row[0] for row in TABLE_CASES}
    for param in CASES:
        if only and param.id not in only:
            continue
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
        print(f"| {param.id} | {code} | {verdict} | `{first}` |", flush=True)
    print(f"\n{counts}", file=sys.stderr)
