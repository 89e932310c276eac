"""A design scene's drawings and fronts as files: chamber patterns, their losses, fronts.

:func:`fabricate` builds a design as chambers (:func:`efn_jax.chamber_pattern`, optionally
refined by :func:`efn_jax.refine_pattern`), writes its table and drawings through the run's
folder (:mod:`efn_jax._io._chamber_files` formats them), reports what building costs
(:func:`efn_jax.fabrication_loss`) and reads the table back (the round trip); with several
networks, :func:`fabricate_networks` places them jointly on one beam. :func:`write_front`
writes a front's table.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from .._io import _chamber_files, _files
from ._study_checks import check_dxf
from ._study_time import check_in_time, frf_tip, sine_amplitude, stroke_of

__all__ = [
    "fabricate",
    "fabricate_networks",
    "fabrication_numbers",
    "network_fabrication_numbers",
    "write_front",
    "write_pattern",
]


def say(text: str) -> None:
    """A line on stderr (what a study run tells while it runs)."""
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


def write_front(path, fronts: dict) -> Path:
    """Write fronts ``{label: [FrontPoint, ...]}`` as CSV (:func:`efn_jax._design._stroke.front_table`),
    atomically."""
    from .._design._stroke import front_table

    return _files.write_atomic(Path(path), front_table(fronts))


def write_pattern(run, pattern, kinds, stem: str) -> tuple[list[str], str]:
    """Stage ``<stem>.<kind>`` for each kind (``csv``, ``svg``, ``dxf``) in the run folder;
    returns the names and the table's text."""
    names = []
    for kind in kinds:
        run.write(f"{stem}.{kind}", _chamber_files.file_text(pattern, kind))
        names.append(f"{stem}.{kind}")
    return names, _chamber_files.table_text(pattern)


def _pattern(study, layout):
    """The chamber pattern of a continuous layout (``[fabrication] n_chambers``: ``"auto"``,
    the layout's own budget capped to what fits), with that budget and the count."""
    from .._design._placement import chamber_pattern

    fab, geometry = study.fabrication, study.geometry
    own = round(geometry.chambers_per_unit_phi * float(layout.arc_length(1.0)))
    n = (
        max(1, min(own, geometry.max_chambers))
        if fab["n_chambers"] == "auto"
        else int(fab["n_chambers"])
    )
    try:
        pattern = chamber_pattern(layout, geometry, n_chambers=n)
    except ValueError as err:
        raise _files.OutputError(
            f"{study.source}: [fabrication] n_chambers: {str(err).splitlines()[0]}"
        ) from None
    return pattern, own, n


def _refine(study, model, placed):
    """Fabrication-aware refinement: the chamber positions re-optimised for the design's own
    objective (a peak_at bound tightened by refine_margin, so that the built design keeps it),
    from the quantile placement; returns the refined pattern and its report."""
    from .._design._refine import refine_pattern
    from .._design._shaping import PeakAt

    fab = study.fabrication
    aim = study.measure
    if isinstance(aim, PeakAt):
        aim = PeakAt(
            aim.nu_star,
            bound=aim.bound * (1.0 - fab["refine_margin"]),
            others=aim.others,
            X=aim.X,
            penalty=aim.penalty,
        ).check(model)
    pattern, refinement = refine_pattern(aim, model, placed, steps=fab["refine_steps"])
    placed_model = model.replace(layout=placed.layout())
    refinement["placed"] = study.measure.report(placed_model)
    refinement["placed"]["objective"] = float(study.measure(placed_model))
    refinement["placed"]["stroke_vs_uniform"] = stroke_of(placed_model, study.reference)
    refinement["aim"] = aim.describe()
    say(
        f"  refined the chamber positions: objective {refinement['objective_initial']:.4g} → "
        f"{refinement['objective_final']:.4g} in {refinement['steps']} steps "
        f"(moves ≤ {refinement['max_move_mm']:.3g} mm)"
    )
    return pattern, refinement


def _round_trip(measure, rebuilt, built) -> dict:
    """The table read back against the built layout's report: the differences (0 expected)."""
    report = measure.report(rebuilt)
    trip = {
        "static_tip_difference": abs(float(rebuilt.static_deflection(1.0)) - built["static_tip"])
    }
    if "leakage" in report:
        trip["leakage_difference"] = abs(report["leakage"] - built["leakage"])
    for name in ("amplitude_at_target", "worst_ratio", "rms_error_db"):
        if name in report:
            trip[f"{name}_difference"] = abs(report[name] - built[name])
    return trip


