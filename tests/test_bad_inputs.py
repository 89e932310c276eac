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

import functools
import os
import sys
from pathlib import Path

import numpy as np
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


@case("scene-not-utf8", "s.toml: not a UTF-8 text file")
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


@case("samples-file-not-utf8", "in.csv: not a UTF-8 text file")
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


# -- resource guards (efn_jax._core._resources): refused before anything is allocated or run ---------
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


@case("fit-data-not-utf8", "d.csv: not a UTF-8 text file")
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
    "fabrication-with-networks-count",
    "[fabrication] n_chambers: 10: with [[network]] only 'auto' (each network's own budget",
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


# -- paths are checked before the scene is built; design-path errors are one line -------------


def _no_build(monkeypatch):
    """Make building or running a scene fail loudly: a path check must come first."""
    from efn_jax._app._runs import _scene

    def refuse(*args, **kwargs):
        raise AssertionError("the scene was built before the paths were checked")

    monkeypatch.setattr(_scene, "build", refuse)
    monkeypatch.setattr(_scene, "execute", refuse, raising=False)


def test_bad_out_is_refused_before_the_scene_is_built(tmp_path, monkeypatch):
    """``run --out FILE/sub`` is exit 2 without building (it took 44–53 s before issue 12)."""
    _no_build(monkeypatch)
    (tmp_path / "README.md").write_text("x")
    make = lambda f: ["run", _scene(f, MODEL), "--out", str(f / "README.md" / "sub")]
    code, lines, _ = run_case(make, tmp_path)
    assert code == 2 and len(lines) == 1 and "is a file, not a folder" in lines[0], lines


def test_missing_fit_data_is_refused_before_the_scene_is_built(tmp_path, monkeypatch):
    _no_build(monkeypatch)
    make = lambda f: ["fit", _scene(f, FIT), "--data", str(f / "nope.csv"), "--out", str(f / "o")]
    code, lines, _ = run_case(make, tmp_path)
    assert code == 2 and len(lines) == 1 and "data file not found" in lines[0], lines


@pytest.mark.parametrize(
    "error",
    [
        "ValueError('design: learning_rate must be finite and in (0, 1000], got -1.0\\nmore')",
        "ResourceError('the design with N=5, M=100000 would take about 3 h')",
    ],
    ids=["value-error", "resource-error"],
)
def test_design_path_value_and_resource_errors_are_exit_2_one_line(tmp_path, monkeypatch, error):
    """A ValueError or ResourceError raised inside the design path: exit 2, its first line."""
    from efn_jax._app._runs import _studies
    from efn_jax._core._resources import ResourceError as RE

    exc = eval(error, {"ResourceError": RE, "ValueError": ValueError})

    def fail(*args, **kwargs):
        raise exc

    monkeypatch.setattr(_studies, "run_study", fail)
    make = lambda f: ["design", _scene(f, DESIGN), "--out", str(f / "o")]
    code, lines, left = run_case(make, tmp_path)
    assert code == 2, (code, lines)
    assert len(lines) == 1 and lines[0].endswith(str(exc).splitlines()[0]), lines
    assert "[design]: " in lines[0] and "s.toml" in lines[0]


# -- the Python API: one table of bad arguments (issue 12) ------------------------------------
# Each row: id, a function that makes the call, the exception type, and the text its first
# line must hold (the parameter, the value and what is allowed). All fail before anything
# heavy is compiled (the resource guards estimate from the static sizes); the traced checks
# use a tiny jitted function (``Model.checked`` / ``Inlet.checked``, what the solvers call).


def _api_model(**kw):
    import efn_jax as ej

    return ej.Model(tau=0.1, zeta=0.1, n_modes=4, n_pressure_modes=8, **kw)


def _api_actuator(**kw):
    import dataclasses

    import efn_jax as ej

    return dataclasses.replace(ej.Actuator.gamus2018(), **kw)


def _api_series(D=None, n=9):
    from efn_jax._fit._data import TimeSeries

    return TimeSeries(np.linspace(0.0, 2.0, n), np.zeros(n) if D is None else D)


def _api_design(**kw):
    import efn_jax as ej

    objective = kw.pop("objective", lambda m: 0.0)
    start = kw.pop("start", "uniform")
    return ej.design(objective, _api_model(), start=start, verify=False, figures=False, **kw)


def _jit(fn, value):
    import jax

    return jax.jit(fn)(value)


class ResourceError(Exception):
    """Placeholder replaced by :class:`efn_jax._core._resources.ResourceError` at test time."""


