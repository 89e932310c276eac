"""The tables that design and fit scenes add to a scene: ``[design]``, ``[front]``,
``[fabrication]``, ``[[network]]`` and ``[fit]`` (their keys, types, ranges and defaults).

:data:`STUDY_TABLES` joins the run tables in :data:`efn_jax._app._schema.SCHEMA`, which checks
them like every other table; what each key does is :mod:`efn_jax._app._studies`' and
:mod:`efn_jax._fit`'s, documented in ``docs/scenes.md``.

Example:
    >>> STUDY_TABLES["design"]["steps"].check(20)
    20
"""

from __future__ import annotations

from ._keys import Key, number_key, positive_key

__all__ = ["DESIGN_OBJECTIVES", "FIT_PARAMETERS", "PARAMETRISATIONS", "STUDY_TABLES"]

#: What ``efn-jax fit`` can fit (``efn_jax._fit.PARAMETERS`` holds their coordinates).
FIT_PARAMETERS = ("zeta", "gain", "tau", "delta", "t0")
DESIGN_OBJECTIVES = ("isolate", "eliminate", "peak_at", "match_magnitude")
PARAMETRISATIONS = ("chebyshev", "segments", "bounded_chebyshev", "fixed")

#: table → key → spec of the study tables.
STUDY_TABLES: dict[str, dict[str, Key]] = {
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
        "phi_max": positive_key(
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
        "stroke_rho": positive_key("stroke_floor: the penalty weight ρ", 1e4),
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
        "peak_penalty": positive_key("peak_at: the weight μ of the resonance bound", 100.0),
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
        "c_ref": positive_key("segments: channels per segment of the reference Φ ≡ 1", 1.0),
        "rounding": number_key("segments: final weight of the rounding penalty", 0.0, low=0.0),
        "budget": Key(
            "choice", "τ fixed, or τ = τ_ref (S(1)/S_ref)²", "fixed", choices=("fixed", "follow")
        ),
        "start": Key("start", "'uniform' or 'mode:K'", "uniform"),
        "keep_stroke": Key(
            "number", "eliminate: at least this stroke fraction", low=0.0, low_open=True, high=1.0
        ),
        "penalty": positive_key("eliminate: penalty weight", 1e4),
        "log": Key("bool", "isolate: minimise log10 of the leakage", True),
        "optimizer": Key("choice", "optax optimiser", "lbfgs", choices=("lbfgs", "adam")),
        "learning_rate": Key("number", "adam: step size", 0.05, low=0.0, low_open=True, high=1e3),
        "steps": Key("integer", "maximum steps", 200, low=1, high=10_000_000),
        "tol": number_key(
            "stop when the objective changes less than this (relative)", 1e-10, low=0.0
        ),
        "target": number_key("stop when the objective falls below this"),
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
        "rho": positive_key("augmented-Lagrangian penalty ρ", 100.0),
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
        "tau": positive_key("this network's τ (its channel length and fluid; default the model's)"),
        "gain": number_key("this network's gain K (default the model's)"),
        "length_ratio": number_key(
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
        "delta": positive_key("initial δ of a smoothed_step or smoothed release"),
        "X": number_key("the measured point X = x/L", 1.0, low=0.0, high=1.0),
        "n_modes": Key("integer", "beam modes N of the fitted model", 10, low=1, high=5000),
        "n_pressure_modes": Key(
            "integer", "pressure modes M of the fitted model", 64, low=1, high=100_000
        ),
        "max_steps": Key("integer", "Levenberg–Marquardt step limit", 200, low=1),
        "rtol": positive_key("Levenberg–Marquardt relative tolerance", 1e-8),
        "atol": positive_key("Levenberg–Marquardt absolute tolerance", 1e-12),
        "max_step": positive_key("lti (sampled inlet): largest hold interval in T"),
    },
}
