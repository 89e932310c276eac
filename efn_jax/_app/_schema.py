"""The scene schema: every table of a scene file, its keys, types, ranges and defaults.

One table → key → :class:`Key` mapping (:data:`SCHEMA`) covers the whole scene, ``[scene]``,
``[actuator]``, ``[fluid]``, ``[model]``, ``[layout]``, ``[inlet]``, ``[output]``, ``[solver]``
and the study tables (``[design]``, ``[front]``, ``[fabrication]``, ``[[network]]``, ``[fit]``:
:mod:`efn_jax._app._study_schema`); ``[inlet]`` and ``[layout]`` are assembled from their
kinds' registration tables (:mod:`efn_jax._app._kinds`). :func:`validate` checks a parsed scene
against it and returns the tables with their defaults filled in. Problems are collected, one
line each, in the form

    scene.toml: [inlet] kind: unknown value 'stpe' (did you mean 'step'?); expected one of …

naming the file, the table, the key, the value given and what is allowed, and raised together
as one :class:`SceneError` (the key type and the errors: :mod:`efn_jax._app._keys`).

Physical inputs have ranges wide enough for any actuator yet narrow enough that the derived
groups (Ω, τ) stay representable in float64: a Young's modulus of 1e-300 Pa is reported as
``[actuator] E: must be >= 1 …``, not as a NaN τ later.
"""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

import numpy as np

from .._core._theories import BEAM_THEORIES
from .._solvers._methods import METHODS
from ._keys import (
    InvalidValue,
    Key,
    SceneError,
    number_key,
    physical_key,
    positive_key,
    quoted,
    show,
    suggest,
)
from ._kinds import INLETS, LAYOUTS
from ._study_schema import STUDY_TABLES

__all__ = ["SCHEMA", "SceneError", "validate"]

SOLVER_METHODS = ("auto", *METHODS)
BEAM_CHOICES = ("auto", *BEAM_THEORIES)
FLUID_NAMES = ("air", "water", "glycerol", "air_paper", "water_paper", "glycerol_paper")