BIG = {"tau": 0.1, "zeta": 0.1, "n_pressure_modes": 100_000}
NAN, INF = float("nan"), float("inf")
T5 = np.linspace(0.0, 2.0, 5)
API_CASES = [
    # ej.Model
    (
        "model-tau-string",
        lambda ej: ej.Model(tau="abc", zeta=0.1),
        TypeError,
        "Model.tau must be a real number, got 'abc'",
    ),
    (
        "model-tau-negative",
        lambda ej: ej.Model(tau=-1.0, zeta=0.1),
        ValueError,
        "Model.tau must be finite and in (0.0, inf), got -1.0",
    ),
    (
        "model-tau-nan",
        lambda ej: ej.Model(tau=NAN, zeta=0.1),
        ValueError,
        "Model.tau must be finite and in (0.0, inf), got nan",
    ),
    (
        "model-tau-inf",
        lambda ej: ej.Model(tau=INF, zeta=0.1),
        ValueError,
        "Model.tau must be finite and in (0.0, inf), got inf",
    ),
    (
        "model-tau-shape",
        lambda ej: ej.Model(tau=np.ones(3), zeta=0.1),
        ValueError,
        "Model.tau must have shape (), got shape (3,)",
    ),
    (
        "model-zeta-1.5",
        lambda ej: ej.Model(tau=0.1, zeta=1.5),
        ValueError,
        "Model.zeta must be finite and in [0.0, 1.0), got 1.5",
    ),
    (
        "model-zeta-negative",
        lambda ej: ej.Model(tau=0.1, zeta=-0.1),
        ValueError,
        "Model.zeta must be finite and in [0.0, 1.0), got -0.1",
    ),
    (
        "model-gain-nan",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, gain=NAN),
        ValueError,
        "Model.gain must be finite",
    ),
    (
        "model-gain-string",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, gain="x"),
        TypeError,
        "Model.gain must be a real number, got 'x'",
    ),
    (
        "model-n-modes-zero",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, n_modes=0),
        ValueError,
        "Model.n_modes must be in [1, 5000], got 0",
    ),
    (
        "model-n-modes-float",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, n_modes=2.5),
        TypeError,
        "Model.n_modes must be an integer, got 2.5",
    ),
    (
        "model-n-pressure-modes-negative",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, n_pressure_modes=-3),
        ValueError,
        "Model.n_pressure_modes must be in [1, 100000], got -3",
    ),
    (
        "model-order-zero",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, order=0),
        ValueError,
        "Model.order must be in [1, 64], got 0",
    ),
    (
        "model-n-panels-zero",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, n_panels=0),
        ValueError,
        "Model.n_panels must be in [1, 100000], got 0",
    ),
    (
        "model-beam-typo",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, beam="timoshenk"),
        ValueError,
        "Model.beam must be one of ('euler-bernoulli', 'timoshenko'), got 'timoshenk'",
    ),
    (
        "model-length-ratio-negative",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, length_ratio=-1.0),
        ValueError,
        "Model.length_ratio must be finite and in [0.0, inf), got -1.0",
    ),
    (
        "model-layout-not-a-layout",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, layout=1.0),
        TypeError,
        "Model.layout must be an efn_jax Layout, got 1.0",
    ),
    (
        "model-rotary-inertia-negative",
        lambda ej: ej.Model(tau=0.1, zeta=0.1, rotary_inertia=-1.0),
        ValueError,
        "Model.rotary_inertia must be finite and in [0, 1], got -1.0",
    ),
    # ej.Actuator, ej.fluid
    (
        "actuator-E-negative",
        lambda ej: _api_actuator(E=-1.0),
        ValueError,
        "Actuator.E must be a finite positive Young's modulus in Pa, got -1.0",
    ),
    (
        "actuator-E-nan",
        lambda ej: _api_actuator(E=NAN),
        ValueError,
        "Actuator.E must be a finite positive Young's modulus in Pa, got nan",
    ),
    (
        "actuator-h-string",
        lambda ej: _api_actuator(h="x"),
        TypeError,
        "Actuator.h must be a real number, got 'x'",
    ),
    (
        "actuator-zeta-one",
        lambda ej: _api_actuator(zeta=1.0),
        ValueError,
        "Actuator.zeta must be a finite damping ratio in [0, 1), got 1.0",
    ),
    (
        "actuator-h_f-above-h",
        lambda ej: _api_actuator(h_f=1.0),
        ValueError,
        "Actuator.h_f must be smaller than Actuator.h = 0.012 m",
    ),
    (
        "actuator-l-below-L",
        lambda ej: _api_actuator(l=0.01),
        ValueError,
        "Actuator.l must exceed Actuator.L = 0.2 m",
    ),
    (
        "actuator-poisson-0.7",
        lambda ej: _api_actuator(poisson_ratio=0.7),
        ValueError,
        "Actuator.poisson_ratio must be finite and in (-1, 0.5], got 0.7",
    ),
    (
        "fluid-unknown",
        lambda ej: ej.fluid("watr"),
        ValueError,
        "unknown fluid 'watr' (did you mean 'water'?)",
    ),
    (
        "fluid-negative-viscosity",
        lambda ej: ej.fluid(-1.0),
        ValueError,
        "Fluid.viscosity must be a finite positive viscosity in Pa·s, got -1.0",
    ),
    # every inlet
    (
        "step-string",
        lambda ej: ej.Step("a"),
        TypeError,
        "Step.amplitude must be a real number, got 'a'",
    ),
    ("step-nan", lambda ej: ej.Step(NAN), ValueError, "Step.amplitude must be finite, got nan"),
    (
        "step-array",
        lambda ej: ej.Step(np.ones(2)),
        ValueError,
        "Step.amplitude must have shape (), got shape (2,)",
    ),
    (
        "smoothed-step-delta-zero",
        lambda ej: ej.SmoothedStep(1.0, 0.0),
        ValueError,
        "SmoothedStep.delta must be a rise time in units of 1/Omega (finite, > 0), got 0.0",
    ),
    (
        "smoothed-step-delta-negative",
        lambda ej: ej.SmoothedStep(1.0, -1.0),
        ValueError,
        "SmoothedStep.delta must be a rise time in units of 1/Omega (finite, > 0), got -1.0",
    ),
    (
        "release-inf",
        lambda ej: ej.Release(INF),
        ValueError,
        "Release.amplitude must be finite, got inf",
    ),
    (
        "sine-frequency-negative",
        lambda ej: ej.Sine(1.0, -1.0),
        ValueError,
        "Sine.frequency must be a finite angular frequency >= 0, got -1.0",
    ),
    (
        "sine-phase-nan",
        lambda ej: ej.Sine(1.0, 1.0, NAN),
        ValueError,
        "Sine.phase must be finite, got nan",
    ),
    (
        "bump-width-zero",
        lambda ej: ej.Bump(1.0, 0.0),
        ValueError,
        "Bump.width must be a duration in units of 1/Omega (finite, > 0), got 0.0",
    ),
    (
        "bump-width-none",
        lambda ej: ej.Bump(1.0, None),
        TypeError,
        "Bump.width must be a real number, got None",
    ),
    (
        "samples-decreasing",
        lambda ej: ej.Samples([0.0, 2.0, 1.0], [0.0, 1.0, 1.0]),
        ValueError,
        "Samples.times must be strictly increasing; entry 2 (1.0) does not exceed entry 1 (2.0)",
    ),
    (
        "samples-shape",
        lambda ej: ej.Samples([0.0, 1.0, 2.0], [0.0, 1.0]),
        ValueError,
        "Samples.values must have the shape of Samples.times (3,), got (2,)",
    ),
    (
        "samples-nan",
        lambda ej: ej.Samples([0.0, 1.0], [0.0, NAN]),
        ValueError,
        "Samples: sample 1 is not finite (T = 1.0, value nan)",
    ),
    (
        "samples-negative-start",
        lambda ej: ej.Samples([-1.0, 1.0], [0.0, 1.0]),
        ValueError,
        "Samples.times must start at T >= 0, got -1.0",
    ),
    # every layout
    (
        "uniform-nan",
        lambda ej: ej.Uniform(NAN),
        ValueError,
        "Uniform.value must be finite, got nan",
    ),
    (
        "uniform-string",
        lambda ej: ej.Uniform("x"),
        TypeError,
        "layout values must be real numbers, got 'x'",
    ),
    ("uniform-zero", lambda ej: ej.Uniform(0.0), ValueError, "Uniform.value must be non-zero"),
    (
        "segments-edges",
        lambda ej: ej.Segments([1.0, 2.0], [0.0, 0.7, 0.5]),
        ValueError,
        "Segments.edges must increase strictly from 0 to 1, got [0.0, 0.7, 0.5]",
    ),
    (
        "segments-edges-length",
        lambda ej: ej.Segments([1.0, 2.0], [0.0, 1.0]),
        ValueError,
        "Segments.edges must have shape (3,), got (2,)",
    ),
    (
        "segments-empty",
        lambda ej: ej.Segments([]),
        ValueError,
        "Segments.values must be a non-empty 1-D array, got shape (0,)",
    ),
    (
        "mode-isolating-zero",
        lambda ej: ej.ModeIsolating(0),
        ValueError,
        "ModeIsolating.mode must be in [1, 2000], got 0",
    ),
    (
        "mode-isolating-float",
        lambda ej: ej.ModeIsolating(2.5),
        TypeError,
        "ModeIsolating.mode must be an integer, got 2.5",
    ),
    (
        "chebyshev-empty",
        lambda ej: ej.Chebyshev([]),
        ValueError,
        "Chebyshev.coefficients must be a non-empty 1-D array, got shape (0,)",
    ),
    (
        "chebyshev-nan",
        lambda ej: ej.Chebyshev([1.0, NAN]),
        ValueError,
        "Chebyshev.coefficients must be finite, got [1.0, nan]",
    ),
    (
        "sampled-X-decreasing",
        lambda ej: ej.Sampled([0.5, 0.2], [1.0, 2.0]),
        ValueError,
        "Sampled.X must be strictly increasing",
    ),
    (
        "sampled-X-above-1",
        lambda ej: ej.Sampled([0.0, 1.5], [1.0, 2.0]),
        ValueError,
        "Sampled.X must be finite and in [0.0, 1.0], got [0.0, 1.5]",
    ),
    (
        "sampled-shape",
        lambda ej: ej.Sampled([0.0, 0.5, 1.0], [1.0, 2.0]),
        ValueError,
        "Sampled.values must have shape (3,), got (2,)",
    ),
    # ej.response
    (
        "response-method-typo",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, method="closd"),
        ValueError,
        "method must be one of ('closed', 'lti', 'ode', 'pde', 'fd'), got 'closd'",
    ),
    (
        "response-T-decreasing",
        lambda ej: ej.response(_api_model(), ej.Step(), [0.0, 2.0, 1.0]),
        ValueError,
        "T must be non-decreasing",
    ),
    (
        "response-T-nan",
        lambda ej: ej.response(_api_model(), ej.Step(), [0.0, NAN]),
        ValueError,
        "T must be finite; entry 1",
    ),
    (
        "response-T-negative",
        lambda ej: ej.response(_api_model(), ej.Step(), [-1.0, 1.0]),
        ValueError,
        "T must be >= 0 (the inlet starts at T = 0), got -1.0",
    ),
    (
        "response-X-above-1",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, X=2.0),
        ValueError,
        "X must be finite and in [0.0, 1.0], got [2.0]",
    ),
    (
        "response-inlet-not-inlet",
        lambda ej: ej.response(_api_model(), 1.0, T5),
        TypeError,
        "inlet must be an efn_jax inlet (Step, Sine, ...), got 1.0",
    ),
    (
        "response-model-not-model",
        lambda ej: ej.response("m", ej.Step(), T5),
        TypeError,
        "model must be an efn_jax.Model or PreparedModel, got str",
    ),
    (
        "response-field-typo",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, fields=("deflecton",)),
        ValueError,
        "fields must be a non-empty subset of ('deflection', 'elastic', 'quasi_static', 'pressure'), got ('deflecton',)",
    ),
    (
        "response-option-typo",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, method="lti", max_stp=0.1),
        TypeError,
        "method='lti' got unknown options ['max_stp']",
    ),
    (
        "response-max-step-negative",
        lambda ej: ej.response(_api_model(), ej.Step(), T5, method="lti", max_step=-1.0),
        ValueError,
        "max_step must be finite and in (0.0, inf), got -1.0",
    ),
    (
        "response-closed-bump",
        lambda ej: ej.response(_api_model(), ej.Bump(), T5, method="closed"),
        ValueError,
        "method='closed' needs an inlet that is a sum of exponentials",
    ),
    # ej.frf, ej.pressure, ej.modal_excitation, ej.leakage, ej.prepare, Model.coupling
    (
        "frf-nu-negative",
        lambda ej: ej.frf(_api_model(), [-1.0, 1.0]),
        ValueError,
        "nu must be finite and in [0.0, inf), got [-1.0, 1.0]",
    ),
    (
        "frf-nu-nan",
        lambda ej: ej.frf(_api_model(), [NAN]),
        ValueError,
        "nu must be finite and in [0.0, inf), got [nan]",
    ),
    (
        "frf-pressure-typo",
        lambda ej: ej.frf(_api_model(), [1.0], pressure="exakt"),
        ValueError,
        "pressure must be one of ('modal', 'exact'), got 'exakt'",
    ),
    (
        "frf-field-typo",
        lambda ej: ej.frf(_api_model(), [1.0], fields=("modl",)),
        ValueError,
        "fields must be a non-empty subset of ('deflection', 'elastic', 'quasi_static', 'pressure', 'modal'), got ('modl',)",
    ),
    (
        "frf-X-negative",
        lambda ej: ej.frf(_api_model(), [1.0], X=-0.5),
        ValueError,
        "X must be finite and in [0.0, 1.0], got [-0.5]",
    ),
    (
        "pressure-X-above-1",
        lambda ej: ej.pressure(_api_model(), ej.Step(), T5, X=1.5),
        ValueError,
        "X must be finite and in [0.0, 1.0], got [1.5]",
    ),
    (
        "pressure-T-nan",
        lambda ej: ej.pressure(_api_model(), ej.Step(), [0.0, NAN]),
        ValueError,
        "T must be finite; entry 1",
    ),
    (
        "pressure-inlet-string",
        lambda ej: ej.pressure(_api_model(), "step", T5),
        TypeError,
        "inlet must be an efn_jax inlet (Step, Sine, ...), got 'step'",
    ),
    (
        "modal-excitation-nu-negative",
        lambda ej: ej.modal_excitation(_api_model(), -1.0),
        ValueError,
        "nu must be finite and in [0.0, inf), got [-1.0]",
    ),
    (
        "modal-excitation-nu-nan",
        lambda ej: ej.modal_excitation(_api_model(), NAN),
        ValueError,
        "nu must be finite and in [0.0, inf), got [nan]",
    ),
    (
        "modal-excitation-model-string",
        lambda ej: ej.modal_excitation("m", 1.0),
        TypeError,
        "model must be an efn_jax.Model or PreparedModel, got str",
    ),
    (
        "leakage-mode-zero",
        lambda ej: ej.leakage(_api_model(), 0),
        ValueError,
        "mode must be an integer >= 1, got 0",
    ),
    (
        "leakage-band-reversed",
        lambda ej: ej.leakage(_api_model(), 2, band=(50.0, 10.0)),
        ValueError,
        "band must be (lo, hi) with 0 <= lo < hi, got (50.0, 10.0)",
    ),
    (
        "prepare-X-above-1",
        lambda ej: ej.prepare(_api_model(), X=2.0),
        ValueError,
        "X must be finite and in [0.0, 1.0], got [2.0]",
    ),
    (
        "prepare-field-typo",
        lambda ej: ej.prepare(_api_model(), fields=("deflecton",)),
        ValueError,
        "got ('deflecton',)",
    ),
    # resource guards of the entry points that had none (efn_jax._core._resources)
    (
        "prepare-M-1e5",
        lambda ej: ej.prepare(ej.Model(n_modes=20, **BIG), X=np.linspace(0, 1, 2000)),
        ResourceError,
        "prepare with N=20, M=100000 (628320 quadrature nodes) at 2000 points would need about",
    ),
    (
        "coupling-M-1e5",
        lambda ej: ej.Model(n_modes=2000, **BIG).coupling(),
        ResourceError,
        "Model.coupling with N=2000, M=100000 (628320 quadrature nodes) would need about",
    ),
    (
        "pressure-1e6-times",
        lambda ej: ej.pressure(
            ej.Model(n_modes=20, **BIG),
            ej.Step(),
            np.linspace(0, 1, 10**6),
            X=np.linspace(0, 1, 100),
        ),
        ResourceError,
        "pressure at 1e+06 times and 100 points would need about",
    ),
    (
        "modal-excitation-M-1e5",
        lambda ej: ej.modal_excitation(ej.Model(n_modes=2000, **BIG), np.linspace(0, 10, 10**5)),
        ResourceError,
        "modal_excitation with N=2000, M=100000 at 1e+05 frequencies would need about",
    ),
    # ej.plan, ej.sweep
    (
        "plan-tolerance-negative",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, tolerance=-1.0),
        ValueError,
        "tolerance must be finite and > 0, got -1.0",
    ),
    (
        "plan-method-typo",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, method="closd"),
        ValueError,
        "method must be one of ('closed', 'lti', 'ode', 'pde', 'fd'), got 'closd' (did you mean 'closed'?)",
    ),
    (
        "plan-regime-typo",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, regime="visc"),
        ValueError,
        "regime must be one of ('inviscid', 'coupled', 'quasi-static'), got 'visc'",
    ),
    (
        "plan-n-modes-zero",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, n_modes=0),
        ValueError,
        "n_modes must be in [1, 5000], got 0",
    ),
    (
        "plan-n-pressure-modes-float",
        lambda ej: ej.plan(_api_model(), ej.Step(), T5, n_pressure_modes=2.5),
        TypeError,
        "n_pressure_modes must be an integer or None, got 2.5",
    ),
    (
        "sweep-fn-not-callable",
        lambda ej: ej.sweep(1.0, np.ones(3)),
        TypeError,
        "sweep: fn must be callable (one batch element -> result), got 1.0",
    ),
    # ej.design
    (
        "design-learning-rate-negative",
        lambda ej: _api_design(optimizer="adam", learning_rate=-1.0, steps=1),
        ValueError,
        "design: learning_rate must be finite and in (0, 1000], got -1.0",
    ),
    (
        "design-learning-rate-nan",
        lambda ej: _api_design(optimizer="adam", learning_rate=NAN, steps=1),
        ValueError,
        "design: learning_rate must be finite and in (0, 1000], got nan",
    ),
    (
        "design-learning-rate-string",
        lambda ej: _api_design(learning_rate="fast"),
        TypeError,
        "design: learning_rate must be a real number, got 'fast'",
    ),
    (
        "design-tol-negative",
        lambda ej: _api_design(tol=-1.0, steps=1),
        ValueError,
        "design: tol must be finite and in [0, inf], got -1.0",
    ),
    (
        "design-rounding-inf",
        lambda ej: _api_design(rounding=INF, steps=1),
        ValueError,
        "design: rounding must be finite and in [0, inf], got inf",
    ),
    (
        "design-target-nan",
        lambda ej: _api_design(target=NAN, steps=1),
        ValueError,
        "design: target must be finite",
    ),
    (
        "design-steps-zero",
        lambda ej: _api_design(steps=0),
        ValueError,
        "steps must be an integer >= 1, got 0",
    ),
    (
        "design-optimizer-typo",
        lambda ej: _api_design(optimizer="adma", steps=1),
        ValueError,
        "optimizer must be 'lbfgs' or 'adam', got 'adma'",
    ),
    (
        "design-option-typo",
        lambda ej: _api_design(stpes=1),
        TypeError,
        "design: unknown option 'stpes' (did you mean 'steps'?)",
    ),
    (
        "design-start-typo",
        lambda ej: _api_design(start="unifrom", steps=1),
        ValueError,
        "design: start must be 'uniform', 'mode:K' with an integer K >= 1, or an array θ, got 'unifrom'",
    ),
    (
        "design-objective-not-callable",
        lambda ej: _api_design(objective=1.0, steps=1),
        TypeError,
        "design: objective must be callable (model -> scalar), got 1.0",
    ),
    # ej.fit
    (
        "fit-data-tuple",
        lambda ej: ej.fit((np.linspace(0, 1, 9), np.zeros(9)), _api_model(), ej.Step()),
        TypeError,
        "fit: data must be a TimeSeries or FrequencyData (e.g. from efn_jax.read_data), got tuple",
    ),
    (
        "fit-params-typo",
        lambda ej: ej.fit(_api_series(), _api_model(), ej.Step(), params=("gian",)),
        ValueError,
        "unknown fit parameter 'gian' (did you mean 'gain'?)",
    ),
    (
        "fit-params-empty",
        lambda ej: ej.fit(_api_series(), _api_model(), ej.Step(), params=()),
        ValueError,
        "params is empty",
    ),
    (
        "fit-max-steps-zero",
        lambda ej: ej.fit(_api_series(), _api_model(), ej.Step(), max_steps=0),
        ValueError,
        "fit: max_steps must be an integer >= 1, got 0",
    ),
    (
        "fit-rtol-negative",
        lambda ej: ej.fit(_api_series(), _api_model(), ej.Step(), rtol=-1.0),
        ValueError,
        "fit: rtol must be finite and > 0, got -1.0",
    ),
    (
        "fit-atol-nan",
        lambda ej: ej.fit(_api_series(), _api_model(), ej.Step(), atol=NAN),
        ValueError,
        "fit: atol must be finite and > 0, got nan",
    ),
    (
        "fit-initial-not-fitted",
        lambda ej: ej.fit(_api_series(), _api_model(), ej.Step(), initial={"zet": 0.1}),
        ValueError,
        "initial value for 'zet', which is not fitted",
    ),
    ("fit-series-nan", lambda ej: _api_series(D=np.full(9, NAN)), ValueError, "not finite"),
    ("fit-series-shape", lambda ej: _api_series(D=np.zeros(5)), ValueError, "D"),
    # traced invalid values under jax.jit (equinox.error_if, what the solvers attach)
    (
        "jit-tau-negative",
        lambda ej: _jit(lambda t: ej.Model(tau=t, zeta=0.1).checked().tau, -1.0),
        Exception,
        "Model.tau must be finite and in (0.0, inf), got a value <= 0.0 (traced)",
    ),
    (
        "jit-zeta-1.5",
        lambda ej: _jit(lambda z: ej.Model(tau=0.1, zeta=z).checked().zeta, 1.5),
        Exception,
        "Model.zeta must be finite and in [0.0, 1.0), got a value >= 1.0 (traced)",
    ),
    (
        "jit-gain-nan",
        lambda ej: _jit(lambda g: ej.Model(tau=0.1, zeta=0.1, gain=g).checked().gain, NAN),
        Exception,
        "Model.gain must be finite and in [-inf, inf], got NaN (traced)",
    ),
    (
        "jit-bump-width-negative",
        lambda ej: _jit(lambda w: ej.Bump(1.0, w).checked().width, -1.0),
        Exception,
        "Bump.width must be finite and in (0.0, inf), got a value <= 0.0 (traced)",
    ),
    (
        "jit-smoothed-step-delta-zero",
        lambda ej: _jit(lambda d: ej.SmoothedStep(1.0, d).checked().delta, 0.0),
        Exception,
        "SmoothedStep.delta must be finite and in (0.0, inf), got a value <= 0.0 (traced)",
    ),
    (
        "jit-sine-frequency-negative",
        lambda ej: _jit(lambda f: ej.Sine(1.0, f).checked().frequency, -1.0),
        Exception,
        "Sine.frequency must be finite and in [0.0, inf), got a value < 0.0 (traced)",
    ),
]


