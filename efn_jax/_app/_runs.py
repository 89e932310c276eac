"""The application layer: run, design and fit scenes into output folders.

:func:`run_scene`, :func:`run_design_scene` and :func:`run_fit_scene` are what ``efn-jax
run``, ``design`` and ``fit`` call. Each reads its scene (:mod:`efn_jax._app._scene`, validated
by :mod:`efn_jax._app._schema`), checks the output folder (and data file) before any work,
computes with the library (:func:`efn_jax._app._execute.execute`, :mod:`efn_jax._design`,
:mod:`efn_jax._fit`) and writes every output the same way, through one
:class:`efn_jax._io._files.RunFolder`: atomic files, moved into place when the run is complete,
listed in the folder's manifest. What a run writes is :mod:`efn_jax._app._run_files`' to say.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import equinox as eqx
import numpy as np

from .._core._inlets import Release, SmoothedRelease, SmoothedStep
from .._fit._data import DataError, TimeSeries, read_data
from .._fit._fit import data_warnings, diagnose, fit
from .._io import _files, _fit_files
from .._io._provenance import package_version
from . import _execute, _scene, _studies
from ._run_files import write_run_files
from ._schema import SCHEMA, SceneError

__all__ = [
    "load_design_scene",
    "load_study",
    "run_design_scene",
    "run_fit_scene",
    "run_scene",
    "scene_hash",
]


# --------------------------------------------------------------------------------------------
# run scenes


def model_summary(plan) -> dict:
    """What was chosen for a scene: method, N, M, beam theory and why (``summary.json``'s
    ``model`` block and ``efn-jax info``'s)."""
    return {
        "method": plan.method,
        "n_modes": plan.n_modes,
        "n_pressure_modes": plan.n_pressure_modes,
        "beam": plan.model.beam,
        "beam_choice": plan.beam,
        "choices": plan.choices,
    }


def _require_finite(plan, results) -> None:
    """Refuse to write a result that is not finite (an input beyond what the solvers handle)."""
    import numpy as np

    for key in ("response", "pressure", "frf", "snapshots"):
        if key in results and not np.all(np.isfinite(results[key])):
            bad = int(np.size(results[key]) - np.count_nonzero(np.isfinite(results[key])))
            raise SceneError(
                f"{plan.source}: the {key} has {bad} non-finite values (NaN or inf): an input "
                f"is outside the range the {plan.method} solver can represent (e.g. [model] "
                f"gain = {float(plan.model.gain):.3g}, τ = {plan.tau:.3g}); nothing was written"
            )


def run_scene(path=None, out_dir=None, overrides=(), force: bool = False) -> dict:
    """Run a scene (``efn-jax run``): compute it and write its CSV tables, figures and
    ``summary.json`` into ``out_dir`` through a :class:`efn_jax._files.RunFolder`.

    Args:
        path: the scene file (``None``: the embedded default scene).
        out_dir: the output folder (default ``efn_out/<scene name>``).
        overrides: ``--set KEY=VALUE`` strings.
        force: reuse a non-empty folder (only efn_jax's files in it are replaced).

    Returns:
        The summary (what ``summary.json`` holds) with ``"out"``, the folder written.

    Raises:
        SceneError: a bad scene, a fault the solver reports, or a result that is not finite
            (nothing is written).
        OutputError: an unusable output folder (checked before the scene is built).
    """
    t_start = time.perf_counter()
    if out_dir is not None:
        _files.check_out(out_dir, force=force)
    plan = _scene.load_scene(path, overrides)
    out = _files.check_out(
        Path(out_dir) if out_dir is not None else Path("efn_out") / plan.name, force=force
    )
    t_built = time.perf_counter()
    try:
        results = _execute.execute(plan)
    except (ValueError, TypeError) as err:
        raise _scene._prefix(plan.source, "[solver]", err) from None
    _require_finite(plan, results)
    linearity = _linearity(plan, results.get("linearity_deflection"))
    inputs = [path, plan.tables["inlet"].get("file")]
    with _files.RunFolder(out, command="run", force=force, inputs=inputs) as run:
        written = write_run_files(run, plan, results, linearity)
        wall = dict(results["wall_s"])
        wall["load"] = t_built - t_start
        wall["total"] = time.perf_counter() - t_start
        summary = run_summary(plan, results, linearity, wall, written)
        run.write_json("summary.json", summary)
    summary["out"] = str(out)
    summary["regime"] = plan.regime()
    summary["linearity_warning"] = None if linearity is None else linearity.warning()
    return summary


def run_summary(plan, results, linearity, wall, written) -> dict:
    """What ``summary.json`` of a run holds: the inputs, derived groups, the model chosen and
    why, the grids, error estimates, the linearity report, timings and the files written."""
    return {
        "efn_jax_version": package_version(),
        "scene": plan.name,
        "source": plan.source,
        "inputs": plan.tables,
        "derived": plan.derived(),
        "model": {
            **model_summary(plan),
            "frf_pressure": plan.tables["solver"]["frf_pressure"],
            "options": plan.options,
        },
        "grids": {
            "X": plan.X,
            "T": None if plan.T is None else [float(plan.T[0]), float(plan.T[-1]), len(plan.T)],
            "nu": None
            if plan.nu is None
            else [float(plan.nu[0]), float(plan.nu[-1]), len(plan.nu)],
        },
        "error_estimate": results["errors"],
        "linearity": None
        if linearity is None
        else {
            **linearity.as_dict(),
            # What the numbers are of: the response over the horizon, or (no horizon,
            # an FRF-only scene) the static shape at the inlet's peak pressure.
            "basis": "response" if plan.T is not None else "static",
        },
        "wall_s": wall,
        "files": sorted(written + ["summary.json"]),
    }


def _linearity(plan, deflection=None):
    """The limits of linear theory over the scene's horizon (physical scenes), or ``None``.

    A physical scene without a time horizon (FRF only) gets the static numbers at the inlet's
    peak pressure (:func:`efn_jax._validity.static_linearity_report`).

    ``deflection`` is the report's response when :func:`efn_jax._app._execute.execute` computed it
    already. ``[output] linearity = "error"`` turns an exceeded limit into a
    :class:`SceneError` (exit 2, nothing written); ``"off"`` skips the check.
    """
    from .._analysis._validity import inlet_peak, linearity_report, static_linearity_report

    method = _execute.linearity_method(plan)
    if method is None:
        return None
    if method == "static":
        report = static_linearity_report(plan.model, inlet_peak(plan.inlet), plan.actuator)
    else:
        report = linearity_report(
            plan.model, plan.inlet, plan.T, plan.actuator, method=method, deflection=deflection
        )
    if plan.tables["output"].get("linearity") == "error" and report.exceeded:
        raise _scene.SceneError(f'{plan.source}: [output] linearity = "error": {report.warning()}')
    return report


# --------------------------------------------------------------------------------------------
# design scenes: the [design] table (its keys: efn_jax._schema.SCHEMA["design"])


#: ``[design]`` keys that may change between a run and its ``--resume`` (not in the hash).
RESUMABLE_KEYS = ("steps", "checkpoint_every", "verify", "figures", "tol", "target")


def scene_hash(tables: dict, spec: dict) -> str:
    """SHA-256 of what defines a design problem: the validated tables and ``[design]`` less
    :data:`RESUMABLE_KEYS` (a checkpoint of one problem cannot continue another).

    ``[fabrication]`` and ``[output]`` are not part of the problem: they only say what is
    drawn and written from its result.
    """
    import hashlib

    problem = {
        "tables": {k: v for k, v in tables.items() if k not in ("fabrication", "output")},
        "design": {k: v for k, v in spec.items() if k not in RESUMABLE_KEYS + ("scene_hash",)},
    }
    text = json.dumps(problem, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _check_design_budget(model, spec, front, networks, source) -> None:
    """Refuse a design scene too big for the resource budget before anything is compiled."""
    from .._core._resources import ResourceError
    from .._design._costs import check_design

    if front is not None:
        steps = int(front.get("steps", 40))
        runs = len(front.get("floors", ())) * int(front.get("rounds", 3))
    else:
        steps, runs = int(spec["steps"]), len(networks) if networks else 1
    try:
        check_design(
            model,
            steps,
            spec.get("n_frequencies") or 64,
            runs=max(1, runs),
            viscous=spec.get("regime") == "viscous",
            verify=bool(spec.get("verify", True)),
        )
    except ResourceError as e:
        raise _scene._prefix(source, "[solver]", e) from None


def load_study(path, overrides: Sequence[str] = ()) -> _studies.Study:
    """Read a design scene into a :class:`efn_jax._studies.Study`.

    The non-design tables (``[model]``/``[actuator]``+``[fluid]``, ``[solver]``, ``[layout]``,
    …) are read by :mod:`efn_jax._scene`; an absent ``[inlet]`` defaults to the design's bump.
    ``[front]`` makes it a front, ``[[network]]`` a several-network design, ``[fabrication]``
    adds the chamber drawings (:mod:`efn_jax._studies`).

    Raises:
        SceneError: one line per problem (file, table, key, value and what is allowed).
    """
    data, source, base = _scene.read_scene(path, overrides)
    if "design" not in data:
        raise _scene.SceneError(f"{source}: [design]: missing table (a design scene needs one)")
    width = data["design"].get("bump_width", 0.1) if isinstance(data["design"], dict) else 0.1
    data.setdefault("inlet", {"kind": "bump", "amplitude": 1.0, "width": width})
    tables = _scene.validate(data, source, base)
    spec = tables.pop("design")
    for key, entry in SCHEMA["design"].items():
        spec.setdefault(key, entry.default)
    _studies.check_study(tables, spec, source)
    front = tables.pop("front", None)
    fabrication = tables.pop("fabrication", None)
    networks = tables.pop("network", None)
    _studies.check_dxf(fabrication, source)  # before a model is built or a design spent
    plan = _scene.build(tables, source, name=Path(source).stem)
    _check_design_budget(plan.model, spec, front, networks, source)
    tables.update({k: v for k, v in (("front", front), ("network", networks)) if v is not None})
    spec["scene_hash"] = scene_hash(tables, spec)
    reference = float(plan.actuator.phi_bar) if plan.actuator is not None else 1.0
    geometry = _studies.geometry_of(plan, fabrication)
    phi_max = spec["phi_max"]
    if phi_max is None:
        phi_max = geometry.phi_max if geometry is not None else 2.0 * reference
    try:
        objective, measure, parametrisation = _studies.objects(
            spec, plan.model, reference, float(phi_max)
        )
    except ValueError as e:
        raise _scene._prefix(source, "[design]", e) from None
    kind = "front" if front is not None else "networks" if networks is not None else "design"
    return _studies.Study(
        kind=kind,
        source=source,
        plan=plan,
        spec=spec,
        front=front,
        fabrication=fabrication,
        networks=networks,
        objective=objective,
        measure=measure,
        parametrisation=parametrisation,
        reference=reference,
        phi_max=float(phi_max),
        geometry=geometry,
        fingerprint=spec["scene_hash"],
    )


def load_design_scene(path, overrides: Sequence[str] = ()):
    """Read a design scene: ``(model, objective, parametrisation, spec, source)``
    (:func:`load_study` has everything)."""
    study = load_study(path, overrides)
    return study.model, study.objective, study.parametrisation, study.spec, study.source


def _has_checkpoint(out_dir: Path) -> bool:
    return any(
        (out_dir / name).is_file()
        for name in ("checkpoint.eqx", _studies.FRONT_CHECKPOINT, "network1_checkpoint.eqx")
    )


def run_design_scene(
    path, out_dir=None, resume: bool = False, overrides: Sequence[str] = (), force: bool = False
):
    """Run a design scene (what ``efn-jax design SCENE [--out DIR] [--resume]`` calls).

    One optimisation (:func:`efn_jax._design.design`), a front (``[front]``), several
    networks (``[[network]]``), each optionally with its chamber drawings (``[fabrication]``;
    :mod:`efn_jax._studies`). The run is written through a :class:`efn_jax._files.RunFolder`:
    checkpoints in place, the results when the run is complete.

    Returns:
        The summary dict (also written to ``out_dir/summary.json``; default out dir:
        ``design_out/<scene stem>``).

    Raises:
        KeyboardInterrupt: after Ctrl-C, once the checkpoint is saved.
    """
    out_dir = Path(out_dir) if out_dir is not None else Path("design_out") / Path(path).stem
    _files.check_out(out_dir, force=force, resume=resume)
    if resume and not _has_checkpoint(out_dir):
        raise _files.CheckpointError(
            f"--resume: no checkpoint in {out_dir} (checkpoint.eqx, {_studies.FRONT_CHECKPOINT} "
            "or network1_checkpoint.eqx not found); run without --resume to start the design"
        )
    study = load_study(path, overrides)
    with _files.RunFolder(
        out_dir, command="design", force=force, resume=resume, inputs=[path]
    ) as run:
        summary = _studies.run_study(run, study, resume)
        summary["scene"] = str(study.source)
        summary["out_dir"] = str(out_dir)
        run.write_json("summary.json", summary)
    return summary


# --------------------------------------------------------------------------------------------
# fit scenes


def _fit_data_path(source, spec, data_path):
    """The data file of a fit (``--data``, else ``[fit] data``), checked before any work."""
    if data_path is None:
        data_path = spec.get("data")
    if data_path is None:
        raise SceneError(
            f'{source}: [fit] data: no data file: give --data FILE.csv or [fit] data = "FILE.csv"'
        )
    if Path(data_path).is_dir():
        raise SceneError(f"{source}: --data {data_path}: is a folder, not a data file")
    if not Path(data_path).is_file():
        raise SceneError(f"{source}: data file not found: {data_path}")
    return data_path


def _fit_inlet(source, spec, inlet):
    """The scene's inlet with the fitted rise time: ``[fit] release = "smoothed"`` makes a
    release a :class:`SmoothedRelease`, ``[fit] delta`` a smoothed step's δ."""
    if spec["release"] == "smoothed":
        if not isinstance(inlet, Release):
            raise SceneError(
                f"{source}: [fit] release: 'smoothed' needs [inlet] kind = "
                f"'release', not {type(inlet).__name__}"
            )
        return SmoothedRelease(inlet.amplitude, spec.get("delta", 0.1))
    if "delta" in spec:
        if not isinstance(inlet, SmoothedStep):
            raise SceneError(
                f"{source}: [fit] delta: needs [inlet] kind = 'smoothed_step' or "
                "[fit] release = 'smoothed'"
            )
        return SmoothedStep(inlet.amplitude, spec["delta"])
    return inlet


def _fit_measured(source, spec, plan, model, inlet, data_path, strict):
    """Read the data and fit them: the :class:`FitResult`, every fault one scene error."""
    suspicious: list[str] = []
    try:
        measured = read_data(data_path, actuator=plan.actuator, X=spec["X"])
        if isinstance(measured, TimeSeries) and measured.P_in is not None:
            inlet = None  # the file's own inlet samples
        suspicious = data_warnings(measured, plan.actuator)
        if strict and suspicious:
            raise SceneError(f"{source}: fit rejected (--strict): {'; '.join(suspicious)}")
        return fit(
            measured,
            model,
            inlet,
            tuple(spec["params"]),
            initial=spec["initial"],
            actuator=plan.actuator,
            fluid=plan.fluid,
            max_step=spec.get("max_step"),
            rtol=spec["rtol"],
            atol=spec["atol"],
            max_steps=spec["max_steps"],
        )
    except DataError as error:
        raise SceneError(str(error).splitlines()[0]) from None
    except SceneError:
        raise
    except ValueError as error:
        raise SceneError(f"{source}: [fit]: {str(error).splitlines()[0]}") from None
    except eqx.EquinoxRuntimeError as error:
        # A run-time parameter check (equinox.error_if) fired: the solver stepped outside the
        # model's valid range, which the data, not the code, caused.
        reason = _runtime_reason(error)
        hint = f" ({'; '.join(suspicious)})" if suspicious else ""
        raise SceneError(
            f"{source}: the fit left the model's valid range: {reason}{hint}; nothing was written"
        ) from None


def run_fit_scene(
    path, data_path=None, out_dir=None, overrides=(), force: bool = False, strict: bool = False
) -> dict[str, Any]:
    """``efn-jax fit SCENE --data FILE.csv [--out DIR]``: fit a scene's model to data.

    The scene's ``[actuator]``/``[fluid]`` or ``[model]``, ``[layout]`` and ``[inlet]`` tables
    (read by :mod:`efn_jax._scene`) give the starting model, the geometry for SI data and the
    implied physical parameters, and the inlet of a time series; ``[fit]``
    says what to fit (:data:`efn_jax._schema.SCHEMA` ``["fit"]``). ``[output]`` and ``[solver]`` are accepted and ignored (the fitted
    model's N and M are ``[fit] n_modes`` and ``n_pressure_modes``).

    Args:
        path: the scene file.
        data_path: the measured CSV (default ``[fit] data``).
        out_dir: where ``summary.json``, ``fit.png``, ``residuals.png`` go (default
            ``efn_out/<scene name>_fit``).
        overrides: ``--set KEY=VALUE`` strings (``fit.params=["zeta","gain"]`` works too).
        force: reuse a non-empty ``out_dir`` (only efn_jax's files in it are replaced).
        strict: a fit with warnings (:func:`diagnose`) is an error, and nothing is written.

    Returns:
        ``{"summary": dict, "files": {name: path}, "result": FitResult, "out": path}``.

    Raises:
        SceneError: bad scene or ``[fit]`` table, bad or missing data file (one line each,
            naming the file and the key, row or column).
    """
    data, source, base = _scene.read_scene(path, overrides)
    data.setdefault("fit", {})
    tables = _scene.validate(data, source, base)
    spec = tables.pop("fit")
    name = tables.get("scene", {}).get("name") or Path(source).stem
    out = Path(out_dir) if out_dir is not None else Path("efn_out") / f"{name}_fit"
    _files.check_out(out, force=force)
    data_path = _fit_data_path(source, spec, data_path)
    # The fitted model has its own N and M: give them to the scene so that it is not planned.
    tables["solver"]["n_modes"] = spec["n_modes"]
    tables["solver"]["n_pressure_modes"] = spec["n_pressure_modes"]
    plan = _scene.build(tables, source, name=name)
    model = plan.model.replace(n_modes=spec["n_modes"], n_pressure_modes=spec["n_pressure_modes"])
    inlet = _fit_inlet(source, spec, plan.inlet)
    result = _fit_measured(source, spec, plan, model, inlet, data_path, strict)
    summary = result.summary()
    summary["scene"] = {"source": source, "name": plan.name}
    bad = [n for n, v in result.estimates.items() if not np.isfinite(v)]
    if bad:
        raise SceneError(
            f"{source}: the fit gave non-finite {', '.join(bad)} (the data cannot be fitted "
            "by this model from the initial values in [fit] initial); nothing was written"
        )
    summary["warnings"] = diagnose(result, plan.actuator)
    summary["linearity"] = _fit_linearity(plan, result)
    if strict and summary["warnings"]:
        raise SceneError(f"{source}: fit rejected (--strict): {'; '.join(summary['warnings'])}")
    contents = _fit_files.fit_files(result, summary)
    with _files.RunFolder(out, command="fit", force=force, inputs=[path, data_path]) as run:
        files = {name.split(".")[0]: str(run.write(name, data)) for name, data in contents.items()}
    return {"summary": summary, "files": files, "result": result, "out": str(out)}


def _fit_linearity(plan, result) -> dict | None:
    """The limits of linear theory for the fitted model, or ``None``.

    The static shape of the fitted model at the inlet's peak pressure
    (:func:`efn_jax._validity.static_linearity_report`; ``"basis": "static"``): the data fix the
    horizon and the pressure, and the fitted model's static tip is what the linear theory is
    asked to hold for. ``None`` without an actuator (no ``h/L``, ``A_P``), without an inlet
    (frequency data: a transfer function has no amplitude) or with ``[output] linearity = "off"``.
    """
    if plan.actuator is None or result.inlet is None:
        return None
    if plan.tables["output"].get("linearity", "warn") == "off":
        return None
    from .._analysis._validity import inlet_peak, static_linearity_report

    report = static_linearity_report(result.model, inlet_peak(result.inlet), plan.actuator)
    return {**report.as_dict(), "basis": "static"}


def _runtime_reason(error) -> str:
    """The message of an :func:`equinox.error_if` check, without the traceback banner."""
    from .._core._validate import error_line

    line = error_line(error)
    if line is not None:
        return line
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    for line in lines:
        if " must be " in line:
            return line
    return lines[-1] if lines else type(error).__name__
