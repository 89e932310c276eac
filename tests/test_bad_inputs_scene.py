"""Bad scenes for ``efn-jax run``: every one is exit 2 and one line naming the fault.

Scene files, tables, keys and values (the scene schema), the computations a scene asks for
that cannot give a result, and the resource guards a scene reaches.

Shared helpers, the case runner and the contract the cases check (exit 2, one line, no
traceback, no file written) are in ``tests/_bad_inputs.py``; ``python
tests/_bad_inputs.py`` prints the table of tests/README.md for every file.
"""

from __future__ import annotations

import pytest
from _bad_inputs import (
    MODEL,
    TINY,
    _scene,
    case_registry,
    check_exit_2_one_line,
    register_table,
)

CASES, case = case_registry()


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


# -- every table and key (issue 12, second round): wrong types, ranges, typos, conflicts -----
# Each row: id, the text the one line must hold, the subcommand, the scene text (None: the
# default scene) and extra argv. All are refused while the scene is read or checked, before
# anything is compiled; a refused ``run`` never reaches its (tiny) computation.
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
]
register_table(case, TABLE_CASES)


@pytest.mark.parametrize(("make", "expected"), CASES)
def test_bad_input_exits_2_with_one_line(make, expected, tmp_path):
    check_exit_2_one_line(make, expected, tmp_path)
