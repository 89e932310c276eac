"""Scene files: a small TOML document saying what to compute (schema: ``docs/scenes.md``).

A scene is read in three steps, each reporting problems as one line per problem that names
the file and the key path (``scene.toml: [inlet] kind: unknown value 'stpe' (did you mean
'step'?)``), raised together as one :class:`SceneError`:

1. :func:`read_scene` parses the TOML and applies ``--set`` overrides (:func:`parse_override`);
2. :func:`validate` checks every table against :data:`SCHEMA` (unknown tables and keys with the
   nearest valid name, types, ranges, mutually exclusive keys, missing files) and fills in the
   defaults;
3. :func:`build` turns the validated tables into library objects — the :class:`Model`, the
   inlet, the output grids and the solver choice — in a :class:`Plan`, which :func:`execute`
   runs.

The table list is :data:`SCHEMA`; a later table (``[design]``, ``[fit]``) is one more entry.
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import math
import os
import tempfile
import time
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "SCHEMA",
    "Plan",
    "SceneError",
    "build",
    "default_scene_text",
    "execute",
    "load_scene",
    "parse_override",
    "read_scene",
    "validate",
    "write_atomic",
]


class SceneError(ValueError):
    """A problem with a scene file (bad TOML, unknown key, wrong type or value, missing file).

    ``problems`` lists one line per problem; ``str(error)`` joins them with newlines.
    """

    def __init__(self, problems):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class _Invalid(Exception):
    """Raised by a key spec; the loader adds the file and key path."""


# --------------------------------------------------------------------------------------------
# key specifications


@dataclasses.dataclass(frozen=True)
class _Spec:
    """One key: its type, allowed values, default and a one-line description (for the docs)."""

    type: (
        str  # "number" | "integer" | "bool" | "string" | "numbers" | "choice" | "path" | "auto_int"
    )
    doc: str = ""
    default: Any = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple = ()

    def check(self, value):
        t = self.type
        if t == "bool":
            if not isinstance(value, bool):
                raise _Invalid(f"expected true or false, got {_show(value)}")
            return value
        if t in ("string", "path"):
            if not isinstance(value, str):
                raise _Invalid(f"expected a string, got {_show(value)}")
            return value
        if t == "choice":
            if not isinstance(value, str):
                raise _Invalid(f"expected one of {_quoted(self.choices)}, got {_show(value)}")
            if value not in self.choices:
                close = difflib.get_close_matches(value, self.choices, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise _Invalid(
                    f"unknown value {value!r}{hint}; expected one of {_quoted(self.choices)}"
                )
            return value
        if t == "auto_int":
            if value == "auto":
                return value
            return self._number(value, integer=True)
        if t == "numbers":
            if isinstance(value, list):
                if not value:
                    raise _Invalid("expected a non-empty list of numbers, got []")
                return [self._number(v, index=i) for i, v in enumerate(value)]
            return [self._number(value)]
        return self._number(value, integer=(t == "integer"))

    def _number(self, value, integer=False, index=None):
        where = f"entry {index}: " if index is not None else ""
        if isinstance(value, bool) or not isinstance(value, int | float):
            kind = "an integer" if integer else "a number"
            raise _Invalid(f"{where}expected {kind}, got {_show(value)}")
        if integer and not isinstance(value, int):
            raise _Invalid(f"{where}expected an integer, got {_show(value)}")
        if not math.isfinite(value):
            raise _Invalid(f"{where}must be finite, got {value!r}")
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            op = ">" if self.low_open else ">="
            raise _Invalid(f"{where}must be {op} {_fmt(self.low)}, got {value!r}")
        if self.high is not None and value > self.high:
            raise _Invalid(f"{where}must be <= {_fmt(self.high)}, got {value!r}")
        return value


def _show(value):
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "a list"
    return repr(value)


def _fmt(x):
    return repr(int(x)) if float(x).is_integer() else repr(x)


def _quoted(choices):
    return ", ".join(repr(c) for c in choices)


def _positive(doc, default=None):
    return _Spec("number", doc, default, low=0.0, low_open=True)


def _number(doc, default=None, **kw):
    return _Spec("number", doc, default, **kw)


INLET_KINDS = ("step", "smoothed_step", "release", "sine", "bump", "samples")
LAYOUT_KINDS = ("uniform", "segments", "mode_isolating", "chebyshev", "sampled")
SOLVER_METHODS = ("auto", "closed", "lti", "ode", "pde", "fd")
FLUID_NAMES = ("air", "water", "glycerol", "air_paper", "water_paper", "glycerol_paper")

#: The scene schema: table → key → spec. Unknown tables and keys are errors.
SCHEMA: dict[str, dict[str, _Spec]] = {
    "scene": {
        "name": _Spec("string", "a label for the scene (default: the file stem)"),
        "description": _Spec("string", "free text, copied into summary.json"),
    },
    "actuator": {
        "preset": _Spec("choice", "the base actuator", "gamus2018", choices=("gamus2018",)),
        "E": _positive("Young's modulus, Pa"),
        "rho": _positive("density, kg/m³"),
        "h": _positive("beam height, m"),
        "w": _positive("beam width, m"),
        "L": _positive("beam length, m"),
        "l": _positive("total channel length, m (> L)"),
        "h_f": _positive("channel height, m (< h)"),
        "A_P": _positive("channel area compliance (dimensionless)"),
        "lam": _positive("slope change per segment per unit p/E (dimensionless)"),
        "phi": _positive("uniform channel density, segments per metre"),
        "zeta": _number("damping ratio, [0, 1)", low=0.0, high=1.0),
        "channel_aspect": _positive("channel width/height"),
    },
    "fluid": {
        "name": _Spec("choice", "a preset fluid", choices=FLUID_NAMES),
        "viscosity": _positive("dynamic viscosity, Pa·s (instead of name)"),
        "tau_source": _Spec(
            "choice",
            "'table': τ from Table I; 'paper': τ quoted in §IV-A",
            "table",
            choices=("table", "paper"),
        ),
    },
    "model": {
        "tau": _positive("τ = Ω t_f* (fluid time over beam time)"),
        "zeta": _number("damping ratio ζ, [0, 1)", 0.11, low=0.0, high=1.0),
        "gain": _number("gain K = λφ*L²/h", 1.0),
        "length_ratio": _number("L/l in the channel coordinate", 0.0, low=0.0),
    },
    "layout": {
        "kind": _Spec("choice", "the family of Φ(X)", "uniform", choices=LAYOUT_KINDS),
        "value": _number("uniform: Φ̄ (default: the actuator's Φ̄, or 1)"),
        "values": _Spec("numbers", "segments / sampled: Φ on each segment / at each X"),
        "edges": _Spec("numbers", "segments: S + 1 edges from 0 to 1 (default: equal)"),
        "mode": _Spec("integer", "mode_isolating: k in Φ = s Ψ_k''", low=1, high=2000),
        "scale": _number("mode_isolating: s (default 1/α_k², max |Φ| = 2)"),
        "coefficients": _Spec("numbers", "chebyshev: c_j in Σ c_j T_j(2X − 1)"),
        "X": _Spec("numbers", "sampled: positions in [0, 1]", low=0.0, high=1.0),
    },
    "inlet": {
        "kind": _Spec("choice", "the waveform P_in(T)", "step", choices=INLET_KINDS),
        "amplitude": _number("P̄ = p/E (nondimensional)"),
        "pressure_pa": _number("P̄ as a gauge pressure in Pa (needs [actuator])"),
        "delta": _positive("smoothed_step: rise time δ (units of 1/Ω)"),
        "delta_s": _positive("smoothed_step: rise time in s (needs [actuator])"),
        "frequency": _number("sine: ν = ω/Ω", low=0.0),
        "frequency_hz": _number("sine: frequency in Hz (needs [actuator])", low=0.0),
        "phase": _number("sine: phase θ in radians", 0.0),
        "width": _positive("bump: duration w (units of 1/Ω)"),
        "width_s": _positive("bump: duration in s (needs [actuator])"),
        "file": _Spec("path", "samples: CSV file (relative to the scene file)"),
        "times": _Spec("numbers", "samples: sample times (inline, instead of file)", low=0.0),
        "values": _Spec("numbers", "samples: sample values (inline, instead of file)"),
        "time_unit": _Spec("choice", "samples: unit of the time column", "T", choices=("T", "s")),
        "value_unit": _Spec(
            "choice", "samples: unit of the value column", "P", choices=("P", "Pa")
        ),
    },
    "output": {
        "time_response": _Spec("bool", "compute D(X, T)", True),
        "frf": _Spec("bool", "compute D(X, ν)/P̄", True),
        "pressure": _Spec("bool", "compute P(X, T)", False),
        "snapshots": _Spec("bool", "compute D over the whole beam at snapshot_times", False),
        "X": _Spec("numbers", "output points X = x/L", [1.0], low=0.0, high=1.0),
        "t_end": _positive("end of the T grid (beam time Ωt)"),
        "t_end_s": _positive("end of the time grid in s (needs [actuator])"),
        "n_times": _Spec("integer", "points of the T grid", 501, low=2, high=1_000_000),
        "times": _Spec("numbers", "explicit T grid (instead of t_end, n_times)", low=0.0),
        "nu_min": _positive("lowest ν of the FRF", 0.1),
        "nu_max": _positive("highest ν of the FRF", 200.0),
        "n_nu": _Spec("integer", "points of the ν grid", 400, low=1, high=1_000_000),
        "nu_log": _Spec("bool", "log-spaced ν grid", True),
        "frequencies": _Spec("numbers", "explicit ν grid (instead of nu_min..n_nu)", low=0.0),
        "snapshot_times": _Spec("numbers", "T of the spatial snapshots", None, low=0.0),
        "n_snapshot_points": _Spec("integer", "X points of a snapshot", 41, low=2, high=100_000),
        "plots": _Spec("bool", "write PNG figures", True),
        "dpi": _Spec("integer", "PNG resolution", 150, low=30, high=1200),
    },
    "solver": {
        "method": _Spec("choice", "time-response method", "auto", choices=SOLVER_METHODS),
        "n_modes": _Spec("auto_int", "beam modes N", "auto", low=1, high=5000),
        "n_pressure_modes": _Spec("auto_int", "pressure modes M", "auto", low=1, high=100_000),
        "accuracy": _Spec(
            "number", "relative accuracy target", 1e-3, low=0.0, low_open=True, high=0.5
        ),
        "max_step": _positive("lti/ode: largest internal step in T (default: from the inlet)"),
        "frf_pressure": _Spec("choice", "FRF pressure model", "modal", choices=("modal", "exact")),
        "error_estimate": _Spec(
            "bool",
            "rerun with N/2, M/2 (and exact pressure) to estimate the truncation error",
            True,
        ),
    },
}

# Keys of which at most one may be given (per table).
_EXCLUSIVE = {
    "fluid": [("name", "viscosity")],
    "inlet": [
        ("amplitude", "pressure_pa"),
        ("delta", "delta_s"),
        ("frequency", "frequency_hz"),
        ("width", "width_s"),
        ("file", "times"),
    ],
    "output": [
        ("t_end", "t_end_s", "times"),
        ("frequencies", "nu_min"),
        ("frequencies", "nu_max"),
        ("frequencies", "n_nu"),
    ],
}
# Keys that need the physical [actuator] (SI conversions).
_NEEDS_ACTUATOR = {
    "inlet": ("pressure_pa", "delta_s", "frequency_hz", "width_s"),
    "output": ("t_end_s",),
}
# Keys that only make sense for one kind.
_KIND_KEYS = {
    "layout": {
        "uniform": ("value",),
        "segments": ("values", "edges"),
        "mode_isolating": ("mode", "scale"),
        "chebyshev": ("coefficients",),
        "sampled": ("X", "values"),
    },
    "inlet": {
        "step": (),
        "release": (),
        "smoothed_step": ("delta", "delta_s"),
        "sine": ("frequency", "frequency_hz", "phase"),
        "bump": ("width", "width_s"),
        "samples": ("file", "times", "values", "time_unit", "value_unit"),
    },
}
_INLET_COMMON = ("kind", "amplitude", "pressure_pa")


# --------------------------------------------------------------------------------------------
# reading


def default_scene_text() -> str:
    """The text of the embedded default scene (``efn_jax/scenes/default.toml``)."""
    return resources.files("efn_jax").joinpath("scenes/default.toml").read_text("utf-8")


def packaged_scene_text(name: str) -> str:
    """The text of a scene packaged in ``efn_jax/scenes`` (``name`` without ``.toml``)."""
    return resources.files("efn_jax").joinpath(f"scenes/{name}.toml").read_text("utf-8")


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"fluid.name=air"`` → ``(["fluid", "name"], "air")``; values are TOML literals.

    A value that is not a TOML literal is taken as a string (``fluid.name=air`` needs no
    quotes); ``output.X=[0.5, 1.0]`` gives a list.

    Raises:
        SceneError: without ``=`` or with an empty key.
    """
    if "=" not in text:
        raise SceneError(f"--set {text!r}: expected KEY=VALUE (e.g. fluid.name=air)")
    key, raw = text.split("=", 1)
    parts = [p.strip() for p in key.strip().split(".")]
    if not parts or any(not p for p in parts):
        raise SceneError(f"--set {text!r}: bad key {key!r} (dotted, e.g. output.t_end)")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return parts, value


