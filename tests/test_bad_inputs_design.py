"""Bad design inputs: scenes (exit 2, one line) and ``ej.design``'s arguments.

[design], [front], [fabrication], [[network]] and the tables that cannot go together, the
errors of the design path, and the arguments of ``ej.design``.

Shared helpers, the case runner and the contract the cases check (exit 2, one line, no
traceback, no file written) are in ``tests/_bad_inputs.py``; ``python
tests/_bad_inputs.py`` prints the table of tests/README.md for every file.
"""

from __future__ import annotations

import pytest
from _bad_inputs import (
    DESIGN,
    INF,
    MODEL,
    NAN,
    _api_design,
    _scene,
    api_params,
    case_registry,
    check_exit_2_one_line,
    check_raises_naming_it,
    register_table,
    run_case,
)

CASES, case = case_registry()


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
TABLE_CASES = [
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
]
register_table(case, TABLE_CASES)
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


@pytest.mark.parametrize(("make", "expected"), CASES)
def test_bad_input_exits_2_with_one_line(make, expected, tmp_path):
    check_exit_2_one_line(make, expected, tmp_path)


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


API_CASES = [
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
]


@pytest.mark.parametrize(("call", "kind", "expected"), api_params(API_CASES))
def test_bad_api_argument_raises_naming_it(call, kind, expected):
    """Every bad API argument raises the stated type; its first line names it and its range."""
    check_raises_naming_it(call, kind, expected)
