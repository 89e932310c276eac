"""Design scenes beyond one optimisation: fronts, several networks, FRF shaping, drawings.

What ``efn-jax design SCENE.toml`` runs when a design scene has more than a ``[design]``
table (keys: :data:`efn_jax._schema.SCHEMA`, documented in ``docs/scenes.md``):

* ``[front]`` — the leakage–stroke Pareto front of ``Isolate(mode)`` by continuation over
  the stroke floors, one front per τ (:func:`efn_jax.trace_front`, a
  :class:`efn_jax.BoundedChebyshev` layout with ``|Φ| < phi_max``), compared with ``Ψ_k''``
  at the density bound (:func:`efn_jax.mode_isolating_reference`); the points in
  ``report_at`` are re-evaluated in time (an lti bump response projected on the modes, an lti
  step response's settled tip).
* ``[[network]]`` — several channel networks (:class:`efn_jax.Networks`), each with its own
  layout (optimised to isolate its ``mode``, or given), τ, gain, inlet and side; the
  cross-leakage matrix (:func:`efn_jax.network_energies`), each inlet's leakage from a time
  response and the superposition of the inlets in time.
* ``[design] objective = "peak_at"`` / ``"match_magnitude"`` (:class:`efn_jax.PeakAt`,
  :class:`efn_jax.MatchMagnitude`) and ``stroke_floor`` (:class:`efn_jax.StrokeFloor`) — one
  optimisation through :func:`efn_jax.design`, checked against lti sine responses.
* ``[fabrication]`` — the chamber pattern of each final design (:func:`efn_jax.chamber_pattern`)
  as a CSV table, an SVG and a DXF drawing, the continuous-to-buildable loss
  (:func:`efn_jax.fabrication_loss`) and a round trip: the table read back gives the layout
  whose leakage and stroke are reported.

Every file goes through the run's :class:`efn_jax._files.RunFolder` (atomic, in the
manifest); a front checkpoints after each point (``front_checkpoint.json``) and a network
design after every ``checkpoint_every`` steps (``network<i>_checkpoint.eqx``), so ``--resume``
continues where a run stopped. Nothing here computes physics: it calls the library.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._core._inlets import Bump, Sine, SmoothedStep
from .._core._layouts import Uniform
from .._core._model import describe_beam
from .._io import _files
from .._io._provenance import package_version
from ._schema import SceneError

__all__ = ["FRONT_CHECKPOINT", "Study", "check_study", "headline", "run_study"]

#: The front's checkpoint: the finished points (θ, stroke, leakage, ...) of every τ.
FRONT_CHECKPOINT = "front_checkpoint.json"

#: Beam points of the layout tables (as design.csv's ``layout.csv``).
_X_TABLE = np.linspace(0.0, 1.0, 501)


@dataclasses.dataclass
class Study:
    """A validated design scene and the library objects it needs.

    Attributes:
        kind: ``"design"`` (one optimisation, or a ``fixed`` layout), ``"front"`` or
            ``"networks"``.
        source: the scene's label in messages; plan: the :class:`efn_jax._scene.Scene`.
        spec: ``[design]`` (defaults filled in); front, fabrication: those tables or ``None``;
        networks: the ``[[network]]`` entries or ``None``.
        objective: what is minimised (for a front: the :class:`efn_jax.Isolate` measure);
        measure: the objective without a stroke floor (what reports and drawings use);
        parametrisation: the layout family (``None`` for ``fixed``);
        reference: ``Φ_ref``, the uniform layout of stroke fraction 1 (``Φ̄``, or 1);
        phi_max: the density bound; geometry: the :class:`efn_jax.ChamberGeometry` or ``None``.
        fingerprint: the scene hash stored in checkpoints.
    """

    kind: str
    source: str
    plan: Any
    spec: dict
    front: dict | None
    fabrication: dict | None
    networks: list | None
    objective: Any
    measure: Any
    parametrisation: Any
    reference: float
    phi_max: float
    geometry: Any
    fingerprint: str = ""

    @property
    def model(self):
        return self.plan.model


# --------------------------------------------------------------------------------------------
# cross-table checks (after the schema's per-key checks)


_OPTIMISER_KEYS = ("optimizer", "learning_rate", "steps", "tol", "target", "budget", "rounding")


def _optimiser_options(spec) -> dict:
    """The ``[design]`` keys that :func:`optimise` takes unchanged."""
    return {key: spec[key] for key in _OPTIMISER_KEYS}


def check_study(tables: dict, spec: dict, source: str) -> None:
    """Checks that involve several keys or tables; one line per problem.

    Raises:
        SceneError: the problems found.
    """
    problems: list[str] = []

    def err(where, message):
        problems.append(f"{source}: {where}: {message}")

    front, fab, nets = tables.get("front"), tables.get("fabrication"), tables.get("network")
    objective, param = spec["objective"], spec["parametrisation"]
    physical = "model" not in tables
    if front is not None:
        if "floors" not in front:
            err("[front] floors", "missing (the stroke floors of the front, e.g. [1.0, 0.3])")
        if objective != "isolate":
            err(
                "[front]",
                f"a front isolates a mode: needs [design] objective = 'isolate', not {objective!r}",
            )
        if param != "bounded_chebyshev":
            err(
                "[front]",
                "needs [design] parametrisation = 'bounded_chebyshev' (Φ bounded by phi_max)",
            )
        if spec.get("stroke_floor") is not None:
            err("[design] stroke_floor", "give the floors in [front] floors, not stroke_floor")
        floors = front.get("floors", [])
        for f in front.get("report_at") or []:
            if not any(abs(f - g) <= 1e-12 * max(1.0, abs(g)) for g in floors):
                err("[front] report_at", f"{f!r} is not one of the floors {floors}")
        if fab is not None:
            for f in fab.get("floors") or []:
                if not any(abs(f - g) <= 1e-12 * max(1.0, abs(g)) for g in floors):
                    err("[fabrication] floors", f"{f!r} is not one of [front] floors {floors}")
    elif fab is not None and fab.get("floors") is not None:
        err("[fabrication] floors", "only with [front] (which of its designs to build)")
    if nets is not None:
        if front is not None:
            err("[[network]]", "a scene traces a front or designs networks, not both")
        if fab is not None and fab.get("refine_steps", 0):
            err(
                "[fabrication] refine_steps",
                f"{fab['refine_steps']!r}: not with [[network]] (the networks' inviscid "
                "objectives integrate on a static rule that cannot follow moving chambers; "
                "give 0)",
            )
        if fab is not None and fab.get("n_chambers", "auto") != "auto":
            err(
                "[fabrication] n_chambers",
                f"{fab['n_chambers']!r}: with [[network]] only 'auto' (each network's own budget, "
                "scaled jointly to the shared density bound Φ_max and the chambers that fit)",
            )
        if objective != "isolate":
            err(
                "[[network]]",
                f"each network isolates its mode: needs [design] objective = "
                f"'isolate', not {objective!r}",
            )
        if param == "fixed":
            err(
                "[[network]]",
                "give each network its layout (a [[network]] layout table) "
                "instead of [design] parametrisation = 'fixed'",
            )
        if len(nets) < 1:
            err("[[network]]", "needs at least one network")
    if fab is not None and not physical:
        err("[fabrication]", "needs a physical [actuator] (chamber sizes in mm), not [model]")
    if objective == "match_magnitude":
        if spec.get("band") is None:
            err("[design] band", "missing (match_magnitude fits |H| over band = [ν_lo, ν_hi])")
        nu, db = spec.get("target_nu"), spec.get("target_db")
        if nu is None or db is None:
            err("[design] target_db", "missing (match_magnitude needs target_nu and target_db)")
        elif len(nu) != len(db):
            err("[design] target_db", f"has {len(db)} values but target_nu has {len(nu)}")
        elif np.any(np.diff(nu) <= 0):
            err("[design] target_nu", f"must be increasing, got {nu}")
        elif spec.get("band") is not None and not (
            nu[0] <= spec["band"][0] < spec["band"][1] <= nu[-1]
        ):
            err(
                "[design] target_nu",
                f"[{nu[0]!r}, {nu[-1]!r}] must cover band {list(spec['band'])}",
            )
    elif spec.get("target_db") is not None or spec.get("target_nu") is not None:
        err("[design] target_db", "only with objective = 'match_magnitude'")
    if objective != "peak_at" and spec.get("nu_star") is not None:
        err("[design] nu_star", "only with objective = 'peak_at'")
    if spec.get("phi_max") is not None and param != "bounded_chebyshev":
        err("[design] phi_max", "only with parametrisation = 'bounded_chebyshev'")
    if param == "fixed" and spec.get("stroke_floor") is not None:
        err("[design] stroke_floor", "a fixed layout is not optimised (no floor to keep)")
    if problems:
        raise SceneError(problems)


# --------------------------------------------------------------------------------------------
# building the objects


def geometry_of(plan, fabrication):
    """The :class:`efn_jax.ChamberGeometry` of a physical scene (``[fabrication]`` sizes)."""
    from .._design._fabrication import ChamberGeometry

    if plan.actuator is None:
        return None
    fab = fabrication or {}
    wall = fab.get("min_wall_mm")
    geometry = ChamberGeometry.from_actuator(
        plan.actuator, min_wall=None if wall is None else 1e-3 * wall
    )
    if fab.get("chamber_width_mm") is not None:
        geometry = dataclasses.replace(geometry, chamber_width_mm=fab["chamber_width_mm"])
    return geometry


def objects(spec: dict, model, reference: float, phi_max: float):
    """``(objective, measure, parametrisation)`` of a ``[design]`` table.

    Raises:
        ValueError: a value the library rejects (the caller prefixes it with ``[design]``).
    """
    from .._core._inlets import Bump
    from .._design._objectives import Eliminate, Isolate
    from .._design._parametrisations import ChannelCounts, SmoothChebyshev
    from .._design._shaping import MatchMagnitude, PeakAt
    from .._design._stroke import BoundedChebyshev, StrokeFloor

    bump = (
        None
        if spec["band"] is not None
        else Bump(jnp.asarray(1.0), jnp.asarray(spec["bump_width"]))
    )
    inviscid = spec["regime"] == "inviscid"
    kind = spec["objective"]
    measure: Any
    if kind == "isolate":
        measure = Isolate(
            spec["mode"], band=spec["band"], bump=bump, inviscid=inviscid, log=spec["log"]
        )
    elif kind == "eliminate":
        measure = Eliminate(
            spec["mode"],
            keep_stroke=spec["keep_stroke"],
            penalty=spec["penalty"],
            band=spec["band"],
            bump=bump,
            inviscid=inviscid,
        )
    elif kind == "peak_at":
        nu_star = spec["nu_star"]
        if nu_star is None:
            # The model's own resonance ω_k (Timoshenko ω_k < α_k² on a thick beam).
            basis = model.with_truncation(n_modes=max(spec["mode"], 1)).basis
            nu_star = float(basis.frequencies()[-1])
        measure = PeakAt(
            nu_star, bound=spec["resonance_bound"], X=spec["frf_X"], penalty=spec["peak_penalty"]
        )
    else:
        lo, hi = spec["band"]
        nu = np.linspace(lo, hi, spec["n_frequencies"])
        target = np.interp(nu, spec["target_nu"], spec["target_db"])
        if spec["target_reference"] == "uniform":
            from .._core._layouts import Uniform
            from .._solvers._frf import frf

            uniform = eqx.tree_at(lambda m: m.layout, model, Uniform(jnp.asarray(reference)))
            response = frf(uniform, nu, spec["frf_X"])
            H = np.asarray(response.deflection)[:, 0]
            target = target + 20.0 * np.log10(np.abs(H))
        measure = MatchMagnitude(nu, target, X=spec["frf_X"])
    measure.check(model)
    objective = measure
    if spec["stroke_floor"] is not None:
        objective = StrokeFloor(measure, spec["stroke_floor"], reference, rho=spec["stroke_rho"])
    param = spec["parametrisation"]
    parametrisation: Any
    if param == "chebyshev":
        parametrisation = SmoothChebyshev(spec["degree"], spec["normalise"])
    elif param == "segments":
        parametrisation = ChannelCounts(spec["n_segments"], spec["c_max"], spec["c_ref"])
    elif param == "bounded_chebyshev":
        if not abs(reference) < phi_max:
            raise ValueError(
                f"phi_max = {phi_max:.6g} must exceed the uniform reference density Φ_ref = "
                f"{reference:.6g} (the start Φ ≡ Φ_ref must satisfy the bound)"
            )
        parametrisation = BoundedChebyshev(spec["degree"], phi_max=phi_max, level=reference)
    else:
        parametrisation = None
    return objective, measure, parametrisation


# --------------------------------------------------------------------------------------------
# shared pieces


def _with(model, **changes):
    names = tuple(changes)
    return eqx.tree_at(
        lambda m: tuple(getattr(m, n) for n in names),
        model,
        tuple(
            jnp.asarray(v) if n in ("tau", "gain", "length_ratio") else v
            for n, v in changes.items()
        ),
    )


def _layout_table(columns: dict) -> str:
    """``X,<label>,...`` on 501 points; Φ with 12 significant digits."""
    labels = list(columns)
    values = [np.asarray(columns[k](jnp.asarray(_X_TABLE))) for k in labels]
    lines = [",".join(["X", *labels])]
    for i, x in enumerate(_X_TABLE):
        lines.append(",".join([f"{x:.6f}", *(f"{v[i]:.12g}" for v in values)]))
    return "\n".join(lines) + "\n"


def _stroke(model, reference):
    from .._design._stroke import stroke_fraction

    return float(stroke_fraction(model, reference))


def _settle_horizon(model) -> float:
    """A horizon T over which every beam mode (e^{−ζT}) and the pressure (e^{−π²T/(4τ)})
    has decayed by about e^{−33}."""
    zeta = max(float(model.zeta), 1e-3)
    return float(max(300.0, 33.0 / zeta, 14.0 * float(model.tau)))


def check_in_time(model, measure, reference) -> dict:
    """Second path for a design: leakage from an lti bump response (:func:`verify_leakage`)
    and the stroke from the settled tip of an lti step response."""
    from .._core._inlets import Step
    from .._design._objectives import Isolate, verify_leakage
    from .._solvers._response import response

    out: dict[str, Any] = {}
    if isinstance(measure, Isolate):
        out["leakage"] = verify_leakage(
            model, measure.mode, bump=measure.bump, inviscid=measure.inviscid, horizon=30.0
        )
    horizon = _settle_horizon(model)
    step = response(model, Step(jnp.asarray(1.0)), jnp.asarray([0.0, horizon]), method="lti")
    tip = float(step.tip[-1])
    out["static_tip_time_domain"] = tip
    out["static_tip_closed"] = float(model.static_deflection(1.0))
    out["stroke_time_domain"] = tip / (-float(model.gain) * reference * 0.5)
    out["horizon"] = horizon
    return out


def sine_amplitude(model, nu: float, X: float = 1.0) -> float:
    """The steady amplitude of ``D(X, T)`` under ``Sine(1, ν)`` from an lti time response
    (least squares over the last two periods, after ``9/ζ`` of settling)."""
    from .._core._inlets import Sine
    from .._solvers._response import response

    period = 2 * np.pi / nu
    settle = 9.0 / max(float(model.zeta), 1e-3)
    T = np.linspace(0.0, settle + 2 * period, 4001)
    r = response(
        model,
        Sine(jnp.asarray(1.0), jnp.asarray(nu)),
        jnp.asarray(T),
        X,
        method="lti",
        max_step=period / 200,
    )
    keep = T >= settle
    basis = np.stack([np.cos(nu * T[keep]), np.sin(nu * T[keep])], axis=1)
    coef, *_ = np.linalg.lstsq(basis, np.asarray(r.deflection)[keep, -1], rcond=None)
    return float(np.hypot(*coef))


def check_frf_in_time(model, measure) -> dict:
    """Second path for an FRF objective: lti sine amplitudes against :func:`efn_jax.frf`."""
    from .._design._shaping import MatchMagnitude, PeakAt
    from .._solvers._frf import frf

    if isinstance(measure, PeakAt):
        probes = [measure.nu_star]
    elif isinstance(measure, MatchMagnitude):
        nu = measure.nu
        probes = [float(nu[i]) for i in np.unique(np.linspace(0, nu.size - 1, 4).astype(int))]
        probes = [p for p in probes if p > 0]
    else:
        return {}
    rows = []
    for p in probes:
        closed = abs(complex(np.asarray(frf(model, p, measure.X).deflection)[0, 0]))
        timed = sine_amplitude(model, p, measure.X)
        rows.append(
            {
                "nu": p,
                "frf": closed,
                "time": timed,
                "relative_difference": abs(timed - closed) / closed,
                "frf_db": 20 * math.log10(closed),
                "time_db": 20 * math.log10(timed),
            }
        )
    return {"method": "lti sine, least squares over two periods", "points": rows}


def check_dxf(fabrication, source: str) -> None:
    """A ``[fabrication]`` that writes DXF needs ``ezdxf``: a scene error if it is missing.

    Raises:
        SceneError: one line naming the key, the value and the two ways out.
    """
    from .._design._fabrication import require_ezdxf

    if fabrication is None or "dxf" not in fabrication.get("write", ("csv", "svg", "dxf")):
        return
    try:
        require_ezdxf()
    except ImportError:
        raise SceneError(
            f"{source}: [fabrication] write: 'dxf' needs the 'ezdxf' package, which is not "
            "installed: pip install 'efn_jax[cad]' (or pip install ezdxf), or leave 'dxf' out "
            "of write (e.g. write = ['csv', 'svg'])"
        ) from None


def fabricate(run, study, layout, model, label: str, suffix: str) -> dict:
    """Build ``layout`` as chambers: write its table/drawings, report the loss and round trip.

    Args:
        run: the :class:`efn_jax._files.RunFolder`.
        study: the :class:`Study` (geometry, measure, reference, ``[fabrication]``).
        layout: the continuous design; model: its model (τ, ζ, K, N, M).
        label: the design's name in summary.json; suffix: appended to ``chambers``.

    Returns:
        The report: pattern summary, ``fabrication_loss``, round trip and time-domain checks.
    """
    from .._design._fabrication import chamber_pattern, fabrication_loss, read_chamber_table

    fab, geometry = study.fabrication, study.geometry
    assert fab is not None and geometry is not None
    check_dxf(fab, study.source)
    own = round(geometry.chambers_per_unit_phi * float(layout.arc_length(1.0)))
    if fab["n_chambers"] == "auto":
        n = max(1, min(own, geometry.max_chambers))
    else:
        n = int(fab["n_chambers"])
    try:
        pattern = chamber_pattern(layout, geometry, n_chambers=n)
    except ValueError as err:
        raise _files.OutputError(
            f"{study.source}: [fabrication] n_chambers: {str(err).splitlines()[0]}"
        ) from None
    refinement = None
    if fab.get("refine_steps", 0) > 0:
        # Fabrication-aware refinement: the chamber positions re-optimised for the design's
        # own objective (a peak_at bound tightened by refine_margin, so that the built design
        # keeps it), from the quantile placement; the built layout is what is reported.
        from .._design._fabrication import refine_pattern
        from .._design._shaping import PeakAt

        aim = study.measure
        if isinstance(aim, PeakAt):
            aim = PeakAt(
                aim.nu_star,
                bound=aim.bound * (1.0 - fab["refine_margin"]),
                others=aim.others,
                X=aim.X,
                penalty=aim.penalty,
            ).check(model)
        placed = pattern
        pattern, refinement = refine_pattern(aim, model, placed, steps=fab["refine_steps"])
        placed_model = eqx.tree_at(lambda m: m.layout, model, placed.layout())
        refinement["placed"] = (
            study.measure.report(placed_model) if hasattr(study.measure, "report") else {}
        )
        refinement["placed"]["objective"] = float(study.measure(placed_model))
        refinement["placed"]["stroke_vs_uniform"] = _stroke(placed_model, study.reference)
        refinement["aim"] = aim.describe() if hasattr(aim, "describe") else None
        _say(
            f"  refined the chamber positions: objective {refinement['objective_initial']:.4g} → "
            f"{refinement['objective_final']:.4g} in {refinement['steps']} steps "
            f"(moves ≤ {refinement['max_move_mm']:.3g} mm)"
        )
    stem = f"chambers{suffix}"
    names = []
    text = pattern.table()
    for kind in fab["write"]:
        if kind == "csv":
            data = text
        elif kind == "svg":
            data = '<?xml version="1.0" encoding="UTF-8"?>\n' + pattern.svg()
        else:
            data = pattern.dxf()
        run.write(f"{stem}.{kind}", data)
        names.append(f"{stem}.{kind}")
    loss = fabrication_loss(study.measure, model, layout, pattern)
    # Round trip: the table as written, read back, is the layout that is reported.
    back = read_chamber_table(text)
    rebuilt = eqx.tree_at(lambda m: m.layout, model, back.layout())
    report = study.measure.report(rebuilt) if hasattr(study.measure, "report") else {}
    trip = {
        "static_tip_difference": abs(
            float(rebuilt.static_deflection(1.0)) - loss["buildable"]["static_tip"]
        )
    }
    if "leakage" in report:
        trip["leakage_difference"] = abs(report["leakage"] - loss["buildable"]["leakage"])
    for name in ("amplitude_at_target", "worst_ratio", "rms_error_db"):
        if name in report:
            trip[f"{name}_difference"] = abs(report[name] - loss["buildable"][name])
    out: dict[str, Any] = {
        "label": label,
        "files": names,
        "n_chambers": n,
        "own_budget_chambers": own,
        "capped_to_fit": bool(fab["n_chambers"] == "auto" and own > geometry.max_chambers),
        "loss": loss,
        "round_trip": trip,
    }
    if refinement is not None:
        out["refinement"] = refinement
    built = loss["buildable"]
    if built.get("bound_met") is False:
        out["warning"] = (
            f"the built design {label} violates the resonance bound: worst other resonance "
            f"{built['worst_ratio']:.4g} of |H(ν*)| > {study.measure.bound:g}"
        )
        _say("  WARNING: " + out["warning"])
    if study.spec["verify"]:
        out["time_domain"] = check_in_time(rebuilt, study.measure, study.reference)
        from .._design._shaping import PeakAt

        if isinstance(study.measure, PeakAt):
            # |H| of the built design from lti sine responses at ν* and at its worst resonance
            ratios = np.asarray(built["resonance_amplitudes"]) / built["amplitude_at_target"]
            worst = study.measure._nu[1 + int(np.argmax(ratios))]
            points = []
            for nu in (study.measure.nu_star, float(worst)):
                closed = abs(complex(np.asarray(frf_tip(rebuilt, nu, study.measure.X))))
                timed = sine_amplitude(rebuilt, nu, study.measure.X)
                points.append(
                    {
                        "nu": nu,
                        "frf": closed,
                        "time": timed,
                        "relative_difference": abs(timed - closed) / closed,
                    }
                )
            out["time_domain"]["sine"] = points
            out["time_domain"]["worst_ratio_time"] = points[1]["time"] / points[0]["time"]
    return out


def frf_tip(model, nu: float, X: float = 1.0):
    """``H(X, ν)`` (complex) of a one-network model from :func:`efn_jax.frf`."""
    from .._solvers._frf import frf

    return np.asarray(frf(model, nu, X).deflection)[0, 0]


def fabricate_networks(run, study, models, measures) -> dict:
    """Build several networks' layouts as one interleaved chamber pattern (one beam).

    The chambers are placed jointly (:func:`efn_jax.joint_chamber_pattern`, budgets from
    :func:`efn_jax.joint_budget`: the shared density bound Φ_max), written as one table with a
    ``network`` column (``chambers.csv``), an SVG and a DXF with layers per network; each
    network's continuous layout (scaled to its chamber budget) and its buildable layout are
    evaluated by its own measure (cross-leakage: the leakage of its inlet into the other
    modes), the table is read back, and the built networks are re-simulated in time.

    Args:
        run: the :class:`efn_jax._files.RunFolder`.
        study: the :class:`Study`; models, measures: one per network (layouts as designed, with
            the sign of their side).

    Returns:
        The report (``budget``, ``pattern``, ``per_network`` losses, ``round_trip``,
        ``time_domain``), as in ``summary.json``'s ``fabrication``.
    """
    from .._design._fabrication import (
        fabrication_loss,
        joint_budget,
        joint_chamber_pattern,
        read_chamber_table,
    )

    fab, geometry = study.fabrication, study.geometry
    assert fab is not None and geometry is not None
    check_dxf(fab, study.source)
    layouts = [m.layout for m in models]
    try:
        budget = joint_budget(layouts, geometry)
        pattern = joint_chamber_pattern(layouts, geometry, budget["n_chambers"])
    except ValueError as err:
        raise _files.OutputError(
            f"{study.source}: [fabrication]: {str(err).splitlines()[0]}"
        ) from None
    text = pattern.table()
    names = []
    for kind in fab["write"]:
        if kind == "csv":
            data = text
        elif kind == "svg":
            data = '<?xml version="1.0" encoding="UTF-8"?>\n' + pattern.svg()
        else:
            data = pattern.dxf()
        run.write(f"chambers.{kind}", data)
        names.append(f"chambers.{kind}")
    back = read_chamber_table(text)
    rows, trip, timed = [], [], []
    for i, (model, measure) in enumerate(zip(models, measures), start=1):
        mine = pattern.of_network(i)
        loss = fabrication_loss(measure, model, model.layout, mine)
        rebuilt = eqx.tree_at(lambda m: m.layout, model, back.layout(network=i))
        report = measure.report(rebuilt)
        trip.append(
            {
                "network": i,
                "leakage_difference": abs(report["leakage"] - loss["buildable"]["leakage"]),
                "static_tip_difference": abs(
                    float(rebuilt.static_deflection(1.0)) - loss["buildable"]["static_tip"]
                ),
            }
        )
        rows.append({"network": i, "mode": measure.mode, "n_chambers": mine.n_chambers, **loss})
        if study.spec["verify"]:
            timed.append(check_in_time(rebuilt, measure, study.reference))
    out: dict[str, Any] = {
        "label": "networks",
        "files": names,
        "budget": budget,
        "pattern": pattern.summary(),
        "per_network": rows,
        "round_trip": trip,
    }
    if timed:
        out["time_domain"] = timed
    return out


def _network_fabrication_numbers(built: dict) -> dict:
    return {
        "n_chambers": [r["n_chambers"] for r in built["per_network"]],
        "cross_leakage_continuous": [r["continuous"]["leakage"] for r in built["per_network"]],
        "cross_leakage_buildable": [r["buildable"]["leakage"] for r in built["per_network"]],
        "stroke_continuous": [r["continuous"]["stroke_vs_uniform"] for r in built["per_network"]],
        "stroke_buildable": [r["buildable"]["stroke_vs_uniform"] for r in built["per_network"]],
        "round_trip_max_difference": max(
            max(t["leakage_difference"], t["static_tip_difference"]) for t in built["round_trip"]
        ),
    }


def _fabrication_numbers(reports: list) -> dict:
    keys = {}
    for r in reports:
        loss = r["loss"]
        row = {
            "n_chambers": r["n_chambers"],
            "stroke_continuous": loss["continuous"]["stroke_vs_uniform"],
            "stroke_buildable": loss["buildable"]["stroke_vs_uniform"],
        }
        if "leakage" in loss["buildable"]:
            row["leakage_continuous"] = loss["continuous"]["leakage"]
            row["leakage_buildable"] = loss["buildable"]["leakage"]
            row["leakage_ratio"] = loss.get("leakage_ratio")
        else:
            row["objective_continuous"] = loss["continuous"]["objective"]
            row["objective_buildable"] = loss["buildable"]["objective"]
        if "worst_ratio" in loss["buildable"]:
            for name in ("amplitude_at_target", "worst_ratio", "bound_met"):
                row[f"{name}_continuous"] = loss["continuous"][name]
                row[f"{name}_buildable"] = loss["buildable"][name]
        if "refinement" in r:
            placed = r["refinement"]["placed"]
            row["refined"] = True
            for name in ("objective", "worst_ratio", "amplitude_at_target", "leakage"):
                if name in placed:
                    row[f"{name}_placed"] = placed[name]
        if "warning" in r:
            row["warning"] = r["warning"]
        keys[r["label"]] = row
    return keys


def _say(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def _base_summary(study, kind) -> dict:
    import jax

    return {
        "kind": kind,
        "efn_jax_version": package_version(),
        "scene": str(study.source),
        "objective": study.objective.describe()
        if hasattr(study.objective, "describe")
        else "callable",
        "zeta": float(study.model.zeta),
        "tau": float(study.model.tau),
        "gain": float(study.model.gain),
        "n_modes": study.model.n_modes,
        "n_pressure_modes": study.model.n_pressure_modes,
        **describe_beam(study.model),
        "stroke_reference_phi": study.reference,
        "phi_max": study.phi_max,
        "geometry": None if study.geometry is None else study.geometry.as_dict(),
        "jax_version": jax.__version__,
        "device": str(jax.devices()[0]),
    }


# --------------------------------------------------------------------------------------------
# one design (isolate/eliminate/peak_at/match_magnitude, stroke floor, or a fixed layout)


def run_single(run, study: Study, resume: bool) -> dict:
    """One optimisation through :func:`efn_jax.design` (or a fixed layout), then the FRF and
    stroke checks and the drawings. Returns the summary (also staged as summary.json)."""
    from .._design._objectives import Isolate
    from .._design._optimise import _model_for, design
    from .._design._parametrisations import ChannelCounts
    from .._design._stroke import StrokeFloor, mode_isolating_reference
    from .._io import _plot

    spec = study.spec
    t0 = time.perf_counter()
    if study.parametrisation is None:  # fixed: the scene's [layout] as given
        model = study.model
        summary = _base_summary(study, "fixed")
        summary["final"] = study.measure.report(model) if hasattr(study.measure, "report") else {}
        summary["final"]["objective"] = float(study.measure(model))
        summary["final"]["stroke_vs_uniform"] = _stroke(model, study.reference)
        summary["layout"] = {"layout": type(model.layout).__name__}
        if spec["verify"] and isinstance(study.measure, Isolate):
            summary["verification"] = check_in_time(model, study.measure, study.reference)
        run.write("layout.csv", _layout_table({"Phi": model.layout}))
        if spec["figures"]:
            fig = _plot.plot_layout(model.layout, title=f"{study.plan.name}: layout")
            run.write("layout.png", _plot.png_bytes(fig))
        layout = model.layout
    else:
        result = design(
            study.objective,
            study.model,
            study.parametrisation,
            spec["start"],
            out_dir=run,
            resume=resume,
            verify=spec["verify"] and isinstance(study.objective, Isolate),
            figures=spec["figures"],
            **_optimiser_options(spec),
            checkpoint_every=spec["checkpoint_every"],
            fingerprint=study.fingerprint,
        )
        if result.status == "interrupted":
            raise KeyboardInterrupt
        summary = dict(result.summary)
        summary["kind"] = "design"
        model = result.model
        layout = result.layout
        if isinstance(study.parametrisation, ChannelCounts):
            layout = study.parametrisation.rounded_layout(result.params)
            model = _model_for(
                study.model, study.parametrisation, spec["budget"], result.params, layout=layout
            )  # the rounded design (τ per the budget)
        if spec["parametrisation"] == "bounded_chebyshev" or isinstance(
            study.objective, StrokeFloor
        ):
            summary["final"]["stroke_vs_uniform"] = _stroke(model, study.reference)
        if isinstance(study.objective, StrokeFloor):
            summary["stroke_floor"] = {
                "floor": study.objective.floor,
                "rho": study.objective.rho,
                "stroke": _stroke(model, study.reference),
                "measure_final": study.measure.report(model),
            }
            if isinstance(study.measure, Isolate):
                if study.spec["parametrisation"] == "bounded_chebyshev":
                    summary["mode_isolating_reference"] = mode_isolating_reference(
                        study.measure,
                        study.model,
                        study.measure.mode,
                        study.phi_max,
                        study.reference,
                    )
                if spec["verify"]:
                    summary["verification"] = check_in_time(model, study.measure, study.reference)
        if spec["objective"] in ("peak_at", "match_magnitude"):
            from .._core._layouts import Uniform

            uniform = eqx.tree_at(
                lambda m: m.layout, study.model, Uniform(jnp.asarray(study.reference))
            )
            summary["uniform"] = study.measure.report(uniform)
            if spec["verify"]:
                summary["verification"] = check_frf_in_time(model, study.measure)
    summary["stroke_reference_phi"] = study.reference
    summary["phi_max"] = study.phi_max
    if study.plan.actuator is not None:
        # A design is made per unit pressure: where its static shape leaves linear theory.
        from .._analysis._validity import linear_range

        summary["linear_range"] = linear_range(model, study.plan.actuator)
    if study.fabrication is not None:
        built = fabricate(run, study, layout, model, "design", "")
        summary["fabrication"] = [built]
        summary["key_numbers"] = {"fabrication": _fabrication_numbers([built])}
    summary["wall_s"] = time.perf_counter() - t0
    return summary


# --------------------------------------------------------------------------------------------
# fronts


def _label(tau: float) -> str:
    return f"tau={tau:g}"


def _point_record(p) -> dict:
    return {
        "floor": p.floor,
        "stroke": p.stroke,
        "leakage": p.leakage,
        "steps": p.steps,
        "multiplier": p.multiplier,
        "params": [float(v) for v in np.asarray(p.params)],
    }


def _point_from(record: dict, parametrisation):
    from .._design._stroke import FrontPoint

    theta = jnp.asarray(record["params"], dtype=float)
    return FrontPoint(
        float(record["floor"]),
        float(record["stroke"]),
        float(record["leakage"]),
        theta,
        parametrisation.constrain(theta),
        int(record["steps"]),
        float(record["multiplier"]),
    )


def _load_front_checkpoint(run, fingerprint) -> dict:
    path = run.out / FRONT_CHECKPOINT
    redo = "delete it, or start again without --resume (with --force)"
    if not path.is_file():
        raise _files.CheckpointError(f"{path}: not found, cannot resume; {redo}")
    try:
        record = json.loads(path.read_text("utf-8"))
        fronts = record["fronts"]
        if not isinstance(fronts, dict):
            raise TypeError
        for points in fronts.values():
            for p in points:
                [float(p[k]) for k in ("floor", "stroke", "leakage", "multiplier")]
                [float(v) for v in p["params"]]
    except (OSError, ValueError, KeyError, TypeError):
        raise _files.CheckpointError(
            f"{path}: unreadable (truncated, empty or not written by efn-jax); {redo}"
        ) from None
    stored = record.get("scene_hash")
    if stored is not None and stored != fingerprint:
        raise _files.CheckpointError(
            f"{path}: written for a different scene (scene hash {str(stored)[:12]}, now "
            f"{fingerprint[:12]}); a changed [design], [front] or model cannot continue this "
            "run: start again without --resume (with --force), or restore the scene"
        )
    return fronts


def run_front(run, study: Study, resume: bool) -> dict:
    """Trace one front per τ by continuation, checkpointing after every point."""
    from .._core._layouts import Uniform
    from .._design._stroke import (
        front_envelope,
        front_figure,
        front_table,
        mode_isolating_reference,
        trace_front,
    )
    from .._io import _plot

    front, spec = study.front, study.spec
    assert front is not None
    floors = [float(f) for f in front["floors"]]
    taus = [float(t) for t in (front.get("taus") or [float(study.model.tau)])]
    report_at = front.get("report_at")
    if report_at is None:
        report_at = [f for f in (0.1, 0.3, 1.0) if f in floors]
    measure, param = study.measure, study.parametrisation
    done: dict = _load_front_checkpoint(run, study.fingerprint) if resume else {}
    t_start = time.perf_counter()

    def save(status):
        record = {"scene_hash": study.fingerprint, "status": status, "fronts": done}
        run.write_live(FRONT_CHECKPOINT, _files.json_text(record))

    fronts: dict = {}
    for tau in taus:
        label = _label(tau)
        base = _with(study.model, tau=tau)
        records = done.setdefault(label, [])[: len(floors)]
        done[label] = records
        left = floors[len(records) :]
        t0 = time.perf_counter()
        if left:
            start: Any = spec["start"]
            if records and front["warm_start"]:
                start = jnp.asarray(records[-1]["params"], dtype=float)
            _say(
                f"  front {label}: {len(left)} of {len(floors)} floors to trace"
                + (" (resumed)" if records else "")
            )

            def checkpoint(index, point, label=label, t0=t0):
                done[label].append(_point_record(point))
                save("running")
                _say(
                    f"  front {label}: floor {point.floor:.4g} → stroke {point.stroke:.4f}, "
                    f"leakage {point.leakage:.4e} ({point.steps} steps, "
                    f"{time.perf_counter() - t0:.1f} s)"
                )

            trace_front(
                measure,
                base,
                param,
                left,
                reference=study.reference,
                start=start,
                rho=front["rho"],
                rounds=front["rounds"],
                steps=front["steps"],
                constraint=front["constraint"],
                warm_start=front["warm_start"],
                callback=checkpoint,
            )
        points = [_point_from(r, param) for r in done[label]]
        for i, p in enumerate(points):  # dominance over the whole front (resumed or not)
            p.dominated = any(q.stroke >= p.stroke and q.leakage <= p.leakage for q in points[:i])
        fronts[label] = points
    save("complete")

    summary = _base_summary(study, "front")
    summary["floors"], summary["taus"], summary["report_at"] = floors, taus, report_at
    summary["front"] = {k: v for k, v in front.items()}
    references, per_tau, key_numbers, builds = {}, {}, {}, []
    fab_floors = None
    if study.fabrication is not None:
        fab_floors = study.fabrication.get("floors") or report_at
    for tau in taus:
        label = _label(tau)
        base = _with(study.model, tau=tau)
        points = fronts[label]
        ref = mode_isolating_reference(measure, base, measure.mode, study.phi_max, study.reference)
        references[label] = (ref["max_stroke"], ref["leakage"])
        uniform = eqx.tree_at(lambda m: m.layout, base, Uniform(jnp.asarray(study.reference)))
        rows = {}
        envelope = front_envelope(points)
        for floor in report_at:
            i = next(
                i for i, q in enumerate(points) if abs(q.floor - floor) <= 1e-12 * max(1.0, floor)
            )
            own, (_, j) = points[i], envelope[i]
            # The row reports the envelope's design at this floor (the least leakage of any
            # traced design with at least this stroke; the point's own unless it is dominated).
            p = points[j] if j >= 0 else own
            row: dict[str, Any] = {
                "floor": own.floor,
                "stroke": p.stroke,
                "leakage": p.leakage,
                "design_floor": p.floor,
                "traced": {
                    "stroke": own.stroke,
                    "leakage": own.leakage,
                    "dominated": own.dominated,
                },
                "dominated": own.dominated,
                "psi_at_equal_stroke": ref["leakage"] if p.stroke <= ref["max_stroke"] else None,
            }
            if row["psi_at_equal_stroke"] is not None:
                row["psi_over_design"] = ref["leakage"] / p.leakage
            if spec["verify"]:
                model = eqx.tree_at(lambda m: m.layout, base, p.layout)
                row["time_domain"] = check_in_time(model, measure, study.reference)
            rows[f"{floor:g}"] = row
        per_tau[label] = {
            "tau": tau,
            "points": [{**_point_record(p), "dominated": p.dominated} for p in points],
            "report": rows,
            "mode_isolating_reference": ref,
            "uniform_leakage": float(eqx.filter_jit(lambda m: measure.leakage(m))(uniform)),
        }
        key_numbers[label] = {k: v["leakage"] for k, v in rows.items()}
        key_numbers[label]["psi_at_density_bound"] = ref["leakage"]
        key_numbers[label]["psi_max_stroke"] = ref["max_stroke"]
        key_numbers[label]["uniform"] = per_tau[label]["uniform_leakage"]
        if fab_floors is not None:
            for floor in fab_floors:  # the envelope's design at the floor (as reported)
                i = next(
                    i
                    for i, q in enumerate(points)
                    if abs(q.floor - floor) <= 1e-12 * max(1.0, floor)
                )
                p = points[envelope[i][1]] if envelope[i][1] >= 0 else points[i]
                tag = f"{label}_floor={floor:g}"
                builds.append(
                    fabricate(run, study, p.layout, base, tag, f"_tau{tau:g}_floor{floor:g}")
                )
    summary["fronts"] = per_tau
    summary["key_numbers"] = {
        "leakage_at_stroke": key_numbers,
        "leakage_at_stroke_is": (
            "the non-dominated envelope: at each floor the least leakage of any traced design "
            "whose stroke is at least that floor (within 1 %); front.csv's envelope_leakage"
        ),
    }
    if builds:
        summary["fabrication"] = builds
        summary["key_numbers"]["fabrication"] = _fabrication_numbers(builds)
    run.write("front.csv", front_table(fronts))
    columns = {
        f"Phi({label},floor={p.floor:g})": p.layout for label, ps in fronts.items() for p in ps
    }
    run.write("front_layouts.csv", _layout_table(columns))
    run.write_json(
        "front_layouts.json",
        {
            label: [{"floor": p.floor, **param.describe(p.params)} for p in points]
            for label, points in fronts.items()
        },
    )
    if spec["figures"]:
        fig = front_figure(fronts, references, mode=measure.mode)
        run.write("front.png", _plot.png_bytes(fig))
    summary["wall_s"] = time.perf_counter() - t_start
    return summary


# --------------------------------------------------------------------------------------------
# several networks


def run_networks(run, study: Study, resume: bool) -> dict:
    """Design (or take) each network's layout, then the cross-leakage and time-domain checks."""
    from .._design._fabrication import ScaledLayout
    from .._design._networks import Networks, network_energies, network_frf, network_response
    from .._design._objectives import Isolate, verify_leakage
    from .._design._optimise import optimise
    from .._io import _plot
    from .._solvers._response import response
    from . import _scene

    spec = study.spec
    assert study.networks is not None
    t_start = time.perf_counter()
    models, measures, inlets, reports = [], [], [], []
    bump = (
        None
        if spec["band"] is not None
        else Bump(jnp.asarray(1.0), jnp.asarray(spec["bump_width"]))
    )
    inviscid = spec["regime"] == "inviscid"
    for i, net in enumerate(study.networks, start=1):
        where = f"[[network]] {i}"
        changes: dict[str, Any] = {}
        if net.get("tau") is not None:
            changes["tau"] = net["tau"]
        if net.get("gain") is not None:
            changes["gain"] = net["gain"]
        if net.get("length_ratio") is not None:
            changes["length_ratio"] = float(net["length_ratio"])
        base = _with(study.model, **changes) if changes else study.model
        measure = Isolate(
            net["mode"], band=spec["band"], bump=bump, inviscid=inviscid, log=spec["log"]
        )
        try:
            measure.check(base)
            inlet = _scene.build_inlet(
                net["inlet"], study.source, study.plan.actuator, f"{where}: [inlet]"
            )
        except ValueError as err:
            raise _scene._prefix(study.source, where, err) from None
        entry: dict[str, Any] = {
            "mode": net["mode"],
            "tau": float(base.tau),
            "length_ratio": float(base.length_ratio),
            "side": net["side"],
        }
        if "layout" in net:
            try:
                layout = _scene._layout(net["layout"], study.plan.actuator)
            except (ValueError, TypeError) as err:
                raise _scene._prefix(study.source, f"{where}: [layout]", err) from None
            if layout is None:
                layout = Uniform(jnp.asarray(study.reference))
            entry["designed"] = False
        else:
            prefix = f"network{i}_"
            mine = resume and (run.out / f"{prefix}checkpoint.eqx").is_file()
            _say(f"  network {i}: isolate mode {net['mode']}" + (" (resumed)" if mine else ""))
            result = optimise(
                measure,
                base,
                study.parametrisation,
                net.get("start") or spec["start"],
                **_optimiser_options(spec),
                out_dir=run,
                checkpoint_every=spec["checkpoint_every"],
                resume=mine,
                fingerprint=study.fingerprint,
                checkpoint_prefix=prefix,
            )
            if result.status == "interrupted":
                raise KeyboardInterrupt
            layout = result.layout
            entry.update(
                designed=True,
                status=result.status,
                steps=result.steps,
                objective_final=result.history[-1] if result.history else None,
                layout=study.parametrisation.describe(result.params),
            )
        if net["side"] == "far":
            layout = ScaledLayout(layout, jnp.asarray(-1.0))
        model = eqx.tree_at(lambda m: m.layout, base, layout)
        entry["report"] = measure.report(model)
        entry["static_tip"] = float(model.static_deflection(1.0))
        entry["inlet"] = dict(net["inlet"])
        models.append(model)
        measures.append(measure)
        inlets.append(inlet)
        reports.append(entry)
    nets = Networks(models)
    E = network_energies(nets, measures)
    cross = []
    for i, q in enumerate(measures):
        k = q.mode - 1
        cross.append(float((E[i].sum() - E[i, k]) / E[i, k]))
    summary = _base_summary(study, "networks")
    summary["networks"] = reports
    summary["energies"] = E.tolist()
    summary["cross_leakage"] = cross
    summary["key_numbers"] = {"cross_leakage": cross}
    if spec["verify"]:
        summary["time_domain_leakage"] = [
            verify_leakage(m, q.mode, bump=q.bump, inviscid=q.inviscid, horizon=30.0)
            for m, q in zip(models, measures)
        ]
        # Superposition in time: every inlet at once (lti) against the sum of the
        # single-network closed-form responses.
        T = jnp.linspace(0.0, 10.0, 201)
        if all(u.is_exponential for u in inlets):
            # The hold must resolve every inlet: 200 steps per period of a sine, 40 per rise
            # time of a smoothed step, and at most 0.01.
            steps = [0.01]
            for u in inlets:
                if isinstance(u, Sine) and float(u.frequency) > 0:
                    steps.append(2 * math.pi / float(u.frequency) / 200)
                elif isinstance(u, SmoothedStep):
                    steps.append(float(u.delta) / 40)
            both = network_response(nets, inlets, T, method="lti", max_step=min(steps))
            summed = sum(
                np.asarray(response(m, u, T, method="closed").tip) for m, u in zip(models, inlets)
            )
            summary["superposition"] = {
                "T": [0.0, 10.0, 201],
                "max_abs_difference": float(np.max(np.abs(np.asarray(both.tip) - summed))),
                "scale": float(np.max(np.abs(summed))),
                "max_step": min(steps),
                "how": "lti response of all inlets together vs the sum of closed-form "
                "single-network responses",
            }
    run.write(
        "network_layouts.csv",
        _layout_table({f"Phi{i}": m.layout for i, m in enumerate(models, start=1)}),
    )
    if study.fabrication is not None:
        built = fabricate_networks(run, study, models, measures)
        summary["fabrication"] = [built]
        summary["key_numbers"]["fabrication"] = _network_fabrication_numbers(built)
    if spec["figures"]:
        resonances = np.asarray(study.model.basis.frequencies(), float)  # the model's own ω_n
        top = float(resonances[-1])
        nu = np.geomspace(0.3, min(300.0, 0.9 * top), 300)
        H = np.asarray(network_frf(nets, nu).tip)
        curves = {f"inlet {i + 1} (mode {q.mode})": H[:, i] for i, q in enumerate(measures)}
        fig = _plot.plot_frf(nu, curves, title="tip FRF per inlet", resonances=resonances[:8])
        run.write("network_frf.png", _plot.png_bytes(fig))
    summary["wall_s"] = time.perf_counter() - t_start
    return summary