def read_scene(path=None, overrides=(), *, text=None, name=None):
    """Parse a scene and apply overrides.

    Args:
        path: the scene file; ``None`` (and no ``text``) reads the embedded default scene.
        overrides: ``"key=value"`` strings (see :func:`parse_override`), applied in order.
        text: TOML text instead of a file (``name`` labels it in messages).

    Returns:
        ``(data, source, base_dir)``: the raw tables, the label used in messages, and the
        folder that relative paths in the scene are resolved against.
    """
    if text is None and path is None:
        text, name = default_scene_text(), name or "default.toml"
    if text is None:
        path = Path(path)
        source = str(path)
        try:
            text = path.read_text("utf-8")
        except FileNotFoundError:
            raise SceneError(f"{source}: scene file not found") from None
        except OSError as err:
            raise SceneError(f"{source}: cannot read scene file ({err.strerror})") from None
        base = path.resolve().parent
    else:
        source = name or "<scene>"
        base = Path.cwd()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{source}: invalid TOML: {err}") from None
    for item in overrides:
        keys, value = parse_override(item)
        node = data
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise SceneError(f"{source}: --set {item}: {k!r} is not a table")
        node[keys[-1]] = value
    return data, source, base


# --------------------------------------------------------------------------------------------
# validation


def validate(data: dict, source: str, base: Path) -> dict:
    """Check raw tables against :data:`SCHEMA`; return them with defaults filled in.

    Raises:
        SceneError: with one line per problem.
    """
    problems = []

    def err(where, message):
        problems.append(f"{source}: {where}: {message}")

    out = {}
    for table, content in data.items():
        if table not in SCHEMA:
            close = difflib.get_close_matches(table, list(SCHEMA), n=1)
            hint = f" (did you mean [{close[0]}]?)" if close else ""
            err(f"[{table}]", f"unknown table{hint}; valid tables: {', '.join(SCHEMA)}")
            continue
        if not isinstance(content, dict):
            err(f"[{table}]", f"expected a table, got {_show(content)}")
            continue
        specs = SCHEMA[table]
        checked = {}
        for key, value in content.items():
            if key not in specs:
                close = difflib.get_close_matches(key, list(specs), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                err(f"[{table}] {key}", f"unknown key{hint}")
                continue
            try:
                checked[key] = specs[key].check(value)
            except _Invalid as e:
                err(f"[{table}] {key}", str(e))
        out[table] = checked

    for table, groups in _EXCLUSIVE.items():
        given = out.get(table, {})
        for group in groups:
            present = [k for k in group if k in given]
            if len(present) > 1:
                err(f"[{table}] {present[1]}", f"give only one of {', '.join(present)}")

    if "model" in out and ("actuator" in out or "fluid" in out):
        other = "actuator" if "actuator" in out else "fluid"
        err("[model]", f"give either [model] (nondimensional) or [actuator]/[fluid], not [{other}]")
    if "model" in out and "tau" not in out["model"]:
        err("[model] tau", "missing (τ has no default)")
    physical = "model" not in out
    if not physical:
        for table, keys in _NEEDS_ACTUATOR.items():
            for key in keys:
                if key in out.get(table, {}):
                    err(f"[{table}] {key}", "needs a physical [actuator] (this scene uses [model])")

    for table, kinds in _KIND_KEYS.items():
        given = out.get(table, {})
        kind = given.get("kind", SCHEMA[table]["kind"].default)
        if kind not in kinds:
            continue
        allowed = set(kinds[kind]) | (
            {"kind"} | (set(_INLET_COMMON) if table == "inlet" else set())
        )
        for key in given:
            if key not in allowed:
                owners = [k for k, ks in kinds.items() if key in ks]
                used = f" (used by kind {_quoted(owners)})" if owners else ""
                err(f"[{table}] {key}", f"not used by kind {kind!r}{used}")

    layout = out.get("layout", {})
    lkind = layout.get("kind", "uniform")
    required = {
        "segments": ("values",),
        "mode_isolating": ("mode",),
        "chebyshev": ("coefficients",),
        "sampled": ("X", "values"),
    }
    for key in required.get(lkind, ()):
        if key not in layout:
            err(f"[layout] {key}", f"missing (needed by kind {lkind!r})")

    inlet = out.setdefault("inlet", {})
    ikind = inlet.get("kind", "step")
    if ikind == "sine" and not ({"frequency", "frequency_hz"} & set(inlet)):
        err("[inlet] frequency", "missing (needed by kind 'sine')")
    if ikind == "samples":
        if "file" in inlet:
            file = (
                (base / inlet["file"])
                if not Path(inlet["file"]).is_absolute()
                else Path(inlet["file"])
            )
            if not file.is_file():
                err("[inlet] file", f"file not found: {inlet['file']!r} (looked at {file})")
            else:
                inlet["file"] = str(file)
        elif "times" in inlet or "values" in inlet:
            if "times" not in inlet or "values" not in inlet:
                err("[inlet] times", "give both times and values (or a file)")
            elif len(inlet["times"]) != len(inlet["values"]):
                err(
                    "[inlet] values",
                    f"has {len(inlet['values'])} entries but times has {len(inlet['times'])}",
                )
        else:
            err("[inlet] file", "missing (kind 'samples' needs a file, or times and values)")
        if physical is False and (inlet.get("time_unit") == "s" or inlet.get("value_unit") == "Pa"):
            err("[inlet] time_unit", "SI units need a physical [actuator]")
    if "amplitude" not in inlet and "pressure_pa" not in inlet and ikind != "samples":
        inlet.setdefault("amplitude", 1.0)

    output = out.get("output", {})
    if output.get("snapshots") and "snapshot_times" not in output:
        err("[output] snapshot_times", "missing (needed when snapshots = true)")
    if "times" in output and any(np.diff(output["times"]) < 0):
        err("[output] times", "must be non-decreasing")
    if output.get("nu_min", 0.1) >= output.get("nu_max", 200.0):
        err("[output] nu_max", f"must exceed nu_min = {output.get('nu_min', 0.1)!r}")

    if problems:
        raise SceneError(problems)

    # defaults
    for table, specs in SCHEMA.items():
        if table in ("model",) and "model" not in out:
            continue
        section = out.setdefault(table, {})
        for key, spec in specs.items():
            if key not in section and spec.default is not None:
                if (
                    table == "inlet"
                    and key not in _INLET_COMMON
                    and key not in _KIND_KEYS["inlet"].get(ikind, ())
                ):
                    continue
                if table == "layout" and key != "kind":
                    continue
                section[key] = spec.default
    if "model" not in out:
        out["actuator"].setdefault("preset", "gamus2018")
        if "name" not in out["fluid"] and "viscosity" not in out["fluid"]:
            out["fluid"]["name"] = "water"
    return out


# --------------------------------------------------------------------------------------------
# building


@dataclasses.dataclass
class Plan:
    """What a validated scene computes: the library objects and grids.

    Attributes:
        source: the scene's label in messages (its file name).
        name: the scene name (``[scene] name`` or the file stem).
        tables: the validated tables (defaults filled in).
        actuator: the :class:`efn_jax.Actuator`, or ``None`` for a ``[model]`` scene.
        fluid: the :class:`efn_jax.Fluid`, or ``None``.
        model: the :class:`efn_jax.Model` with the chosen mode counts.
        inlet: the inlet.
        X: output points ``(P,)``.
        T: time grid or ``None``; nu: frequency grid or ``None``.
        method: the time-response method; n_modes, n_pressure_modes: N and M.
        nu_content: the highest frequency the scene contains (for the regime).
        options: extra options for the time-response method.
        choices: why N, M and the method were chosen (for ``info`` and summary.json).
    """

    source: str
    name: str
    tables: dict
    actuator: Any
    fluid: Any
    model: Any
    inlet: Any
    X: np.ndarray
    T: np.ndarray | None
    nu: np.ndarray | None
    snapshot_times: np.ndarray | None
    method: str
    n_modes: int
    n_pressure_modes: int
    nu_content: float
    options: dict
    choices: dict

    @property
    def tau(self) -> float:
        return float(self.model.tau)

    def regime(self) -> str:
        """``inviscid`` (τ·ν_max < 0.1), ``quasi-static`` (τ·α₁² > 10) or ``coupled``."""
        alpha1_sq = 1.8751040687119611**2
        if self.tau * self.nu_content < 0.1:
            return "inviscid"
        if self.tau * alpha1_sq > 10.0:
            return "quasi-static"
        return "coupled"

    def derived(self) -> dict:
        """Derived groups: τ, ζ, K and, for a physical scene, Ω and natural frequencies."""
        from ._modes import cantilever_eigenvalues

        out = {
            "tau": self.tau,
            "zeta": float(self.model.zeta),
            "gain": float(self.model.gain),
            "length_ratio": float(self.model.length_ratio),
            "nu_content": self.nu_content,
            "tau_times_nu_max": self.tau * self.nu_content,
            "tau_times_alpha1_sq": self.tau * float(cantilever_eigenvalues(1)[0]) ** 2,
            "regime": self.regime(),
        }
        if self.actuator is not None:
            summary = self.actuator.summary(self.fluid)
            out.update(
                omega_rad_per_s=summary["omega_rad_per_s"],
                f1_hz=summary["f1_hz"],
                f2_hz=summary["f2_hz"],
                tau_table=summary["tau"],
                tau_paper=summary.get("tau_paper"),
                tau_source=self.tables["fluid"]["tau_source"],
                viscosity_pa_s=summary["viscosity_pa_s"],
                phi_bar=summary["phi_bar"],
                static_tip_per_unit_P=float(self.model.static_deflection(1.0)),
            )
        return out


def _prefix(source, where, error):
    message = str(error).splitlines()[0] if str(error) else type(error).__name__
    return SceneError(f"{source}: {where}: {message}")


def _alpha_sq(n):
    from ._modes import cantilever_eigenvalues

    return np.asarray(cantilever_eigenvalues(n), float) ** 2


def _read_samples(source, path, columns=2):
    """Two numeric columns of a CSV file; header and comment lines (#) are skipped."""
    rows = []
    with open(path, newline="", encoding="utf-8") as handle:
        for lineno, row in enumerate(csv.reader(handle), 1):
            if not row or row[0].lstrip().startswith("#"):
                continue
            try:
                values = [float(c) for c in row[:columns]]
            except ValueError:
                if rows:
                    raise SceneError(
                        f"{source}: [inlet] file: {path}: line {lineno}: not a number"
                    ) from None
                continue  # a header line
            if len(values) < columns:
                raise SceneError(
                    f"{source}: [inlet] file: {path}: line {lineno}: expected {columns} columns"
                )
            rows.append(values)
    if len(rows) < 2:
        raise SceneError(f"{source}: [inlet] file: {path}: needs at least 2 samples")
    array = np.asarray(rows)
    return array[:, 0], array[:, 1]


def build(tables: dict, source: str = "<scene>", name: str | None = None) -> Plan:
    """Library objects and grids for validated tables (see :func:`validate`).

    Raises:
        SceneError: a value the library rejects, prefixed with the file and table.
    """
    import efn_jax as ej

    actuator = fluid = None
    omega = None
    if "model" not in tables:
        spec = {k: v for k, v in tables["actuator"].items() if k != "preset"}
        try:
            actuator = ej.Actuator.gamus2018(**spec)
        except (ValueError, TypeError) as e:
            raise _prefix(source, "[actuator]", e) from None
        f = tables["fluid"]
        try:
            fluid = ej.fluid(f["name"] if "name" in f else f["viscosity"])
        except (ValueError, TypeError) as e:
            raise _prefix(source, "[fluid]", e) from None
        omega = float(actuator.omega)
        E = float(actuator.E)

    # inlet
    spec = tables["inlet"]
    kind = spec["kind"]

    def nd_time(key):
        if key in spec:
            return spec[key]
        if key + "_s" in spec:
            return spec[key + "_s"] * omega
        return None

    amplitude = spec.get("amplitude")
    if "pressure_pa" in spec:
        amplitude = spec["pressure_pa"] / E
    try:
        if kind == "step":
            inlet = ej.Step(amplitude)
        elif kind == "release":
            inlet = ej.Release(amplitude)
        elif kind == "smoothed_step":
            delta = nd_time("delta")
            inlet = ej.SmoothedStep(amplitude, 0.1 if delta is None else delta)
        elif kind == "sine":
            nu = (
                spec["frequency"]
                if "frequency" in spec
                else (2 * math.pi * spec["frequency_hz"] / omega)
            )
            inlet = ej.Sine(amplitude, nu, spec.get("phase", 0.0))
        elif kind == "bump":
            width = nd_time("width")
            inlet = ej.Bump(amplitude, 0.1 if width is None else width)
        else:
            if "file" in spec:
                times, values = _read_samples(source, spec["file"])
            else:
                times, values = np.asarray(spec["times"]), np.asarray(spec["values"])
            if spec.get("time_unit") == "s":
                times = times * omega
            if spec.get("value_unit") == "Pa":
                values = values / E
            if amplitude is not None:
                values = values * amplitude
            inlet = ej.Samples(times, values)
    except (ValueError, TypeError) as e:
        raise _prefix(source, f"[inlet] ({kind})", e) from None

    # outputs
    out = tables["output"]
    X = np.asarray(out["X"], float)
    T = None
    if out["time_response"] or out["pressure"]:
        if "times" in out:
            T = np.asarray(out["times"], float)
        else:
            t_end = out.get("t_end")
            if "t_end_s" in out:
                t_end = out["t_end_s"] * omega
            if t_end is None:
                t_end = _default_t_end(inlet)
            T = np.linspace(0.0, t_end, out["n_times"])
    nu = None
    if out["frf"]:
        if "frequencies" in out:
            nu = np.asarray(out["frequencies"], float)
        elif out["nu_log"]:
            nu = np.geomspace(out["nu_min"], out["nu_max"], out["n_nu"])
        else:
            nu = np.linspace(out["nu_min"], out["nu_max"], out["n_nu"])
    snaps = np.asarray(out["snapshot_times"], float) if out.get("snapshots") else None

    # frequency content and solver choices
    content = []
    if nu is not None:
        content.append(float(nu.max()))
    if T is not None or snaps is not None:
        grid = T if T is not None else snaps
        dt = float(np.min(np.diff(grid))) if grid.size > 1 else float(grid[0] or 1.0)
        nyquist = math.pi / dt if dt > 0 else 1e3
        if isinstance(inlet, ej.Sine):
            content.append(float(inlet.frequency))
        elif isinstance(inlet, ej.Bump):
            content.append(min(6 * math.pi / float(inlet.width), nyquist))
        elif isinstance(inlet, ej.SmoothedStep):
            content.append(min(5.0 / float(inlet.delta), nyquist))
        else:
            content.append(min(nyquist, 1e3))
    nu_content = max(content) if content else 1.0

    solver = tables["solver"]
    accuracy = solver["accuracy"]
    choices = {}
    if solver["n_modes"] == "auto":
        alpha_sq = _alpha_sq(200)
        factor = 3.0 if accuracy >= 1e-3 else 6.0
        n = int(np.searchsorted(alpha_sq, factor * nu_content)) + 1
        n_modes = int(min(max(n, 6), 200))
        choices["n_modes"] = (
            f"auto: smallest N with α_N² ≥ {factor:g}·ν_max "
            f"(ν_max = {nu_content:.3g}), clipped to [6, 200]"
        )
    else:
        n_modes = int(solver["n_modes"])
        choices["n_modes"] = "given"
    if solver["n_pressure_modes"] == "auto":
        n_pm = int(min(max(math.ceil(8.0 / math.sqrt(accuracy)), 50), 4000))
        choices["n_pressure_modes"] = f"auto: max(50, 8/√accuracy) with accuracy = {accuracy:g}"
    else:
        n_pm = int(solver["n_pressure_modes"])
        choices["n_pressure_modes"] = "given"

    closed_ok = inlet.exponential_terms() is not None
    method = solver["method"]
    if method == "auto":
        method = "closed" if closed_ok else "lti"
        choices["method"] = (
            "auto: closed (exact for sums of exponentials)"
            if closed_ok
            else "auto: lti (exact first-order hold; the inlet is not a sum of exponentials)"
        )
    else:
        choices["method"] = "given"
        if method == "closed" and not closed_ok:
            raise SceneError(
                f"{source}: [solver] method: 'closed' needs a step, smoothed_step, release or "
                f"sine inlet, not {kind!r}; use 'lti' or 'auto'"
            )
    options = {}
    if method in ("lti",):
        max_step = solver.get("max_step")
        if max_step is None and isinstance(inlet, ej.Bump):
            max_step = float(inlet.width) / 40.0
        elif max_step is None and isinstance(inlet, ej.Sine | ej.SmoothedStep):
            max_step = 0.05 / max(nu_content, 1e-9)
        if max_step is not None:
            options["max_step"] = max_step
    elif method == "ode" and solver.get("max_step") is not None:
        options["max_step"] = solver["max_step"]

    # layout and model
    layout_spec = tables["layout"]
    try:
        layout = _layout(ej, layout_spec, actuator)
        if actuator is not None:
            model = ej.Model.from_actuator(
                actuator,
                fluid,
                tau_source=tables["fluid"]["tau_source"],
                layout=layout,
                n_modes=n_modes,
                n_pressure_modes=n_pm,
            )
        else:
            m = tables["model"]
            model = ej.Model(
                tau=m["tau"],
                zeta=m["zeta"],
                gain=m["gain"],
                layout=layout,
                length_ratio=m["length_ratio"],
                n_modes=n_modes,
                n_pressure_modes=n_pm,
            )
    except (ValueError, TypeError) as e:
        where = (
            "[layout]"
            if "layout" in str(e).lower() or "Φ" in str(e)
            else (
                "[fluid] tau_source" if "tau_source" in str(e) or "quotes" in str(e) else "[model]"
            )
        )
        raise _prefix(source, where, e) from None

    if "auto" in (solver["n_modes"], solver["n_pressure_modes"]):
        model, n_modes, n_pm = _planned_model(
            model, inlet, T, nu, X, accuracy, solver, method, choices
        )

    return Plan(
        source=source,
        name=name or tables.get("scene", {}).get("name") or Path(source).stem,
        tables=tables,
        actuator=actuator,
        fluid=fluid,
        model=model,
        inlet=inlet,
        X=X,
        T=T,
        nu=nu,
        snapshot_times=snaps,
        method=method,
        n_modes=n_modes,
        n_pressure_modes=n_pm,
        nu_content=nu_content,
        options=options,
        choices=choices,
    )


def _planned_model(model, inlet, T, nu, X, accuracy, solver, method, choices):
    """N and M from :func:`efn_jax._planner.plan` for each requested output; the larger wins."""
    from ._planner import plan as plan_model

    given = {
        key: int(solver[key]) for key in ("n_modes", "n_pressure_modes") if solver[key] != "auto"
    }
    plans = []
    if T is not None:
        plans.append(
            plan_model(
                model,
                inlet,
                T=T,
                X=X,
                tolerance=accuracy,
                method=method if method in ("closed", "lti") else None,
                **given,
            )
        )
    if nu is not None:
        plans.append(plan_model(model, nu=nu, X=X, tolerance=accuracy, **given))
    if not plans:
        return model, model.n_modes, model.n_pressure_modes
    n_modes = max(p.n_modes for p in plans)
    n_pm = max(p.n_pressure_modes for p in plans)
    estimate = max(p.estimated_error for p in plans)
    for key, value in (("n_modes", n_modes), ("n_pressure_modes", n_pm)):
        if key not in given:
            choices[key] = (
                f"planned: {value} (estimated error {estimate:.1e} of the static scale, "
                f"target {accuracy:g})"
            )
    choices["plan"] = " | ".join(p.reason for p in plans)
    model = dataclasses.replace(plans[0], n_modes=n_modes, n_pressure_modes=n_pm).apply(model)
    return model, n_modes, n_pm


def _default_t_end(inlet):
    import efn_jax as ej

    if isinstance(inlet, ej.Samples):
        return float(np.asarray(inlet.times)[-1])
    if isinstance(inlet, ej.Sine):
        return max(40.0, 10 * 2 * math.pi / max(float(inlet.frequency), 1e-3))
    return 40.0


def _layout(ej, spec, actuator):
    kind = spec["kind"]
    if kind == "uniform":
        if "value" in spec:
            return ej.Uniform(spec["value"])
        return None if actuator is not None else ej.Uniform(1.0)
    if kind == "segments":
        return ej.Segments(spec["values"], spec.get("edges"))
    if kind == "mode_isolating":
        return ej.ModeIsolating(spec["mode"], spec.get("scale"))
    if kind == "chebyshev":
        return ej.Chebyshev(spec["coefficients"])
    return ej.Sampled(spec["X"], spec["values"])


def load_scene(path=None, overrides=(), *, text=None, name=None) -> Plan:
    """Read, validate and build a scene: ``path`` (``None``: the embedded default).

    Example:
        >>> plan = load_scene(overrides=["fluid.name=air"])  # doctest: +SKIP
        >>> plan.method, plan.regime()  # doctest: +SKIP
        ('closed', 'inviscid')
    """
    data, source, base = read_scene(path, overrides, text=text, name=name)
    tables = validate(data, source, base)
    stem = Path(source).stem if path is not None or name else "default"
    return build(tables, source, name=tables.get("scene", {}).get("name") or stem)


# --------------------------------------------------------------------------------------------
# running


def _truncation_estimate(plan, frequency: bool, computed) -> dict:
    """A-priori truncation error of the run's own model (N, M), from the planner's modal tails.

    Numpy only: no second model is compiled or run (:mod:`efn_jax._planner`). ``estimate`` is
    relative to the static scale ``S₀`` (``static_scale``, units of D); ``relative_to_max_abs``
    rescales it by the largest |D| the run computed.
    """
    from ._planner import plan as plan_model

    counts = {"n_modes": plan.model.n_modes, "n_pressure_modes": plan.model.n_pressure_modes}
    accuracy = plan.tables["solver"]["accuracy"]
    if frequency:
        p = plan_model(plan.model, nu=plan.nu, X=plan.X, tolerance=accuracy, **counts)
    else:
        p = plan_model(plan.model, plan.inlet, T=plan.T, X=plan.X, tolerance=accuracy, **counts)
    largest = float(np.max(np.abs(computed))) if np.size(computed) else 0.0
    return {
        "estimate": p.estimated_error,
        "beam_tail": p.beam_tail,
        "pressure_tail": p.pressure_tail,
        "static_scale": p.scale,
        "relative_to_max_abs": p.estimated_error * p.scale / largest if largest > 0 else None,
        "target": accuracy,
        "how": "a-priori modal tails of the planner (no second model run)",
    }


def _outputs(model, inlet, T, T_pressure, nu, X, snapshots, method, options, pressure_model):
    """Every requested output of a run, for one trace: ``(response, pressure, frf, snap)``."""
    import efn_jax as ej

    r = p = f = s = None
    if T is not None:
        r = ej.response(model, inlet, T, X, method=method, **options).deflection
    if T_pressure is not None:
        p = ej.pressure(model, inlet, T_pressure, X)
    if snapshots is not None:
        s = ej.response(model, inlet, snapshots[0], snapshots[1], method=method, **options)
        s = s.deflection
    if nu is not None:
        f = ej.frf(model, nu, X, pressure=pressure_model).deflection
    return r, p, f, s


def execute(plan: Plan) -> dict:
    """Compute what the plan asks for.

    The time response, pressure, FRF and snapshots of a ``closed`` run are traced
    together and compiled as one function of the model (one compilation per run, which a
    persistent JAX cache then serves); the truncation-error estimate is the planner's a-priori
    bound for the run's own N and M, so it compiles nothing either.

    Returns:
        A dict with numpy arrays ``response`` (``(n_T, P)`` deflection), ``pressure``,
        ``frf`` (complex ``(F, P)``), ``snapshots`` (``(n_S, Q)`` on ``snapshot_X``), where
        requested; ``errors`` (truncation-error estimates) and ``wall_s`` (seconds per stage).
    """
    import equinox as eqx

    out = plan.tables["output"]
    estimate = plan.tables["solver"]["error_estimate"]
    res: dict[str, Any] = {"errors": {}, "wall_s": {}}
    T = plan.T if out["time_response"] else None
    nu = plan.nu if out["frf"] else None
    snapshots = None
    if plan.snapshot_times is not None:
        Xs = np.linspace(0.0, 1.0, out["n_snapshot_points"])
        snapshots = (plan.snapshot_times, Xs)
        res["snapshot_X"] = Xs
    T_pressure = plan.T if out["pressure"] else None
    args = (plan.inlet, T, T_pressure, nu, plan.X, snapshots, plan.method, dict(plan.options))
    pressure_model = plan.tables["solver"]["frf_pressure"]

    t0 = time.perf_counter()
    if plan.method == "closed":
        # The grids are closed over (concrete, as the solvers' checks need them); the model
        # is the one traced argument. (lti builds its hold grid from concrete inlet samples,
        # which an outer trace would hide.)
        fused = eqx.filter_jit(lambda model: _outputs(model, *args, pressure_model))
        computed = fused(plan.model)
    else:  # lti / ode / pde / fd: their own grids, solvers and step control
        computed = _outputs(plan.model, *args, pressure_model)
    r, p, f, s = (None if v is None else np.asarray(v) for v in computed)
    res["wall_s"]["compute"] = time.perf_counter() - t0
    if r is not None:
        res["response"] = r
    if p is not None:
        res["pressure"] = p
    if f is not None:
        res["frf"] = f
    if s is not None:
        res["snapshots"] = s
    if estimate:
        t0 = time.perf_counter()
        if r is not None:
            res["errors"]["time_response"] = _truncation_estimate(plan, False, r)
        if f is not None:
            res["errors"]["frf"] = _truncation_estimate(plan, True, f)
        res["wall_s"]["error_estimate"] = time.perf_counter() - t0
    return res


# --------------------------------------------------------------------------------------------
# atomic files


def write_atomic(path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, then
    ``os.replace`` — a reader never sees a half-written file."""
    path = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path