def _built_in_time(study, rebuilt, built) -> dict:
    """The built design again in time; for ``peak_at`` also |H| from lti sine responses at
    ν* and at its worst resonance."""
    from .._design._shaping import PeakAt

    out = check_in_time(rebuilt, study.measure, study.reference)
    measure = study.measure
    if isinstance(measure, PeakAt):
        ratios = np.asarray(built["resonance_amplitudes"]) / built["amplitude_at_target"]
        assert measure.nu is not None  # the study's measure is checked (prepared)
        worst = measure.nu[1 + int(np.argmax(ratios))]
        points = []
        for nu in (measure.nu_star, float(worst)):
            closed = abs(complex(np.asarray(frf_tip(rebuilt, nu, measure.X))))
            timed = sine_amplitude(rebuilt, nu, measure.X)
            points.append(
                {
                    "nu": nu,
                    "frf": closed,
                    "time": timed,
                    "relative_difference": abs(timed - closed) / closed,
                }
            )
        out["sine"] = points
        out["worst_ratio_time"] = points[1]["time"] / points[0]["time"]
    return out


def fabricate(run, study, layout, model, label: str, suffix: str) -> dict:
    """Build ``layout`` as chambers: write its table/drawings, report the loss and round trip.

    Args:
        run: the :class:`efn_jax._io._files.RunFolder`.
        study: the :class:`~efn_jax._app._studies.Study` (geometry, measure, reference,
            ``[fabrication]``).
        layout: the continuous design; model: its model (τ, ζ, K, N, M).
        label: the design's name in summary.json; suffix: appended to ``chambers``.

    Returns:
        The report: pattern summary, ``fabrication_loss``, round trip and time-domain checks.
    """
    from .._design._fabrication import fabrication_loss, read_chamber_table

    fab, geometry = study.fabrication, study.geometry
    assert fab is not None and geometry is not None
    check_dxf(fab, study.source)
    pattern, own, n = _pattern(study, layout)
    refinement = None
    if fab.get("refine_steps", 0) > 0:
        pattern, refinement = _refine(study, model, pattern)
    names, text = write_pattern(run, pattern, fab["write"], f"chambers{suffix}")
    loss = fabrication_loss(study.measure, model, layout, pattern)
    # Round trip: the table as written, read back, is the layout that is reported.
    rebuilt = model.replace(layout=read_chamber_table(text).layout())
    out: dict[str, Any] = {
        "label": label,
        "files": names,
        "n_chambers": n,
        "own_budget_chambers": own,
        "capped_to_fit": bool(fab["n_chambers"] == "auto" and own > geometry.max_chambers),
        "loss": loss,
        "round_trip": _round_trip(study.measure, rebuilt, loss["buildable"]),
    }
    if refinement is not None:
        out["refinement"] = refinement
    built = loss["buildable"]
    if built.get("bound_met") is False:
        out["warning"] = (
            f"the built design {label} violates the resonance bound: worst other resonance "
            f"{built['worst_ratio']:.4g} of |H(ν*)| > {study.measure.bound:g}"
        )
        say("  WARNING: " + out["warning"])
    if study.spec["verify"]:
        out["time_domain"] = _built_in_time(study, rebuilt, built)
    return out


def fabricate_networks(run, study, models, measures) -> dict:
    """Build several networks' layouts as one interleaved chamber pattern (one beam).

    The chambers are placed jointly (:func:`efn_jax.joint_chamber_pattern`, budgets from
    :func:`efn_jax.joint_budget`: the shared density bound Φ_max), written as one table with a
    ``network`` column (``chambers.csv``), an SVG and a DXF with layers per network; each
    network's continuous layout (scaled to its chamber budget) and its buildable layout are
    evaluated by its own measure (cross-leakage: the leakage of its inlet into the other
    modes), the table is read back, and the built networks are re-simulated in time.

    Args:
        run: the :class:`efn_jax._io._files.RunFolder`.
        study: the :class:`Study`; models, measures: one per network (layouts as designed, with
            the sign of their side).

    Returns:
        The report (``budget``, ``pattern``, ``per_network`` losses, ``round_trip``,
        ``time_domain``), as in ``summary.json``'s ``fabrication``.
    """
    from .._design._fabrication import fabrication_loss, read_chamber_table
    from .._design._placement import joint_budget, joint_chamber_pattern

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
    names, text = write_pattern(run, pattern, fab["write"], "chambers")
    back = read_chamber_table(text)
    rows, trip, timed = [], [], []
    for i, (model, measure) in enumerate(zip(models, measures), start=1):
        mine = pattern.of_network(i)
        loss = fabrication_loss(measure, model, model.layout, mine)
        rebuilt = model.replace(layout=back.layout(network=i))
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


def network_fabrication_numbers(built: dict) -> dict:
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


def fabrication_numbers(reports: list) -> dict:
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