#: The scene schema: table → key → spec. Unknown tables and keys are errors.
SCHEMA: dict[str, dict[str, Key]] = {
    "scene": {
        "name": Key("string", "a label for the scene (default: the file stem)"),
        "description": Key("string", "free text, copied into summary.json"),
    },
    "actuator": {
        "preset": Key("choice", "the base actuator", "gamus2018", choices=("gamus2018",)),
        "E": physical_key("Young's modulus, Pa (gels to steel)", 1.0, 1e13),
        "rho": physical_key("density, kg/m³", 1e-3, 1e5),
        "h": physical_key("beam height, m", 1e-9, 1e3),
        "w": physical_key("beam width, m", 1e-9, 1e3),
        "L": physical_key("beam length, m", 1e-9, 1e4),
        "l": physical_key("total channel length, m (> L)", 1e-9, 1e6),
        "h_f": physical_key("channel height, m (< h)", 1e-10, 1e3),
        "A_P": positive_key("channel area compliance (dimensionless)"),
        "lam": positive_key("slope change per segment per unit p/E (dimensionless)"),
        "phi": positive_key("uniform channel density, segments per metre"),
        "zeta": number_key("damping ratio, [0, 1)", low=0.0, high=1.0),
        "channel_aspect": positive_key("channel width/height"),
        "poisson_ratio": number_key(
            "Poisson ratio ν (Timoshenko shear modulus G = E/(2(1 + ν)))",
            low=-1.0,
            low_open=True,
            high=0.5,
        ),
        "shear_coefficient": number_key(
            "Timoshenko shear coefficient k (default Cowper's 10(1 + ν)/(12 + 11ν))",
            low=0.0,
            low_open=True,
            high=1.0,
        ),
    },
    "fluid": {
        "name": Key("choice", "a preset fluid", choices=FLUID_NAMES),
        "viscosity": physical_key("dynamic viscosity, Pa·s (instead of name)", 1e-8, 1e9),
        "tau_source": Key(
            "choice",
            "'table': τ from Table I; 'paper': τ quoted in §IV-A",
            "table",
            choices=("table", "paper"),
        ),
    },
    "model": {
        "tau": positive_key("τ = Ω t_f* (fluid time over beam time)"),
        "zeta": number_key("damping ratio ζ, [0, 1)", 0.11, low=0.0, high=1.0),
        "gain": number_key("gain K = λφ*L²/h", 1.0),
        "length_ratio": number_key("L/l in the channel coordinate", 0.0, low=0.0),
        "rotary_inertia": number_key(
            "r² = I/(AL²) of the real beam (Timoshenko; with shear_flexibility)",
            low=0.0,
            high=1.0,
        ),
        "shear_flexibility": number_key(
            "s² = EI/(kGAL²) of the real beam (Timoshenko; with rotary_inertia)",
            low=0.0,
            high=1.0,
        ),
    },
    "layout": LAYOUTS.keys(),
    "inlet": INLETS.keys(),
    "output": {
        "time_response": Key("bool", "compute D(X, T)", True),
        "frf": Key("bool", "compute D(X, ν)/P̄", True),
        "pressure": Key("bool", "compute P(X, T)", False),
        "snapshots": Key("bool", "compute D over the whole beam at snapshot_times", False),
        "X": Key("numbers", "output points X = x/L", [1.0], low=0.0, high=1.0),
        "t_end": positive_key("end of the T grid (beam time Ωt)"),
        "t_end_s": positive_key("end of the time grid in s (needs [actuator])"),
        "n_times": Key("integer", "points of the T grid", 501, low=2, high=1_000_000),
        "times": Key("numbers", "explicit T grid (instead of t_end, n_times)", low=0.0),
        "nu_min": positive_key("lowest ν of the FRF", 0.1),
        "nu_max": positive_key("highest ν of the FRF", 200.0),
        "n_nu": Key("integer", "points of the ν grid", 400, low=1, high=1_000_000),
        "nu_log": Key("bool", "log-spaced ν grid", True),
        "frequencies": Key("numbers", "explicit ν grid (instead of nu_min..n_nu)", low=0.0),
        "snapshot_times": Key("numbers", "T of the spatial snapshots", None, low=0.0),
        "n_snapshot_points": Key("integer", "X points of a snapshot", 41, low=2, high=100_000),
        "plots": Key("bool", "write PNG figures", True),
        "linearity": Key(
            "choice",
            "limits of linear theory (|d|/L > 0.1, tip slope > 0.2 rad, channel strain > 0.25;"
            " physical scenes): warn on stderr, fail (exit 2) or skip",
            "warn",
            choices=("warn", "error", "off"),
        ),
        "dpi": Key("integer", "PNG resolution", 150, low=30, high=1200),
    },
    "solver": {
        "method": Key("choice", "time-response method", "auto", choices=SOLVER_METHODS),
        "n_modes": Key("auto_int", "beam modes N", "auto", low=1, high=5000),
        "n_pressure_modes": Key("auto_int", "pressure modes M", "auto", low=1, high=100_000),
        "accuracy": Key(
            "number", "relative accuracy target", 1e-3, low=0.0, low_open=True, high=0.5
        ),
        "beam": Key(
            "choice",
            "beam theory: 'auto' (Timoshenko when the estimated Euler–Bernoulli error exceeds"
            " accuracy; fd stays Euler–Bernoulli), or force one",
            "auto",
            choices=BEAM_CHOICES,
        ),
        "max_step": positive_key("lti/ode: largest internal step in T (default: from the inlet)"),
        "frf_pressure": Key("choice", "FRF pressure model", "modal", choices=("modal", "exact")),
        "error_estimate": Key(
            "bool",
            "rerun with N/2, M/2 (and exact pressure) to estimate the truncation error",
            True,
        ),
    },
    **STUDY_TABLES,
}

#: Tables that only some commands read; their defaults are filled in only when present.
OPTIONAL_TABLES = ("design", "fit", "front", "fabrication")
#: Arrays of tables (``[[network]]``): a list of entries, each checked against its keys.
ARRAY_TABLES = ("network",)

# Keys of which at most one may be given (per table).
_EXCLUSIVE: dict[str, list[tuple[str, ...]]] = {
    "fluid": [("name", "viscosity")],
    "layout": LAYOUTS.exclusive_groups(),
    "inlet": INLETS.exclusive_groups(),
    "output": [
        ("t_end", "t_end_s", "times"),
        ("frequencies", "nu_min"),
        ("frequencies", "nu_max"),
        ("frequencies", "n_nu"),
    ],
}
# Keys that need the physical [actuator] (SI conversions).
_NEEDS_ACTUATOR = {
    "layout": LAYOUTS.actuator_keys(),
    "inlet": INLETS.actuator_keys(),
    "output": ("t_end_s",),
}
#: The tables whose keys depend on their ``kind`` (:mod:`efn_jax._app._kinds`).
KIND_FAMILIES = (LAYOUTS, INLETS)


# --------------------------------------------------------------------------------------------
# validation