@pytest.mark.parametrize(
    ("call", "kind", "expected"),
    [pytest.param(c, k, e, id=i) for i, c, k, e in API_CASES],
)
def test_bad_api_argument_raises_naming_it(call, kind, expected):
    """Every bad API argument raises the stated type; its first line names it and its range."""
    import efn_jax as ej
    from efn_jax._core._resources import ResourceError as Real

    kind = Real if kind is ResourceError else kind
    with pytest.raises(kind) as info:
        call(ej)
    first = str(info.value).strip().splitlines()
    text = str(info.value) if kind is Exception else (first[0] if first else "")
    assert expected in text, text[:500]
    assert "np.float64" not in text


@pytest.mark.slow
def test_jit_response_with_a_negative_tau_fails_naming_it():
    """Under ``jax.jit`` the whole response (not only ``Model.checked``) fails with the name."""
    import jax

    import efn_jax as ej

    def tip(t):
        model = ej.Model(tau=t, zeta=0.1, n_modes=4, n_pressure_modes=8)
        return ej.response(model, ej.Bump(1.0, 0.5), T5, method="lti").tip

    with pytest.raises(Exception, match=r"Model\.tau must be finite and in \(0\.0, inf\), got"):
        jax.jit(tip)(-1.0)
    with pytest.raises(Exception, match=r"Bump\.width must be finite"):
        jax.jit(lambda w: ej.response(_api_model(), ej.Bump(1.0, w), T5, method="lti").tip)(-1.0)


