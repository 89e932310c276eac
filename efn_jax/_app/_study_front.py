"""A ``[front]`` study: one leakage–stroke front per τ, checkpointed after every point.

Each front is :func:`efn_jax.trace_front` of the scene's isolation measure over its floors
(continuation; a ``--resume`` continues after the last finished point of the checkpoint
``front_checkpoint.json``), compared with ``Ψ_k''`` at the density bound
(:func:`efn_jax.mode_isolating_reference`); the designs at ``report_at`` are checked in time
and, with ``[fabrication]``, built. Files: ``front.csv``, ``front_layouts.csv/.json``,
``front.png`` and the chamber drawings.
"""

from __future__ import annotations

import time
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._io import _checkpoints, _design_files, _files
from ._study_files import fabricate, fabrication_numbers, say
from ._study_runs import base_summary
from ._study_time import check_in_time

__all__ = ["FRONT_CHECKPOINT", "run_front"]

#: The front's checkpoint: the finished points (θ, stroke, leakage, ...) of every τ.
FRONT_CHECKPOINT = "front_checkpoint.json"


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


def _at(points, floor) -> int:
    return next(i for i, q in enumerate(points) if abs(q.floor - floor) <= 1e-12 * max(1.0, floor))


def _trace(run, study, done, save, tau, floors):
    """The front at τ: its checkpointed points and, traced now, the floors left after them."""
    from .._design._stroke import trace_front

    front, spec = study.front, study.spec
    label = _label(tau)
    records = done.setdefault(label, [])[: len(floors)]
    done[label] = records
    left = floors[len(records) :]
    t0 = time.perf_counter()
    if left:
        start: Any = spec["start"]
        if records and front["warm_start"]:
            start = jnp.asarray(records[-1]["params"], dtype=float)
        say(
            f"  front {label}: {len(left)} of {len(floors)} floors to trace"
            + (" (resumed)" if records else "")
        )

        def checkpoint(index, point):
            done[label].append(_point_record(point))
            save("running")
            say(
                f"  front {label}: floor {point.floor:.4g} → stroke {point.stroke:.4f}, "
                f"leakage {point.leakage:.4e} ({point.steps} steps, "
                f"{time.perf_counter() - t0:.1f} s)"
            )

        trace_front(
            study.measure,
            study.model.replace(tau=tau),
            study.parametrisation,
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
    points = [_point_from(r, study.parametrisation) for r in done[label]]
    for i, p in enumerate(points):  # dominance over the whole front (resumed or not)
        p.dominated = any(q.stroke >= p.stroke and q.leakage <= p.leakage for q in points[:i])
    return points


def _row(study, base, points, envelope, ref, floor) -> dict:
    """The report of the envelope's design at a floor (the least leakage of any traced design
    with at least this stroke; the point's own unless it is dominated)."""
    i = _at(points, floor)
    own, (_, j) = points[i], envelope[i]
    p = points[j] if j >= 0 else own
    row: dict[str, Any] = {
        "floor": own.floor,
        "stroke": p.stroke,
        "leakage": p.leakage,
        "design_floor": p.floor,
        "traced": {"stroke": own.stroke, "leakage": own.leakage, "dominated": own.dominated},
        "dominated": own.dominated,
        "psi_at_equal_stroke": ref["leakage"] if p.stroke <= ref["max_stroke"] else None,
    }
    if row["psi_at_equal_stroke"] is not None:
        row["psi_over_design"] = ref["leakage"] / p.leakage
    if study.spec["verify"]:
        model = base.replace(layout=p.layout)
        row["time_domain"] = check_in_time(model, study.measure, study.reference)
    return row


def _report(run, study, tau, points, report_at, fab_floors, builds):
    """One τ's part of the summary (its points, rows, references) and its key numbers; builds
    the designs at ``fab_floors`` (appended to ``builds``)."""
    from .._core._layouts import Uniform
    from .._design._stroke import front_envelope, mode_isolating_reference

    label, measure = _label(tau), study.measure
    base = study.model.replace(tau=tau)
    ref = mode_isolating_reference(measure, base, measure.mode, study.phi_max, study.reference)
    uniform = base.replace(layout=Uniform(jnp.asarray(study.reference)))
    envelope = front_envelope(points)
    rows = {f"{floor:g}": _row(study, base, points, envelope, ref, floor) for floor in report_at}
    part = {
        "tau": tau,
        "points": [{**_point_record(p), "dominated": p.dominated} for p in points],
        "report": rows,
        "mode_isolating_reference": ref,
        "uniform_leakage": float(eqx.filter_jit(lambda m: measure.leakage(m))(uniform)),
    }
    numbers = {k: v["leakage"] for k, v in rows.items()}
    numbers["psi_at_density_bound"] = ref["leakage"]
    numbers["psi_max_stroke"] = ref["max_stroke"]
    numbers["uniform"] = part["uniform_leakage"]
    for floor in fab_floors or ():  # the envelope's design at the floor (as reported)
        i = _at(points, floor)
        p = points[envelope[i][1]] if envelope[i][1] >= 0 else points[i]
        tag = f"{label}_floor={floor:g}"
        builds.append(fabricate(run, study, p.layout, base, tag, f"_tau{tau:g}_floor{floor:g}"))
    return part, numbers, (ref["max_stroke"], ref["leakage"])


def _write_fronts(run, study, fronts, references) -> None:
    from .._design._stroke import front_table
    from .._io import _fronts, _plot

    param = study.parametrisation
    run.write("front.csv", front_table(fronts))
    columns = {
        f"Phi({label},floor={p.floor:g})": p.layout for label, ps in fronts.items() for p in ps
    }
    run.write("front_layouts.csv", _design_files.layouts_csv(columns))
    run.write_json(
        "front_layouts.json",
        {
            label: [{"floor": p.floor, **param.describe(p.params)} for p in points]
            for label, points in fronts.items()
        },
    )
    if study.spec["figures"]:
        fig = _fronts.front_figure(fronts, references, mode=study.measure.mode)
        run.write("front.png", _plot.png_bytes(fig))


def run_front(run, study, resume: bool) -> dict:
    """Trace one front per τ by continuation, checkpointing after every point."""
    front = study.front
    assert front is not None
    floors = [float(f) for f in front["floors"]]
    taus = [float(t) for t in (front.get("taus") or [float(study.model.tau)])]
    report_at = front.get("report_at")
    if report_at is None:
        report_at = [f for f in (0.1, 0.3, 1.0) if f in floors]
    path = run.out / FRONT_CHECKPOINT
    done: dict = _checkpoints.load_front_checkpoint(path, study.fingerprint) if resume else {}
    t_start = time.perf_counter()

    def save(status):
        record = {"scene_hash": study.fingerprint, "status": status, "fronts": done}
        run.write_live(FRONT_CHECKPOINT, _files.json_text(record))

    fronts = {_label(tau): _trace(run, study, done, save, tau, floors) for tau in taus}
    save("complete")
    summary = base_summary(study, "front")
    summary["floors"], summary["taus"], summary["report_at"] = floors, taus, report_at
    summary["front"] = {k: v for k, v in front.items()}
    references: dict = {}
    per_tau: dict = {}
    key_numbers: dict = {}
    builds: list = []
    fab_floors = None
    if study.fabrication is not None:
        fab_floors = study.fabrication.get("floors") or report_at
    for tau in taus:
        label = _label(tau)
        part, numbers, reference = _report(
            run, study, tau, fronts[label], report_at, fab_floors, builds
        )
        per_tau[label], key_numbers[label], references[label] = part, numbers, reference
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
        summary["key_numbers"]["fabrication"] = fabrication_numbers(builds)
    _write_fronts(run, study, fronts, references)
    summary["wall_s"] = time.perf_counter() - t_start
    return summary
