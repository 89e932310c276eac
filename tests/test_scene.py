"""Scene files: parsing, validation messages, overrides, building (in-process, fast)."""

from pathlib import Path

import numpy as np
import pytest

import efn_jax as ej
from efn_jax._app._keys import SceneError
from efn_jax._app._scene import load_scene
from efn_jax._app._scene_files import parse_override, read_scene
from efn_jax._app._schema import SCHEMA, validate
from efn_jax._io._files import write_atomic

EXAMPLES = sorted((Path(__file__).parents[1] / "examples").glob("*.toml"))


def _problems(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    return info.value.problems, str(path)


def test_default_scene_builds():
    plan = load_scene()
    assert plan.name == "default"
    assert plan.method == "closed"
    assert isinstance(plan.inlet, ej.Step)
    assert plan.actuator is not None and plan.tau == pytest.approx(1e-2)
    assert plan.inlet.amplitude == pytest.approx(1e5 / 2e6)
    assert plan.T[-1] == pytest.approx(6.0 * float(plan.actuator.omega))
    assert plan.regime() in ("inviscid", "coupled", "quasi-static")


def test_unknown_value_suggests(tmp_path):
    problems, path = _problems(tmp_path, '[inlet]\nkind = "stpe"\n')
    assert problems == [
        f"{path}: [inlet] kind: unknown value 'stpe' (did you mean 'step'?); expected one of "
        "'step', 'smoothed_step', 'release', 'sine', 'bump', 'samples'"
    ]


def test_unknown_key_and_table_suggest(tmp_path):
    problems, path = _problems(tmp_path, "[output]\nt_ned = 3.0\n[solvr]\nmethod = 'lti'\n")
    assert len(problems) == 2
    assert f"{path}: [output] t_ned: unknown key (did you mean 't_end'?)" in problems
    assert any(
        p.startswith(f"{path}: [solvr]: unknown table (did you mean [solver]?)") for p in problems
    )


def test_wrong_type_and_negative_length(tmp_path):
    problems, path = _problems(tmp_path, '[actuator]\nL = "long"\nh = -0.01\n')
    assert f"{path}: [actuator] L: expected a number, got the string 'long'" in problems
    assert f"{path}: [actuator] h: must be > 0, got -0.01" in problems


def test_missing_samples_file(tmp_path):
    problems, path = _problems(tmp_path, '[inlet]\nkind = "samples"\nfile = "nope.csv"\n')
    assert len(problems) == 1
    assert problems[0].startswith(f"{path}: [inlet] file: file not found: 'nope.csv'")


def test_library_errors_are_prefixed(tmp_path):
    problems, path = _problems(tmp_path, "[actuator]\nh_f = 0.5\n")
    assert len(problems) == 1 and problems[0].startswith(f"{path}: [actuator]: ")
    assert "h_f" in problems[0]


def test_model_and_actuator_exclusive(tmp_path):
    problems, _ = _problems(tmp_path, "[model]\ntau = 1.0\n[fluid]\nname = 'air'\n")
    assert any("[model]" in p and "not [fluid]" in p for p in problems)


def test_kind_specific_keys(tmp_path):
    problems, path = _problems(tmp_path, "[inlet]\nkind = 'step'\nwidth = 0.1\n")
    assert problems == [f"{path}: [inlet] width: not used by kind 'step' (used by kind 'bump')"]


def test_scene_error_is_value_error():
    assert issubclass(SceneError, ValueError)
    with pytest.raises(ValueError):
        load_scene(text="[fluid]\nname = 'oil'\n", name="x.toml")


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(tmp_path / "absent.toml")


@pytest.mark.parametrize(
    ("text", "keys", "value"),
    [
        ("fluid.name=air", ["fluid", "name"], "air"),
        ("output.t_end=10", ["output", "t_end"], 10),
        ("output.X=[0.5, 1.0]", ["output", "X"], [0.5, 1.0]),
        ("output.plots=false", ["output", "plots"], False),
        ('scene.name="a b"', ["scene", "name"], "a b"),
    ],
)
def test_parse_override(text, keys, value):
    assert parse_override(text) == (keys, value)


def test_bad_override():
    with pytest.raises(SceneError, match="expected KEY=VALUE"):
        parse_override("fluid.name")


def test_overrides_apply():
    plan = load_scene(overrides=["fluid.name=glycerol", "output.n_times=11", "output.frf=false"])
    assert plan.tau == pytest.approx(1.0)
    assert plan.T.shape == (11,) and plan.nu is None


def test_nondimensional_scene_and_si_keys_need_actuator():
    plan = load_scene(
        text="[model]\ntau = 0.1\n[layout]\nkind='chebyshev'\ncoefficients=[1, 0.5]\n",
        name="m.toml",
    )
    assert isinstance(plan.model.layout, ej.Chebyshev) and plan.actuator is None
    with pytest.raises(SceneError, match=r"\[inlet\] pressure_pa: needs a physical"):
        load_scene(text="[model]\ntau = 0.1\n[inlet]\npressure_pa = 1e5\n", name="m.toml")


def test_samples_inline_and_file(tmp_path):
    (tmp_path / "in.csv").write_text("T,P\n0,0\n1,0.5\n2,0.5\n")
    (tmp_path / "s.toml").write_text("[model]\ntau=0.1\n[inlet]\nkind='samples'\nfile='in.csv'\n")
    plan = load_scene(tmp_path / "s.toml")
    assert isinstance(plan.inlet, ej.Samples) and plan.method == "lti"
    np.testing.assert_allclose(np.asarray(plan.inlet.values), [0, 0.5, 0.5])


def test_validate_fills_defaults():
    data, source, base = read_scene(text="[model]\ntau = 1.0\n", name="m.toml")
    tables = validate(data, source, base)
    assert tables["solver"]["method"] == "auto"
    assert tables["output"]["X"] == [1.0]
    assert set(tables) <= set(SCHEMA)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_examples_validate(path):
    plan = load_scene(path)
    assert plan.method in ej.METHODS


def test_write_atomic(tmp_path):
    target = write_atomic(tmp_path / "a.txt", "hello")
    assert target.read_text() == "hello"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


@pytest.mark.parametrize(
    "beam", [pytest.param("timoshenko", marks=pytest.mark.slow), "euler-bernoulli"]
)
def test_derived_natural_frequencies_are_the_models_own(beam):
    """f1_hz, f2_hz of a physical scene = ω_n Ω/(2π) with the scene model's beam theory.

    Reference: the Timoshenko ω_n from ``timoshenko_frequencies`` (checked against an mpmath
    frequency equation in test_timoshenko.py), the EB ones α_n² (1.8751², 4.6941²).
    """
    from efn_jax._core._timoshenko import timoshenko_frequencies

    plan = load_scene(overrides=[f"solver.beam={beam}", "output.n_times=11", "output.frf=false"])
    assert plan.model.beam.name == beam
    derived = plan.derived()
    if beam == "timoshenko":
        omega = timoshenko_frequencies(2, *plan.actuator.beam_parameters().values())
    else:
        omega = np.array([1.8751040687119611, 4.6940911329741745]) ** 2
    scale = derived["omega_rad_per_s"] / (2 * np.pi)
    assert derived["f1_hz"] == pytest.approx(omega[0] * scale, rel=1e-12)
    assert derived["f2_hz"] == pytest.approx(omega[1] * scale, rel=1e-12)
    if beam == "timoshenko":  # 0.31 % and 2.1 % below EB (Table I)
        assert derived["f1_hz"] / (1.8751040687119611**2 * scale) == pytest.approx(
            0.99688, abs=1e-5
        )


@pytest.mark.parametrize(
    "table",
    ["scene", "actuator", "fluid", "model", "layout", "inlet", "solver"]
    + ["design", "front", "fabrication", "network", "output"],
)
def test_scenes_md_documents_exactly_the_schema_keys(table):
    # The reference is efn_jax._app._schema.SCHEMA itself: docs/scenes.md's key table of the section
    # "### `[table]`" (or "### `[[network]]`") lists each of its keys once, and no other.
    import re

    text = (Path(__file__).parents[1] / "docs" / "scenes.md").read_text(encoding="utf-8")
    heading = f"### `[[{table}]]`" if table == "network" else f"### `[{table}]`"
    assert text.count(heading + "\n") == 1, heading
    section = text.split(heading + "\n", 1)[1].split("\n#", 1)[0]
    documented = re.findall(r"^\| `([A-Za-z_0-9]+)` \|", section, flags=re.M)
    assert len(documented) == len(set(documented)), sorted(documented)
    assert set(documented) == set(SCHEMA[table]), (
        sorted(set(SCHEMA[table]) - set(documented)),
        sorted(set(documented) - set(SCHEMA[table])),
    )


# -- the kinds of [inlet] and [layout]: one registration table per family (efn_jax._app._kinds)
#: A minimal table of every registered kind, and what its object must hold. A kind without a
#: row here fails the test below: a new kind comes with its test.
KIND_EXAMPLES = {
    "inlet": {
        "step": ({"amplitude": 0.5}, {"amplitude": 0.5}),
        "smoothed_step": ({"delta": 0.2}, {"amplitude": 1.0, "delta": 0.2}),
        "release": ({}, {"amplitude": 1.0}),
        "sine": ({"frequency": 2.0, "phase": 0.3}, {"frequency": 2.0, "phase": 0.3}),
        "bump": ({"width": 0.3, "amplitude": 2.0}, {"width": 0.3, "amplitude": 2.0}),
        "samples": ({"times": [0.0, 1.0], "values": [0.0, 2.0]}, {"values": [0.0, 2.0]}),
    },
    "layout": {
        "uniform": ({"value": 0.7}, {"value": 0.7}),
        "segments": ({"values": [1.0, -1.0]}, {"values": [1.0, -1.0]}),
        "mode_isolating": ({"mode": 2}, {"mode": 2}),
        "chebyshev": ({"coefficients": [1.0, 0.5]}, {"coefficients": [1.0, 0.5]}),
        "sampled": ({"X": [0.0, 1.0], "values": [1.0, 2.0]}, {"values": [1.0, 2.0]}),
    },
}


@pytest.mark.parametrize("table", ["inlet", "layout"])
def test_every_registered_kind_builds_its_object(table):
    """Each kind of :data:`INLETS` / :data:`LAYOUTS`, from a validated minimal table, builds an
    object of its class holding the table's values (the reference: the values given)."""
    from efn_jax._app._kinds import INLETS, LAYOUTS
    from efn_jax._app._scene import build_inlet, build_layout

    family = {"inlet": INLETS, "layout": LAYOUTS}[table]
    assert list(KIND_EXAMPLES[table]) == list(family.names)
    assert SCHEMA[table]["kind"].choices == family.names
    for kind, (keys, expected) in KIND_EXAMPLES[table].items():
        checked = validate({"model": {"tau": 0.1}, table: {"kind": kind, **keys}}, "k", Path("."))
        spec = checked[table]
        obj = build_inlet(spec, "k") if table == "inlet" else build_layout(spec)
        if table == "inlet":
            assert type(obj) is family[kind].cls, kind
        assert type(obj).__name__.lower() == kind.replace("_", ""), kind
        for name, value in expected.items():
            np.testing.assert_allclose(np.asarray(getattr(obj, name)), value, err_msg=kind)


def test_kind_tables_give_the_schema_its_kind_rules(tmp_path):
    # A key of another kind, a missing key and an SI key without an actuator are read from the
    # registrations; the exponential kinds (closed method) from the inlet classes.
    from efn_jax._app._kinds import INLETS, LAYOUTS
    from efn_jax._app._scene import _closed_inlets

    assert LAYOUTS.owners("values") == ["segments", "sampled"]
    assert INLETS.allowed("sine") == {"kind", "amplitude", "pressure_pa"} | {
        "frequency",
        "frequency_hz",
        "phase",
    }
    assert _closed_inlets() == "a step, smoothed_step, release or sine inlet"
    problems, path = _problems(
        tmp_path, "[model]\ntau = 1\n[layout]\nkind = 'sampled'\nedges = [0]\n"
    )
    assert problems == [
        f"{path}: [layout] edges: not used by kind 'sampled' (used by kind 'segments')",
        f"{path}: [layout] X: missing (needed by kind 'sampled')",
        f"{path}: [layout] values: missing (needed by kind 'sampled')",
    ]
    problems, path = _problems(tmp_path, "[model]\ntau = 1\n[inlet]\nkind = 'bump'\nwidth_s = 1\n")
    assert problems == [
        f"{path}: [inlet] width_s: needs a physical [actuator] (this scene uses [model])"
    ]
