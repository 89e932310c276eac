"""Running a design study: one design (or a fixed layout), or several networks.

:func:`run_single` is one optimisation through :func:`efn_jax.design` (isolate, eliminate,
peak_at, match_magnitude, with or without a stroke floor) or a ``fixed`` layout, then its
checks in time and its drawings; :func:`run_networks` designs (or takes) each ``[[network]]``'s
layout, then the cross-leakage, the superposition in time and the joint drawings. Fronts are
:mod:`efn_jax._app._study_front`'s. Every file goes through the run's
:class:`~efn_jax._io._files.RunFolder`; nothing here computes physics: it calls the library.
"""

from __future__ import annotations

import math
import time
from typing import Any

import jax.numpy as jnp
import numpy as np

from .._core._inlets import Sine, SmoothedStep
from .._core._layouts import Uniform
from .._core._model import describe_beam
from .._io import _design_files
from .._io._provenance import package_version
from ._study_files import (
    fabricate,
    fabricate_networks,
    fabrication_numbers,
    network_fabrication_numbers,
    say,
)
from ._study_objects import design_bump, optimiser_options
from ._study_time import check_frf_in_time, check_in_time, stroke_of

__all__ = ["base_summary", "run_networks", "run_single"]


def base_summary(study, kind) -> dict:
    """What every study's summary starts with: the scene, the model and the objective."""
    import jax

    return {
        "kind": kind,
        "efn_jax_version": package_version(),
        "scene": str(study.source),
        "objective": study.objective.describe(),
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
# one design


def _fixed(run, study):
    """The scene's ``[layout]`` as given: its report, checks and layout files."""
    from .._design._objectives import Isolate
    from .._io import _plot

    model = study.model
    summary = base_summary(study, "fixed")
    summary["final"] = study.measure.report(model)
    summary["final"]["objective"] = float(study.measure(model))
    summary["final"]["stroke_vs_uniform"] = stroke_of(model, study.reference)
    summary["layout"] = {"layout": type(model.layout).__name__}
    if study.spec["verify"] and isinstance(study.measure, Isolate):
        summary["verification"] = check_in_time(model, study.measure, study.reference)
    run.write("layout.csv", _design_files.layouts_csv({"Phi": model.layout}))
    if study.spec["figures"]:
        fig = _plot.plot_layout(model.layout, title=f"{study.plan.name}: layout")
        run.write("layout.png", _plot.png_bytes(fig))
    return summary, model, model.layout


def _stroke_floor_report(study, summary, model) -> None:
    from .._design._objectives import Isolate
    from .._design._stroke import mode_isolating_reference

    summary["stroke_floor"] = {
        "floor": study.objective.floor,
        "rho": study.objective.rho,
        "stroke": stroke_of(model, study.reference),
        "measure_final": study.measure.report(model),
    }
    if isinstance(study.measure, Isolate):
        if study.spec["parametrisation"] == "bounded_chebyshev":
            summary["mode_isolating_reference"] = mode_isolating_reference(
                study.measure, study.model, study.measure.mode, study.phi_max, study.reference
            )
        if study.spec["verify"]:
            summary["verification"] = check_in_time(model, study.measure, study.reference)


def _optimised(run, study, resume):
    """One optimisation (:func:`efn_jax.design`, which writes the design's own files), then
    the stroke, stroke-floor and FRF reports and checks."""
    from .._design._objectives import Isolate
    from .._design._optimise import budget_model, design
    from .._design._stroke import StrokeFloor

    spec = study.spec
    result = design(
        study.objective,
        study.model,
        study.parametrisation,
        spec["start"],
        out_dir=run,
        resume=resume,
        verify=spec["verify"] and isinstance(study.objective, Isolate),
        figures=spec["figures"],
        **optimiser_options(spec),
        checkpoint_every=spec["checkpoint_every"],
        fingerprint=study.fingerprint,
    )
    if result.status == "interrupted":
        raise KeyboardInterrupt
    summary = dict(result.summary)
    summary["kind"] = "design"
    model, layout = result.model, result.layout
    rounded = study.parametrisation.rounded_layout(result.params)
    if rounded is not None:  # the rounded design (τ per the budget)
        layout = rounded
        model = budget_model(study.model, layout, spec["budget"])
    floor = isinstance(study.objective, StrokeFloor)
    if spec["parametrisation"] == "bounded_chebyshev" or floor:
        summary["final"]["stroke_vs_uniform"] = stroke_of(model, study.reference)
    if floor:
        _stroke_floor_report(study, summary, model)
    if spec["objective"] in ("peak_at", "match_magnitude"):
        uniform = study.model.replace(layout=Uniform(jnp.asarray(study.reference)))
        summary["uniform"] = study.measure.report(uniform)
        if spec["verify"]:
            summary["verification"] = check_frf_in_time(model, study.measure)
    return summary, model, layout


def run_single(run, study, resume: bool) -> dict:
    """One optimisation through :func:`efn_jax.design` (or a fixed layout), then the FRF and
    stroke checks and the drawings. Returns the summary (also staged as summary.json)."""
    t0 = time.perf_counter()
    if study.parametrisation is None:  # fixed: the scene's [layout] as given
        summary, model, layout = _fixed(run, study)
    else:
        summary, model, layout = _optimised(run, study, resume)
    summary["stroke_reference_phi"] = study.reference
    summary["phi_max"] = study.phi_max
    if study.plan.actuator is not None:
        # A design is made per unit pressure: where its static shape leaves linear theory.
        from .._analysis._validity import linear_range

        summary["linear_range"] = linear_range(model, study.plan.actuator)
    if study.fabrication is not None:
        built = fabricate(run, study, layout, model, "design", "")
        summary["fabrication"] = [built]
        summary["key_numbers"] = {"fabrication": fabrication_numbers([built])}
    summary["wall_s"] = time.perf_counter() - t0
    return summary


# --------------------------------------------------------------------------------------------
# several networks


def _network_base(study, net):
    changes: dict[str, Any] = {}
    if net.get("tau") is not None:
        changes["tau"] = net["tau"]
    if net.get("gain") is not None:
        changes["gain"] = net["gain"]
    if net.get("length_ratio") is not None:
        changes["length_ratio"] = float(net["length_ratio"])
    return study.model.replace(**changes) if changes else study.model


def _network_layout(run, study, resume, i, net, measure, base, entry):
    """Network i's layout: its ``[[network]] layout`` table, or designed to isolate its mode
    (checkpointed as ``network<i>_checkpoint.eqx``)."""
    from .._design._optimise import optimise
    from . import _scene

    if "layout" in net:
        try:
            layout = _scene.build_layout(net["layout"], study.plan.actuator)
        except (ValueError, TypeError) as err:
            raise _scene._prefix(study.source, f"[[network]] {i}: [layout]", err) from None
        entry["designed"] = False
        return Uniform(jnp.asarray(study.reference)) if layout is None else layout
    prefix = f"network{i}_"
    mine = resume and (run.out / f"{prefix}checkpoint.eqx").is_file()
    say(f"  network {i}: isolate mode {net['mode']}" + (" (resumed)" if mine else ""))
    spec = study.spec
    result = optimise(
        measure,
        base,
        study.parametrisation,
        net.get("start") or spec["start"],
        **optimiser_options(spec),
        out_dir=run,
        checkpoint_every=spec["checkpoint_every"],
        resume=mine,
        fingerprint=study.fingerprint,
        checkpoint_prefix=prefix,
    )
    if result.status == "interrupted":
        raise KeyboardInterrupt
    entry.update(
        designed=True,
        status=result.status,
        steps=result.steps,
        objective_final=result.history[-1] if result.history else None,
        layout=study.parametrisation.describe(result.params),
    )
    return result.layout


def _network(run, study, resume, i, net):
    """``(model, measure, inlet, entry)`` of network i."""
    from .._design._chamber_layouts import ScaledLayout
    from .._design._objectives import Isolate
    from . import _scene

    spec = study.spec
    base = _network_base(study, net)
    inviscid = spec["regime"] == "inviscid"
    measure = Isolate(
        net["mode"], band=spec["band"], bump=design_bump(spec), inviscid=inviscid, log=spec["log"]
    )
    where = f"[[network]] {i}"
    try:
        measure = measure.check(base)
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
    layout = _network_layout(run, study, resume, i, net, measure, base, entry)
    if net["side"] == "far":
        layout = ScaledLayout(layout, jnp.asarray(-1.0))
    model = base.replace(layout=layout)
    entry["report"] = measure.report(model)
    entry["static_tip"] = float(model.static_deflection(1.0))
    entry["inlet"] = dict(net["inlet"])
    return model, measure, inlet, entry


def _superposition(nets, models, inlets) -> dict | None:
    """Every inlet at once (lti) against the sum of the single-network closed-form responses
    (``None`` unless every inlet has a closed form)."""
    from .._design._networks import network_response
    from .._solvers._response import response

    T = jnp.linspace(0.0, 10.0, 201)
    if not all(u.is_exponential for u in inlets):
        return None
    # The hold must resolve every inlet: 200 steps per period of a sine, 40 per rise time of a
    # smoothed step, and at most 0.01.
    steps = [0.01]
    for u in inlets:
        if isinstance(u, Sine) and float(u.frequency) > 0:
            steps.append(2 * math.pi / float(u.frequency) / 200)
        elif isinstance(u, SmoothedStep):
            steps.append(float(u.delta) / 40)
    both = network_response(nets, inlets, T, method="lti", max_step=min(steps))
    summed = sum(np.asarray(response(m, u, T, method="closed").tip) for m, u in zip(models, inlets))
    return {
        "T": [0.0, 10.0, 201],
        "max_abs_difference": float(np.max(np.abs(np.asarray(both.tip) - summed))),
        "scale": float(np.max(np.abs(summed))),
        "max_step": min(steps),
        "how": "lti response of all inlets together vs the sum of closed-form "
        "single-network responses",
    }


def _network_figure(run, study, nets, measures) -> None:
    from .._design._networks import network_frf
    from .._io import _plot

    resonances = np.asarray(study.model.basis.frequencies(), float)  # the model's own ω_n
    top = float(resonances[-1])
    nu = np.geomspace(0.3, min(300.0, 0.9 * top), 300)
    H = np.asarray(network_frf(nets, nu).tip)
    curves = {f"inlet {i + 1} (mode {q.mode})": H[:, i] for i, q in enumerate(measures)}
    fig = _plot.plot_frf(nu, curves, title="tip FRF per inlet", resonances=resonances[:8])
    run.write("network_frf.png", _plot.png_bytes(fig))


def run_networks(run, study, resume: bool) -> dict:
    """Design (or take) each network's layout, then the cross-leakage and time-domain checks."""
    from .._design._networks import Networks, network_energies
    from .._design._objectives import verify_leakage

    spec = study.spec
    assert study.networks is not None
    t_start = time.perf_counter()
    parts = [_network(run, study, resume, i, net) for i, net in enumerate(study.networks, 1)]
    models, measures, inlets, reports = (list(v) for v in zip(*parts))
    nets = Networks(models)
    E = network_energies(nets, measures)
    cross = []
    for i, q in enumerate(measures):
        k = q.mode - 1
        cross.append(float((E[i].sum() - E[i, k]) / E[i, k]))
    summary = base_summary(study, "networks")
    summary["networks"] = reports
    summary["energies"] = E.tolist()
    summary["cross_leakage"] = cross
    summary["key_numbers"] = {"cross_leakage": cross}
    if spec["verify"]:
        summary["time_domain_leakage"] = [
            verify_leakage(m, q.mode, bump=q.bump, inviscid=q.inviscid, horizon=30.0)
            for m, q in zip(models, measures)
        ]
        superposition = _superposition(nets, models, inlets)
        if superposition is not None:
            summary["superposition"] = superposition
    columns = {f"Phi{i}": m.layout for i, m in enumerate(models, start=1)}
    run.write("network_layouts.csv", _design_files.layouts_csv(columns))
    if study.fabrication is not None:
        built = fabricate_networks(run, study, models, measures)
        summary["fabrication"] = [built]
        summary["key_numbers"]["fabrication"] = network_fabrication_numbers(built)
    if spec["figures"]:
        _network_figure(run, study, nets, measures)
    summary["wall_s"] = time.perf_counter() - t_start
    return summary
