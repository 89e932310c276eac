"""The scene schema: every table of a scene file, its keys, types, ranges and defaults.

One table → key → :class:`Key` mapping (:data:`SCHEMA`) covers the whole scene, ``[scene]``,
``[actuator]``, ``[fluid]``, ``[model]``, ``[layout]``, ``[inlet]``, ``[output]``, ``[solver]``,
``[design]`` and ``[fit]``; :func:`validate` checks a parsed scene against it and returns the
tables with their defaults filled in. Problems are collected, one line each, in the form

    scene.toml: [inlet] kind: unknown value 'stpe' (did you mean 'step'?); expected one of …

naming the file, the table, the key, the value given and what is allowed, and raised together
as one :class:`SceneError`. :func:`suggest` is the one "did you mean" helper of the package.

Physical inputs have ranges wide enough for any actuator yet narrow enough that the derived
groups (Ω, τ) stay representable in float64: a Young's modulus of 1e-300 Pa is reported as
``[actuator] E: must be >= 1 …``, not as a NaN τ later.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from .._core._theories import BEAM_THEORIES
from .._core._validate import suggest as suggest
from .._solvers._methods import METHODS

__all__ = [
    "FIT_PARAMETERS",
    "SCHEMA",
    "Key",
    "SceneError",
    "prefixed",
    "show",
    "suggest",
    "validate",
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


def show(value) -> str:
    """A value as a user wrote it: ``1.0``, not ``np.float64(1.0)``; strings quoted."""
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list | tuple):
        return "a list"
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, np.ndarray):
        return repr(value.tolist())
    return repr(value)


def prefixed(source: str, where: str, error) -> SceneError:
    """A :class:`SceneError` ``"source: where: message"`` from a library error's first line.

    A message that already starts with ``source:`` is not prefixed twice.
    """
    message = str(error).splitlines()[0] if str(error) else type(error).__name__
    for lead in (f"{source}: ", f"{where}: "):
        if message.startswith(lead):
            message = message[len(lead) :]
    return SceneError(f"{source}: {where}: {message}" if where else f"{source}: {message}")


# --------------------------------------------------------------------------------------------
# keys


@dataclasses.dataclass(frozen=True)
class Key:
    """One key: its type, allowed values, default and a one-line description (for the docs).

    Types: ``number``, ``integer``, ``bool``, ``string``, ``path``, ``choice`` (one of
    ``choices``), ``numbers`` (a number or a non-empty list), ``auto_int`` (``"auto"`` or an
    integer), ``names`` (a string or a list of distinct ``choices``), ``values`` (a table
    ``{name = number}`` with names in ``choices``), ``band`` (``[lo, hi]`` with
    ``low <= lo < hi``) and ``start`` (``"uniform"`` or ``"mode:K"`` with an integer K >= 1).
    """

    type: str
    doc: str = ""
    default: Any = None
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple = ()
    #: for positive physical values: the smallest magnitude the derived groups can represent
    floor: float | None = None

    def check(self, value):
        t = self.type
        if t == "bool":
            if not isinstance(value, bool):
                raise _Invalid(f"expected true or false, got {show(value)}")
            return value
        if t in ("string", "path"):
            if not isinstance(value, str):
                raise _Invalid(f"expected a string, got {show(value)}")
            return value
        if t == "choice":
            if not isinstance(value, str):
                raise _Invalid(f"expected one of {_quoted(self.choices)}, got {show(value)}")
            if value not in self.choices:
                hint = suggest(value, self.choices)
                raise _Invalid(
                    f"unknown value {value!r}{hint}; expected one of {_quoted(self.choices)}"
                )
            return value
        if t == "names":
            items = [value] if isinstance(value, str) else value
            if not (isinstance(items, list) and items and all(isinstance(v, str) for v in items)):
                shown = "[]" if items == [] else show(value)
                raise _Invalid(f"expected a name or a non-empty list of names, got {shown}")
            for v in items:
                if v not in self.choices:
                    raise _Invalid(
                        f"unknown parameter {v!r}{suggest(v, self.choices)}; valid: "
                        f"{_quoted(self.choices)}"
                    )
            if len(set(items)) != len(items):
                raise _Invalid(f"lists a name twice: {items}")
            return list(items)
        if t == "values":
            if not isinstance(value, dict):
                raise _Invalid(f"expected a table {{name = value}}, got {show(value)}")
            for k, v in value.items():
                if k not in self.choices:
                    raise _Invalid(f"{k}: unknown parameter{suggest(k, self.choices)}")
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise _Invalid(f"{k}: expected a finite number, got {show(v)}")
            return dict(value)
        if t == "table":
            if not isinstance(value, dict):
                raise _Invalid(f"expected a table {{key = value, ...}}, got {show(value)}")
            return dict(value)
        if t == "band":
            if not (isinstance(value, list) and len(value) == 2):
                raise _Invalid(f"expected [lo, hi] (two numbers), got {show(value)}")
            lo, hi = (self._number(v, index=i) for i, v in enumerate(value))
            if not lo < hi:
                raise _Invalid(f"expected lo < hi, got [{lo!r}, {hi!r}]")
            return (float(lo), float(hi))
        if t == "start":
            if value == "uniform":
                return value
            k = value.split(":", 1)[1] if isinstance(value, str) and ":" in value else ""
            if not (isinstance(value, str) and value.startswith("mode:") and k.isdigit()):
                raise _Invalid(
                    f"expected 'uniform' or 'mode:K' with an integer K >= 1, got {show(value)}"
                )
            if int(k) < 1:
                raise _Invalid(f"mode:K needs K >= 1, got {value!r}")
            return value
        if t == "auto_int":
            if value == "auto":
                return value
            if isinstance(value, str):
                raise _Invalid(f"expected an integer or 'auto', got {show(value)}")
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
            raise _Invalid(f"{where}expected {kind}, got {show(value)}")
        if integer and not isinstance(value, int):
            raise _Invalid(f"{where}expected an integer, got {show(value)}")
        if not math.isfinite(value):
            raise _Invalid(f"{where}must be finite, got {value!r}")
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            op = ">" if self.low_open else ">="
            raise _Invalid(f"{where}must be {op} {_fmt(self.low)}, got {value!r}")
        if self.floor is not None and value < self.floor:
            raise _Invalid(
                f"{where}must be in [{_fmt(self.floor)}, {_fmt(self.high)}], got {value!r}"
            )
        if self.high is not None and value > self.high:
            if self.floor is not None:
                raise _Invalid(
                    f"{where}must be in [{_fmt(self.floor)}, {_fmt(self.high)}], got {value!r}"
                )
            raise _Invalid(f"{where}must be <= {_fmt(self.high)}, got {value!r}")
        return value


def _fmt(x):
    x = float(x)
    return repr(int(x)) if x.is_integer() and abs(x) < 1e6 else f"{x:g}"


def _quoted(choices):
    return ", ".join(repr(c) for c in choices)


def _positive(doc, default=None):
    return Key("number", doc, default, low=0.0, low_open=True)


def _number(doc, default=None, **kw):
    return Key("number", doc, default, **kw)


def _physical(doc, low, high):
    return Key("number", doc, low=0.0, low_open=True, floor=low, high=high)


#: What ``efn-jax fit`` can fit (``efn_jax._fit.PARAMETERS`` holds their coordinates).
FIT_PARAMETERS = ("zeta", "gain", "tau", "delta", "t0")

INLET_KINDS = ("step", "smoothed_step", "release", "sine", "bump", "samples")
LAYOUT_KINDS = ("uniform", "segments", "mode_isolating", "chebyshev", "sampled")
SOLVER_METHODS = ("auto", *METHODS)
DESIGN_OBJECTIVES = ("isolate", "eliminate", "peak_at", "match_magnitude")
PARAMETRISATIONS = ("chebyshev", "segments", "bounded_chebyshev", "fixed")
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
        "E": _physical("Young's modulus, Pa (gels to steel)", 1.0, 1e13),
        "rho": _physical("density, kg/m³", 1e-3, 1e5),
        "h": _physical("beam height, m", 1e-9, 1e3),
        "w": _physical("beam width, m", 1e-9, 1e3),
        "L": _physical("beam length, m", 1e-9, 1e4),
        "l": _physical("total channel length, m (> L)", 1e-9, 1e6),
        "h_f": _physical("channel height, m (< h)", 1e-10, 1e3),
        "A_P": _positive("channel area compliance (dimensionless)"),
        "lam": _positive("slope change per segment per unit p/E (dimensionless)"),
        "phi": _positive("uniform channel density, segments per metre"),
        "zeta": _number("damping ratio, [0, 1)", low=0.0, high=1.0),
        "channel_aspect": _positive("channel width/height"),
        "poisson_ratio": _number(
            "Poisson ratio ν (Timoshenko shear modulus G = E/(2(1 + ν)))",
            low=-1.0,
            low_open=True,
            high=0.5,
        ),
        "shear_coefficient": _number(
            "Timoshenko shear coefficient k (default Cowper's 10(1 + ν)/(12 + 11ν))",
            low=0.0,
            low_open=True,
            high=1.0,
        ),
    },
    "fluid": {
        "name": Key("choice", "a preset fluid", choices=FLUID_NAMES),
        "viscosity": _physical("dynamic viscosity, Pa·s (instead of name)", 1e-8, 1e9),
        "tau_source": Key(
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
        "rotary_inertia": _number(
            "r² = I/(AL²) of the real beam (Timoshenko; with shear_flexibility)",
            low=0.0,
            high=1.0,
        ),
        "shear_flexibility": _number(
            "s² = EI/(kGAL²) of the real beam (Timoshenko; with rotary_inertia)",
            low=0.0,
            high=1.0,
        ),
    },
    "layout": {
        "kind": Key("choice", "the family of Φ(X)", "uniform", choices=LAYOUT_KINDS),
        "value": _number("uniform: Φ̄ (default: the actuator's Φ̄, or 1)"),
        "values": Key("numbers", "segments / sampled: Φ on each segment / at each X"),
        "edges": Key("numbers", "segments: S + 1 edges from 0 to 1 (default: equal)"),
        "mode": Key("integer", "mode_isolating: k in Φ = s Ψ_k''", low=1, high=2000),
        "scale": _number("mode_isolating: s (default 1/α_k², max |Φ| = 2)"),
        "coefficients": Key("numbers", "chebyshev: c_j in Σ c_j T_j(2X − 1)"),
        "X": Key("numbers", "sampled: positions in [0, 1]", low=0.0, high=1.0),
    },
    "inlet": {
        "kind": Key("choice", "the waveform P_in(T)", "step", choices=INLET_KINDS),
        "amplitude": _number("P̄ = p/E (nondimensional)"),
        "pressure_pa": _number("P̄ as a gauge pressure in Pa (needs [actuator])"),
        "delta": _number("smoothed_step: rise time δ (units of 1/Ω)", low=1e-9, high=1e9),
        "delta_s": _positive("smoothed_step: rise time in s (needs [actuator])"),
        "frequency": _number("sine: ν = ω/Ω", low=0.0),
        "frequency_hz": _number("sine: frequency in Hz (needs [actuator])", low=0.0),
        "phase": _number("sine: phase θ in radians", 0.0),
        # Below 1e-9 the bump is a delta function no pressure-mode count resolves.
        "width": _number("bump: duration w (units of 1/Ω)", low=1e-9, high=1e9),
        "width_s": _positive("bump: duration in s (needs [actuator])"),
        "file": Key("path", "samples: CSV file (relative to the scene file)"),
        "times": Key("numbers", "samples: sample times (inline, instead of file)", low=0.0),
        "values": Key("numbers", "samples: sample values (inline, instead of file)"),
        "time_unit": Key("choice", "samples: unit of the time column", "T", choices=("T", "s")),
        "value_unit": Key("choice", "samples: unit of the value column", "P", choices=("P", "Pa")),
    },
    "output": {
        "time_response": Key("bool", "compute D(X, T)", True),
        "frf": Key("bool", "compute D(X, ν)/P̄", True),
        "pressure": Key("bool", "compute P(X, T)", False),
        "snapshots": Key("bool", "compute D over the whole beam at snapshot_times", False),
        "X": Key("numbers", "output points X = x/L", [1.0], low=0.0, high=1.0),
        "t_end": _positive("end of the T grid (beam time Ωt)"),
        "t_end_s": _positive("end of the time grid in s (needs [actuator])"),
        "n_times": Key("integer", "points of the T grid", 501, low=2, high=1_000_000),
        "times": Key("numbers", "explicit T grid (instead of t_end, n_times)", low=0.0),
        "nu_min": _positive("lowest ν of the FRF", 0.1),
        "nu_max": _positive("highest ν of the FRF", 200.0),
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
        "max_step": _positive("lti/ode: largest internal step in T (default: from the inlet)"),
        "frf_pressure": Key("choice", "FRF pressure model", "modal", choices=("modal", "exact")),
        "error_estimate": Key(
            "bool",
            "rerun with N/2, M/2 (and exact pressure) to estimate the truncation error",
            True,
        ),
    },
    "design": {
        "objective": Key(
            "choice",
            "isolate or eliminate `mode`, or shape the FRF: a peak at nu_star, or match a target",
            "isolate",
            choices=DESIGN_OBJECTIVES,
        ),
        "mode": Key("integer", "the mode k to isolate or eliminate", 2, low=1, high=2000),
        "regime": Key(
            "choice",
            "q_n = K g_n (τ → 0) or the model's τ",
            "inviscid",
            choices=("inviscid", "viscous"),
        ),
        "band": Key("band", "[ν_lo, ν_hi] (default: the bump inlet's spectrum)", low=0.0),
        "bump_width": Key(
            "number", "width of the impulse-like Bump inlet (when no band)", 0.1, low=1e-6, high=1e3
        ),
        "parametrisation": Key(
            "choice",
            "smooth, manufacturable, smooth with |Φ| ≤ phi_max, or the scene's [layout] as given",
            "chebyshev",
            choices=PARAMETRISATIONS,
        ),
        "phi_max": _positive(
            "bounded_chebyshev: the density bound Φ_max (default: the actuator's, from its "
            "chambers and [fabrication] min_wall_mm; 2 for a [model] scene)"
        ),
        "stroke_floor": Key(
            "number",
            "keep the stroke fraction f ≥ this (uniform layout = 1; a penalty ρ max(0, c)²/2)",
            low=0.0,
            low_open=True,
            high=10.0,
        ),
        "stroke_rho": _positive("stroke_floor: the penalty weight ρ", 1e4),
        "nu_star": Key(
            "number",
            "peak_at: the target ν* (default the model's ω_mode: α_mode² for Euler–Bernoulli)",
            low=0.0,
            high=1e6,
        ),
        "resonance_bound": Key(
            "number",
            "peak_at: the other resonances stay below this fraction of |H(ν*)|",
            0.1,
            low=0.0,
            low_open=True,
            high=1.0,
        ),
        "peak_penalty": _positive("peak_at: the weight μ of the resonance bound", 100.0),
        "frf_X": Key(
            "number",
            "peak_at, match_magnitude: the output point X",
            1.0,
            low=0.0,
            low_open=True,
            high=1.0,
        ),
        "target_nu": Key(
            "numbers", "match_magnitude: ν of the target curve's points (increasing)", low=0.0
        ),
        "target_db": Key(
            "numbers", "match_magnitude: the target in dB at target_nu (linear in between)"
        ),
        "target_reference": Key(
            "choice",
            "match_magnitude: target_db is absolute (dB re 1 per unit P̄) or relative to the "
            "uniform layout's |H|",
            "absolute",
            choices=("absolute", "uniform"),
        ),
        "n_frequencies": Key(
            "integer",
            "match_magnitude: points of the fitted ν grid over band",
            40,
            low=2,
            high=100_000,
        ),
        "degree": Key("integer", "chebyshev: polynomial degree", 12, low=0, high=200),
        "normalise": Key(
            "choice",
            "chebyshev: ∫Φ² = 1, ∫|Φ| = 1 or none",
            "rms",
            choices=("rms", "arc", "none"),
        ),
        "n_segments": Key("integer", "segments: S", 25, low=1, high=10_000),
        "c_max": Key(
            "integer", "segments: most channels per segment on either side", 3, low=1, high=10_000
        ),
        "c_ref": _positive("segments: channels per segment of the reference Φ ≡ 1", 1.0),
        "rounding": _number("segments: final weight of the rounding penalty", 0.0, low=0.0),
        "budget": Key(
            "choice", "τ fixed, or τ = τ_ref (S(1)/S_ref)²", "fixed", choices=("fixed", "follow")
        ),
        "start": Key("start", "'uniform' or 'mode:K'", "uniform"),
        "keep_stroke": Key(
            "number", "eliminate: at least this stroke fraction", low=0.0, low_open=True, high=1.0
        ),
        "penalty": _positive("eliminate: penalty weight", 1e4),
        "log": Key("bool", "isolate: minimise log10 of the leakage", True),
        "optimizer": Key("choice", "optax optimiser", "lbfgs", choices=("lbfgs", "adam")),
        "learning_rate": Key("number", "adam: step size", 0.05, low=0.0, low_open=True, high=1e3),
        "steps": Key("integer", "maximum steps", 200, low=1, high=10_000_000),
        "tol": _number("stop when the objective changes less than this (relative)", 1e-10, low=0.0),
        "target": _number("stop when the objective falls below this"),
        "checkpoint_every": Key("integer", "steps between checkpoints", 10, low=1),
        "verify": Key("bool", "recompute the leakage from a time response", True),
        "figures": Key("bool", "write PNG figures", True),
    },
    "front": {
        "floors": Key(
            "numbers",
            "stroke floors f_min in the order of continuation (e.g. 1, 0.6, 0.3, 0.1)",
            low=0.0,
            low_open=True,
            high=10.0,
        ),
        "taus": Key(
            "numbers",
            "one front per τ (default: the model's τ)",
            low=0.0,
            low_open=True,
            high=1e6,
        ),
        "steps": Key("integer", "L-BFGS steps per round (at most)", 40, low=1, high=100_000),
        "rounds": Key("integer", "augmented-Lagrangian rounds per floor", 3, low=1, high=1000),
        "rho": _positive("augmented-Lagrangian penalty ρ", 100.0),
        "constraint": Key(
            "choice",
            "hold the stroke at the floor (traces the front) or at least at it",
            "equality",
            choices=("equality", "inequality"),
        ),
        "warm_start": Key(
            "bool", "start each point from the previous one (else every point from start)", True
        ),
        "report_at": Key(
            "numbers",
            "floors reported in summary.json, verified in time and compared with Ψ_k'' "
            "(default: those of 0.1, 0.3, 1 that are floors)",
            low=0.0,
            low_open=True,
        ),
    },
    "fabrication": {
        "min_wall_mm": Key(
            "number",
            "least wall between chambers and at the ends, mm (default: h_f)",
            low=0.0,
            low_open=True,
            high=1e6,
        ),
        "chamber_width_mm": Key(
            "number",
            "a chamber's width along the beam, mm (default: channel_aspect · h_f)",
            low=0.0,
            low_open=True,
            high=1e6,
        ),
        "n_chambers": Key(
            "auto_int",
            "chambers per design: 'auto' is the layout's own budget φ* L ∫|Φ|, capped at "
            "the most that fit",
            "auto",
            low=1,
            high=100_000,
        ),
        "write": Key(
            "names",
            "drawings and table to write",
            ["csv", "svg", "dxf"],
            choices=("csv", "svg", "dxf"),
        ),
        "floors": Key(
            "numbers",
            "with [front]: the floors whose designs are built (default: report_at)",
            low=0.0,
            low_open=True,
        ),
        "refine_steps": Key(
            "integer",
            "a design scene: re-optimise the chamber positions for the objective (projected "
            "gradient steps, sides kept; 0: place only)",
            0,
            low=0,
            high=100_000,
        ),
        "refine_margin": Key(
            "number",
            "peak_at refinement: aim at resonance_bound · (1 − refine_margin), so the built "
            "design keeps the bound",
            0.02,
            low=0.0,
            high=0.5,
        ),
    },
    "network": {
        "mode": Key("integer", "the mode this network's inlet drives", low=1, high=2000),
        "tau": _positive("this network's τ (its channel length and fluid; default the model's)"),
        "gain": _number("this network's gain K (default the model's)"),
        "length_ratio": _number(
            "this network's L/l in its channel coordinate X_f (default the model's)", low=0.0
        ),
        "side": Key(
            "choice",
            "side of the neutral plane: 'far' flips the sign of Φ",
            "near",
            choices=("near", "far"),
        ),
        "start": Key("start", "designed network: 'uniform' or 'mode:K' (default [design] start)"),
        "layout": Key("table", "a fixed layout, keys as [layout] (then not optimised)"),
        "inlet": Key("table", "this network's inlet, keys as [inlet] (default a unit step)"),
    },
    "fit": {
        "params": Key(
            "names",
            "parameters to fit (zeta gain tau delta t0)",
            ["zeta", "gain", "tau"],
            choices=FIT_PARAMETERS,
        ),
        "initial": Key(
            "values",
            "starting values {name = value} (default: the scene's model)",
            {},
            choices=FIT_PARAMETERS,
        ),
        "data": Key("path", "measured CSV (relative to the scene; --data overrides)"),
        "release": Key(
            "choice",
            "release inlet: 'sharp' (paper) or 'smoothed' (P̄e^{−T/δ})",
            "sharp",
            choices=("sharp", "smoothed"),
        ),
        "delta": _positive("initial δ of a smoothed_step or smoothed release"),
        "X": _number("the measured point X = x/L", 1.0, low=0.0, high=1.0),
        "n_modes": Key("integer", "beam modes N of the fitted model", 10, low=1, high=5000),
        "n_pressure_modes": Key(
            "integer", "pressure modes M of the fitted model", 64, low=1, high=100_000
        ),
        "max_steps": Key("integer", "Levenberg–Marquardt step limit", 200, low=1),
        "rtol": _positive("Levenberg–Marquardt relative tolerance", 1e-8),
        "atol": _positive("Levenberg–Marquardt absolute tolerance", 1e-12),
        "max_step": _positive("lti (sampled inlet): largest hold interval in T"),
    },
}

#: Tables that only some commands read; their defaults are filled in only when present.
OPTIONAL_TABLES = ("design", "fit", "front", "fabrication")
#: Arrays of tables (``[[network]]``): a list of entries, each checked against its keys.
ARRAY_TABLES = ("network",)

# Keys of which at most one may be given (per table).
_EXCLUSIVE: dict[str, list[tuple[str, ...]]] = {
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
# validation


def validate(data: dict, source: str, base: Path) -> dict:
    """Check raw tables against :data:`SCHEMA`; return them with defaults filled in.

    Raises:
        SceneError: with one line per problem.
    """
    problems = []

    def err(where, message):
        problems.append(f"{source}: {where}: {message}")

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
        if key not in keys_given.get("layout", ()):  # a key given with a bad value: one line
            err(f"[layout] {key}", f"missing (needed by kind {lkind!r})")

    inlet = out.setdefault("inlet", {})
    ikind = inlet.get("kind", "step")
    if ikind == "sine" and not ({"frequency", "frequency_hz"} & keys_given.get("inlet", set())):
        err("[inlet] frequency", "missing (needed by kind 'sine')")
    if ikind == "samples":
        if "file" in inlet:
            file = (
                (base / inlet["file"])
                if not Path(inlet["file"]).is_absolute()
                else Path(inlet["file"])
            )
            if file.is_dir():
                err("[inlet] file", f"{inlet['file']!r} is a folder, not a CSV file")
            elif not file.is_file():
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
        elif not {"file", "times", "values"} & keys_given.get("inlet", set()):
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

    fit = out.get("fit", {})
    if "data" in fit and not Path(fit["data"]).is_absolute():
        fit["data"] = str(base / fit["data"])
    if "initial" in fit:
        params = fit.get("params", SCHEMA["fit"]["params"].default)
        for k in fit["initial"]:
            if k not in params:
                err(f"[fit] initial.{k}", f"{k!r} is not fitted (params = {params})")

    for table in ARRAY_TABLES:
        if table in data:
            out[table] = _validate_array(table, data[table], physical, source, base, problems)

    if problems:
        raise SceneError(problems)

    # defaults
    for table, specs in SCHEMA.items():
        if table in ARRAY_TABLES:
            continue
        if table in ("model", *OPTIONAL_TABLES) and table not in out:
            continue
        section = out.setdefault(table, {})
        for key, spec in specs.items():
            if key not in section and spec.default is not None:
                if table in OPTIONAL_TABLES:
                    section[key] = copy.deepcopy(spec.default)
                    continue
                if (
                    table == "inlet"
                    and key not in _INLET_COMMON
                    and key not in _KIND_KEYS["inlet"].get(ikind, ())
                ):
                    continue
                if table == "layout" and key != "kind":
                    continue
                section[key] = copy.deepcopy(spec.default)
    if "model" not in out:
        out["actuator"].setdefault("preset", "gamus2018")
        if "name" not in out["fluid"] and "viscosity" not in out["fluid"]:
            out["fluid"]["name"] = "water"
    return out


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
            except _Invalid as e:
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