@pytest.mark.slow
def test_ode_under_jvp_says_it_is_reverse_mode_only():
    """``method='ode'`` (diffrax, checkpointed adjoint) has no forward mode: a clear error."""
    import jax

    import efn_jax as ej

    def tip(tau):
        model = ej.Model(tau=tau, zeta=0.2, n_modes=4, n_pressure_modes=8)
        return ej.response(model, ej.SmoothedStep(1.0, 0.5), T5, method="ode").tip[-1]

    with pytest.raises(TypeError, match=r"method='ode' supports reverse-mode derivatives only"):
        jax.jvp(tip, (0.5,), (1.0,))


# -- run-time checks under the user's own jax.jit: one line (issue 12, session 6) -------------
def _response_tip(tau, zeta):
    import efn_jax as ej

    model = ej.Model(tau=tau, zeta=zeta, n_modes=4, n_pressure_modes=8)
    return ej.response(model, ej.Step(1.0), T5).tip


def _frf_tip(zeta):
    import efn_jax as ej

    model = ej.Model(tau=0.1, zeta=zeta, n_modes=4, n_pressure_modes=8)
    return ej.frf(model, T5).tip


@functools.cache
def _wrapped(wrapper):
    """One compiled function per wrapper, shared by the cases (a compilation with run-time
    checks is never read from the persistent cache: ~6 s each on the 2-core CI machine)."""
    import equinox as eqx
    import jax

    return {
        "jit": jax.jit(_response_tip),
        "jit-vmap": jax.jit(jax.vmap(_frf_tip)),
        "filter_jit": eqx.filter_jit(_response_tip),
    }[wrapper]