def validate(data: dict, source: str, base: Path) -> dict:
    """Check raw tables against :data:`SCHEMA`; return them with defaults filled in.

    Args:
        data: the parsed TOML tables.
        source: the scene's label in messages (its file name).
        base: the folder that relative paths in the scene are resolved against.

    Raises:
        SceneError: with one line per problem.

    Example:
        >>> tables = validate({"model": {"tau": 0.1}}, "s.toml", Path("."))
        >>> tables["inlet"], tables["layout"]
        ({'amplitude': 1.0, 'kind': 'step'}, {'kind': 'uniform'})
        >>> validate({"model": {"tau": -1}}, "s.toml", Path("."))
        Traceback (most recent call last):
        ...
        efn_jax._app._keys.SceneError: s.toml: [model] tau: must be > 0, got -1
    """
    problems: list[str] = []

    def err(where, message):
        problems.append(f"{source}: {where}: {message}")

    out, keys_given = _checked_tables(data, err)
    for table, groups in _EXCLUSIVE.items():
        given = out.get(table, {})
        for group in groups:
            present = [k for k in group if k in given]
            if len(present) > 1:
                err(f"[{table}] {present[1]}", f"give only one of {', '.join(present)}")
    physical = _check_model(out, keys_given, err)
    _check_kinds(out, keys_given, base, physical, err)
    _check_output_and_fit(out, base, err)
    for table in ARRAY_TABLES:
        if table in data:
            out[table] = _validate_array(table, data[table], physical, source, base, problems)
    if problems:
        raise SceneError(problems)
    _fill_defaults(out)
    if "model" not in out:
        out["actuator"].setdefault("preset", "gamus2018")
        if "name" not in out["fluid"] and "viscosity" not in out["fluid"]:
            out["fluid"]["name"] = "water"
    return out


def _checked_tables(data: dict, err) -> tuple[dict[str, Any], dict[str, set]]:
    """Every table's keys checked against their specs (unknown tables and keys reported).

    Returns:
        ``(out, keys_given)``: the checked values per table, and the keys given per table (a
        mistyped key counts as the key it was probably meant to be).
    """
    out: dict[str, Any] = {}
    keys_given: dict[str, set] = {}
    for table, content in data.items():
        if table not in SCHEMA:
            hint = suggest(table, SCHEMA, form="[{}]")
            err(f"[{table}]", f"unknown table{hint}; valid tables: {', '.join(SCHEMA)}")
            continue
        if table in ARRAY_TABLES:
            continue  # checked below, once [model]/[actuator] is known
        if not isinstance(content, dict):
            err(f"[{table}]", f"expected a table, got {show(content)}")
            continue
        specs = SCHEMA[table]
        checked = {}
        keys_given[table] = set(content)
        for key, value in content.items():
            if key not in specs:
                hint = suggest(key, specs)
                err(f"[{table}] {key}", f"unknown key{hint}")
                keys_given[table] |= set(re.findall(r"'([^']+)'", hint))  # the intended key
                continue
            try:
                checked[key] = specs[key].check(value)
            except InvalidValue as e:
                err(f"[{table}] {key}", str(e))
        out[table] = checked
    return out, keys_given


def _check_model(out: dict, keys_given: dict, err) -> bool:
    """``[model]`` or ``[actuator]``/``[fluid]``, the beam's r² and s², and the keys that need a
    physical actuator. Returns whether the scene is physical."""
    if "model" in out and ("actuator" in out or "fluid" in out):
        other = "actuator" if "actuator" in out else "fluid"
        err("[model]", f"give either [model] (nondimensional) or [actuator]/[fluid], not [{other}]")
    if "model" in out and "tau" not in keys_given.get("model", ()):
        err("[model] tau", "missing (τ has no default)")
    beam_keys = [k for k in ("rotary_inertia", "shear_flexibility") if k in out.get("model", {})]
    if len(beam_keys) == 1:
        other = "shear_flexibility" if beam_keys[0] == "rotary_inertia" else "rotary_inertia"
        err(f"[model] {other}", f"missing (needed with {beam_keys[0]}: the beam's r² and s²)")
    solver_in = out.get("solver", {})
    if "model" in out and solver_in.get("beam") == "timoshenko" and len(beam_keys) != 2:
        err(
            "[solver] beam",
            "'timoshenko' on a [model] scene needs [model] rotary_inertia and shear_flexibility",
        )
    if solver_in.get("beam") == "timoshenko" and solver_in.get("method") == "fd":
        err("[solver] beam", "'timoshenko' cannot be used with method 'fd' (Euler–Bernoulli only)")
    physical = "model" not in out
    if not physical:
        for table, keys in _NEEDS_ACTUATOR.items():
            for key in keys:
                if key in out.get(table, {}):
                    err(f"[{table}] {key}", "needs a physical [actuator] (this scene uses [model])")
    return physical


