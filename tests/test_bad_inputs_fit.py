"""Bad fit inputs: scenes and data files (exit 2, one line) and ``ej.fit``'s arguments.

Shared helpers, the case runner and the contract the cases check (exit 2, one line, no
traceback, no file written) are in ``tests/_bad_inputs.py``; ``python
tests/_bad_inputs.py`` prints the table of tests/README.md for every file.
"""

from __future__ import annotations

import numpy as np
import pytest
from _bad_inputs import (
    D_CSV,
    FIT,
    NAN,
    SI_FIT,
    _api_model,
    _api_series,
    _mm_data,
    _no_build,
    _scene,
    api_params,
    case_registry,
    check_exit_2_one_line,
    check_raises_naming_it,
    register_table,
    run_case,
)

CASES, case = case_registry()


# -- every table and key (issue 12, second round): wrong types, ranges, typos, conflicts -----
# Each row: id, the text the one line must hold, the subcommand, the scene text (None: the
# default scene) and extra argv. All are refused while the scene is read or checked, before
# anything is compiled; a refused ``run`` never reaches its (tiny) computation.
TABLE_CASES = [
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
register_table(case, TABLE_CASES)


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


@pytest.mark.parametrize(("make", "expected"), CASES)
def test_bad_input_exits_2_with_one_line(make, expected, tmp_path):
    check_exit_2_one_line(make, expected, tmp_path)


def test_missing_fit_data_is_refused_before_the_scene_is_built(tmp_path, monkeypatch):
    _no_build(monkeypatch)
    make = lambda f: ["fit", _scene(f, FIT), "--data", str(f / "nope.csv"), "--out", str(f / "o")]
    code, lines, _ = run_case(make, tmp_path)
    assert code == 2 and len(lines) == 1 and "data file not found" in lines[0], lines


API_CASES = [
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
]


@pytest.mark.parametrize(("call", "kind", "expected"), api_params(API_CASES))
def test_bad_api_argument_raises_naming_it(call, kind, expected):
    """Every bad API argument raises the stated type; its first line names it and its range."""
    check_raises_naming_it(call, kind, expected)