def _run_time_error(wrapper, *values):
    import jax
    import jax.numpy as jnp

    with pytest.raises(RuntimeError) as info:
        jax.block_until_ready(_wrapped(wrapper)(*(jnp.asarray(v) for v in values)))
    return info.value


TAU_LINE = "Model.tau must be finite and in (0.0, inf), got a value <= 0.0 (traced)"
JIT_LINES = [
    # (id, wrapper, arguments, the one line); "jit" shares one compilation
    ("response-tau-negative", "jit", (-1.0, 0.1), TAU_LINE),
    ("response-zeta-1.5", "jit", (0.1, 1.5),
     "Model.zeta must be finite and in [0.0, 1.0), got a value >= 1.0 (traced)"),
    ("response-tau-nan", "jit", (NAN, 0.1),
     "Model.tau must be finite and in (0.0, inf), got NaN (traced)"),
    ("response-zeta-inf", "jit", (0.1, INF),
     "Model.zeta must be finite and in [0.0, 1.0), got inf (traced)"),
    pytest.param("frf-zeta-negative-vmap", "jit-vmap", ([0.1, -0.5],),
     "Model.zeta must be finite and in [0.0, 1.0), got a value < 0.0 (traced)",
     marks=pytest.mark.slow),
    pytest.param("response-tau-negative-filter-jit", "filter_jit", (-1.0, 0.1), TAU_LINE,
     marks=pytest.mark.slow),
]  # fmt: skip