# --------------------------------------------------------------------------------------------
# entry points


def run_study(run, study: Study, resume: bool) -> dict:
    """Run a study into an open :class:`efn_jax._files.RunFolder`; returns its summary."""
    if study.kind == "front":
        return run_front(run, study, resume)
    if study.kind == "networks":
        return run_networks(run, study, resume)
    return run_single(run, study, resume)


def _g(value) -> str:
    return "—" if value is None else f"{value:.3g}"


def headline(summary: dict) -> list[str]:
    """The lines ``efn-jax design`` prints for a study's summary."""
    kind = summary.get("kind", "design")
    lines = []
    if kind == "front":
        for label, row in summary["key_numbers"]["leakage_at_stroke"].items():
            parts = ", ".join(
                f"{k} stroke {_g(v)}" for k, v in row.items() if k.replace(".", "").isdigit()
            )
            lines.append(
                f"  {label}: leakage at {parts}; Ψ'' at the bound {_g(row['psi_at_density_bound'])}"
                f" (stroke ≤ {_g(row['psi_max_stroke'])}), uniform {_g(row['uniform'])}"
            )
    elif kind == "networks":
        lines.append(
            "  cross-leakage per inlet: " + ", ".join(_g(v) for v in summary["cross_leakage"])
        )
    elif kind == "fixed":
        values = ", ".join(
            f"{k} {v:.3g}" for k, v in summary["final"].items() if isinstance(v, int | float)
        )
        lines.append(f"  layout as given: {values}")
    for point in summary.get("verification", {}).get("points", []):
        lines.append(
            f"  |H(ν = {point['nu']:.4g})| from an lti sine response: {point['time']:.6g} "
            f"(FRF {point['frf']:.6g}, relative difference {point['relative_difference']:.1e})"
        )
    fab_rows = summary.get("key_numbers", {}).get("fabrication", {})
    if kind == "networks" and fab_rows:
        lines.append(
            f"  built networks: {fab_rows['n_chambers']} chambers, cross-leakage "
            + ", ".join(
                f"{_g(a)} → {_g(b)}"
                for a, b in zip(
                    fab_rows["cross_leakage_continuous"], fab_rows["cross_leakage_buildable"]
                )
            )
            + ", stroke "
            + ", ".join(
                f"{_g(a)} → {_g(b)}"
                for a, b in zip(fab_rows["stroke_continuous"], fab_rows["stroke_buildable"])
            )
        )
        fab_rows = {}
    for label, row in fab_rows.items():
        if "leakage_buildable" in row:
            lines.append(
                f"  built {label}: {row['n_chambers']} chambers, leakage "
                f"{_g(row['leakage_continuous'])} → {_g(row['leakage_buildable'])}, stroke "
                f"{_g(row['stroke_continuous'])} → {_g(row['stroke_buildable'])}"
            )
        else:
            text = (
                f"  built {label}: {row['n_chambers']} chambers, objective "
                f"{_g(row['objective_continuous'])} → {_g(row['objective_buildable'])}"
            )
            if "worst_ratio_buildable" in row:
                text += (
                    f", worst other resonance {_g(row['worst_ratio_continuous'])} → "
                    f"{_g(row['worst_ratio_buildable'])} of |H(ν*)|"
                )
            lines.append(text)
        if "warning" in row:
            lines.append(f"  WARNING: {row['warning']}")
    return lines