def _check_kinds(out: dict, keys_given: dict, base: Path, physical: bool, err) -> None:
    """The keys of ``[layout]`` and ``[inlet]`` against their kind's registration: keys of
    another kind, missing keys, the kind's own checks; the kind's defaults filled in."""
    for family in KIND_FAMILIES:
        given = out.get(family.table, {})
        kind = given.get("kind", family.default)
        allowed = family.allowed(kind)
        for key in given:
            if key not in allowed:
                owners = family.owners(key)
                used = f" (used by kind {quoted(owners)})" if owners else ""
                err(f"[{family.table}] {key}", f"not used by kind {kind!r}{used}")
    for family in KIND_FAMILIES:
        kind = family[out.get(family.table, {}).get("kind", family.default)]
        # A kind that fills in a default makes the table (a scene always has an inlet).
        spec = out.setdefault(family.table, {}) if kind.defaults else out.get(family.table, {})
        given = keys_given.get(family.table, set())
        for group in kind.required:  # a key given with a bad value: one line, not two
            if not set(group) & given:
                err(f"[{family.table}] {group[0]}", f"missing (needed by kind {kind.name!r})")
        if kind.check is not None:
            for key, message in kind.check(spec, given, base, physical):
                err(f"[{family.table}] {key}", message)
        groups = family.exclusive_groups()
        for key, value in kind.defaults.items():
            alternatives = {key}.union(*(g for g in groups if key in g))
            if not alternatives & set(spec):
                spec.setdefault(key, value)


def _check_output_and_fit(out: dict, base: Path, err) -> None:
    """``[output]``'s grids and snapshots; ``[fit]``'s data path and initial values."""
    output = out.get("output", {})
    if output.get("snapshots") and "snapshot_times" not in output:
        err("[output] snapshot_times", "missing (needed when snapshots = true)")
    if "times" in output and any(np.diff(output["times"]) < 0):
        err("[output] times", "must be non-decreasing")
    if output.get("nu_min", 0.1) >= output.get("nu_max", 200.0):
        err("[output] nu_max", f"must exceed nu_min = {output.get('nu_min', 0.1)!r}")

    fit = out.get("fit", {})
    if "data" in fit and not Path(fit["data"]).is_absolute():
        fit["data"] = str(base / fit["data"])
    if "initial" in fit:
        params = fit.get("params", SCHEMA["fit"]["params"].default)
        for k in fit["initial"]:
            if k not in params:
                err(f"[fit] initial.{k}", f"{k!r} is not fitted (params = {params})")


def _fill_defaults(out: dict) -> None:
    """The defaults of every table a scene has (``[model]`` and the optional tables only when
    present; ``[inlet]`` and ``[layout]`` only the keys of their kind)."""
    families = {family.table: family for family in KIND_FAMILIES}
    for table, specs in SCHEMA.items():
        if table in ARRAY_TABLES:
            continue
        if table in ("model", *OPTIONAL_TABLES) and table not in out:
            continue
        section = out.setdefault(table, {})
        family = families.get(table)
        allowed = None
        if family is not None:
            allowed = family.allowed(section.get("kind", family.default))
        for key, spec in specs.items():
            if key in section or spec.default is None:
                continue
            if allowed is not None and key not in allowed:
                continue
            section[key] = copy.deepcopy(spec.default)


def _validate_array(table, content, physical, source, base, problems) -> list[dict]:
    """Check an array of tables (``[[network]]``): each entry's keys, and its ``inlet`` and
    ``layout`` sub-tables against ``[inlet]`` and ``[layout]``; defaults filled in.

    Problems are appended to ``problems`` as ``source: [[network]] 2: [inlet] kind: …``.
    """
    where = f"[[{table}]]"
    if not (isinstance(content, list) and content and all(isinstance(c, dict) for c in content)):
        problems.append(
            f"{source}: {where}: expected an array of tables ([[{table}]] entries), got "
            f"{show(content)}"
        )
        return []
    specs = SCHEMA[table]
    entries = []
    for number, entry in enumerate(content, start=1):
        label = f"{where} {number}"
        checked: dict[str, Any] = {}
        for key, value in entry.items():
            if key not in specs:
                problems.append(f"{source}: {label} {key}: unknown key{suggest(key, specs)}")
                continue
            try:
                checked[key] = specs[key].check(value)
            except InvalidValue as e:
                problems.append(f"{source}: {label} {key}: {e}")
        for key in ("inlet", "layout"):
            if key not in checked and key == "layout":
                continue
            stub: dict[str, Any] = {} if physical else {"model": {"tau": 1.0}}
            stub[key] = checked.get(key, {})
            try:
                checked[key] = validate(stub, source, base)[key]
            except SceneError as error:
                for line in error.problems:
                    problems.append(
                        line.replace(f"{source}: [{key}]", f"{source}: {label}: [{key}]")
                    )
        if "mode" not in checked and "mode" not in entry:
            problems.append(f"{source}: {label} mode: missing (the mode this network drives)")
        for key, spec in specs.items():
            if key not in checked and spec.default is not None:
                checked[key] = copy.deepcopy(spec.default)
        entries.append(checked)
    return entries