@pytest.mark.parametrize(
    ("wrapper", "values", "line"),
    [
        pytest.param(*c.values[1:], id=c.values[0], marks=c.marks)
        if hasattr(c, "marks")
        else pytest.param(*c[1:], id=c[0])
        for c in JIT_LINES
    ],
)
def test_jit_error_is_one_line_naming_parameter_value_and_range(wrapper, values, line):
    """An invalid traced value under the user's own ``jax.jit`` (or vmap, or
    ``eqx.filter_jit``) fails at run time; :func:`efn_jax.error_line` returns exactly the
    check's one line (parameter, what is wrong with the value, allowed range).

    The error's own first line is jaxlib's (``INTERNAL: CpuCallback error calling callback:
    Traceback …``) or equinox's (a stack banner); no library can set it, hence the helper and
    the CLI's mapping (below)."""
    import efn_jax as ej

    error = _run_time_error(wrapper, *values)
    assert line in str(error)
    assert ej.error_line(error) == line
    assert "\n" not in line and "np.float64" not in line


def test_error_line_is_none_for_other_errors():
    import efn_jax as ej

    assert ej.error_line(RuntimeError("INTERNAL: something else")) is None
    assert ej.error_line(ValueError("Model.tau must be finite")) is None  # not a traced check


@pytest.mark.parametrize("command", ["run", "design"])
def test_cli_maps_a_jit_check_to_exit_2_with_its_line(command, tmp_path, monkeypatch, capsys):
    """A run-time check that fires in a command (here: the JaxRuntimeError of a real
    ``jax.jit`` call with τ = −1, raised where the command would compute) is exit 2 and the
    one line, not exit 1 "internal error" with jaxlib's traceback text."""
    import efn_jax._app._runs as app
    from efn_jax import cli

    error = _run_time_error("jit", -1.0, 0.1)

    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(app, "run_scene" if command == "run" else "run_design_scene", fail)
    scene = ROOT / "efn_jax" / "scenes" / "default.toml"
    argv = [command, str(scene), "--out", str(tmp_path / "out")]
    code = cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert err == [f"efn-jax: {TAU_LINE}"]
    # an unrelated runtime error stays an internal error (exit 1)
    monkeypatch.setattr(
        app,
        "run_scene" if command == "run" else "run_design_scene",
        lambda *a, **k: (_ for _ in ()).throw(RuntimeError("INTERNAL: boom")),
    )
    assert cli.main(argv) == 1
    assert "internal error" in capsys.readouterr().err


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
