"""Scenes: what a scene file asks to compute, as library objects (schema: ``docs/scenes.md``).

A scene is read in three steps, each reporting problems as one line per problem that names
the file and the key path (``scene.toml: [inlet] kind: unknown value 'stpe' (did you mean
'step'?)``), raised together as one :class:`SceneError`:

1. :func:`read_scene` parses the TOML and applies ``--set`` overrides
   (:mod:`efn_jax._app._scene_files`);
2. :func:`validate` checks every table against :data:`SCHEMA` (unknown tables and keys with the
   nearest valid name, types, ranges, mutually exclusive keys, missing files) and fills in the
   defaults (:mod:`efn_jax._app._schema`);
3. :func:`build` turns the validated tables into library objects — the :class:`Model`, the
   inlet and the layout (through their kinds' registration tables, :mod:`efn_jax._app._kinds`),
   the output grids and the solver choice — in a :class:`Scene`, which
   :func:`efn_jax._app._execute.execute` runs.

:func:`load_scene` does all three.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from .._core import _params as _parameters
from .._core._model import Model
from .._core._params import Actuator
from ._keys import SceneError, prefixed
from ._kinds import INLETS, LAYOUTS, InletKind, Units
from ._scene_files import read_scene
from ._schema import validate

__all__ = ["Scene", "build", "build_inlet", "build_layout", "load_scene"]


# --------------------------------------------------------------------------------------------
# building


@dataclasses.dataclass
class Scene:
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
        beam: the beam theory and why: ``{"beam", "estimate", "reason", ...}`` (``estimate``:
            the Euler–Bernoulli error estimate of the planner, or None when not estimated).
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
    beam: dict = dataclasses.field(default_factory=dict)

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
        from .._core._modes import cantilever_eigenvalues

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
            # f1_hz, f2_hz of the model's own beam theory (Timoshenko ω_n < α_n²).
            summary = self.actuator.summary(self.fluid, beam=self.model.beam)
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
    return prefixed(source, where, error)


def _alpha_sq(n):
    from .._core._modes import cantilever_eigenvalues

    return np.asarray(cantilever_eigenvalues(n), float) ** 2


def build_inlet(spec: dict, source: str = "<scene>", actuator=None, where: str = "[inlet]"):
    """The inlet of a validated ``[inlet]`` table (SI keys need the ``actuator``).

    Raises:
        SceneError: a value the library rejects, prefixed with the file and ``where``.
    """
    return INLETS.build(spec, Units.of(actuator, source), where)


def build_layout(spec: dict, actuator=None):
    """The layout of a validated ``[layout]`` table: ``None`` for a physical scene's uniform
    layout without a value (the actuator's own Φ̄).

    Raises:
        ValueError, TypeError: a value the library rejects.
    """
    return LAYOUTS[spec["kind"]].build(spec, Units.of(actuator))


def build(tables: dict, source: str = "<scene>", name: str | None = None) -> Scene:
    """Library objects and grids for validated tables (see :func:`validate`).

    Raises:
        SceneError: a value the library rejects, prefixed with the file and table.
    """
    actuator, fluid = _physical(tables, source)
    units = Units.of(actuator, source)
    kind = INLETS[tables["inlet"]["kind"]]
    assert isinstance(kind, InletKind)
    inlet = INLETS.build(tables["inlet"], units, "[inlet]")
    X, T, nu, snaps = _grids(tables["output"], kind, inlet, units)
    nu_content = _frequency_content(kind, inlet, T, nu, snaps)

    solver = tables["solver"]
    choices: dict[str, str] = {}
    n_modes, n_pm = _mode_counts(solver, nu_content, choices)
    method, options = _method(solver, kind, inlet, nu_content, choices, source)
    model = _model(tables, actuator, fluid, units, n_modes, n_pm)
    model, n_modes, n_pm, beam = _beam(
        tables, model, n_modes, n_pm, inlet, (T, nu, X), method, choices, actuator, source
    )
    return Scene(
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
        beam=beam,
    )


def _physical(tables: dict, source: str):
    """The :class:`Actuator` and fluid of a physical scene, ``(None, None)`` for ``[model]``."""
    if "model" in tables:
        return None, None
    spec = {k: v for k, v in tables["actuator"].items() if k != "preset"}
    try:
        actuator = Actuator.gamus2018(**spec)
    except (ValueError, TypeError) as e:
        raise _prefix(source, "[actuator]", e) from None
    f = tables["fluid"]
    try:
        fluid = _parameters.fluid(f["name"] if "name" in f else f["viscosity"])
    except (ValueError, TypeError) as e:
        raise _prefix(source, "[fluid]", e) from None
    return actuator, fluid


def _grids(out: dict, kind: InletKind, inlet, units: Units):
    """``(X, T, nu, snapshot_times)`` of ``[output]`` (``None`` for what is not computed)."""
    X = np.asarray(out["X"], float)
    T = None
    if out["time_response"] or out["pressure"]:
        if "times" in out:
            T = np.asarray(out["times"], float)
        else:
            t_end = out.get("t_end")
            if "t_end_s" in out:
                t_end = out["t_end_s"] * units.omega
            if t_end is None:
                t_end = kind.horizon(inlet)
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
    return X, T, nu, snaps


def _frequency_content(kind: InletKind, inlet, T, nu, snaps) -> float:
    """The highest frequency the scene contains: its FRF grid, and its inlet's content up to
    the time grid's Nyquist frequency."""
    content = []
    if nu is not None:
        content.append(float(nu.max()))
    if T is not None or snaps is not None:
        grid = T if T is not None else snaps
        assert grid is not None
        dt = float(np.min(np.diff(grid))) if grid.size > 1 else float(grid[0] or 1.0)
        nyquist = math.pi / dt if dt > 0 else 1e3
        content.append(kind.content(inlet, nyquist))
    return max(content) if content else 1.0


def _mode_counts(solver: dict, nu_content: float, choices: dict) -> tuple[int, int]:
    """N and M: given, or the automatic rule (the planner may raise them later)."""
    accuracy = solver["accuracy"]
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
    return n_modes, n_pm


def _closed_inlets() -> str:
    """``"a step, smoothed_step, release or sine inlet"``: the kinds ``closed`` solves."""
    names = [k.name for k in INLETS if isinstance(k, InletKind) and k.exponential]
    return f"a {', '.join(names[:-1])} or {names[-1]} inlet"


def _method(solver: dict, kind: InletKind, inlet, nu_content: float, choices: dict, source):
    """The time-response method and its options."""
    closed_ok = inlet.is_exponential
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
                f"{source}: [solver] method: 'closed' needs {_closed_inlets()}, not "
                f"{kind.name!r}; use 'lti' or 'auto'"
            )
    options = {}
    if method in ("lti",):
        max_step = solver.get("max_step")
        if max_step is None:
            max_step = kind.hold_step(inlet, nu_content)
        if max_step is not None:
            options["max_step"] = max_step
    elif method == "ode" and solver.get("max_step") is not None:
        options["max_step"] = solver["max_step"]
    return method, options


def _model(tables: dict, actuator, fluid, units: Units, n_modes: int, n_pm: int) -> Model:
    """The :class:`Model` of the scene's layout and physics, with N and M."""
    layout = LAYOUTS.build(tables["layout"], units, "[layout]")
    source = units.source
    try:
        if actuator is not None:
            assert fluid is not None  # read with the actuator
            model = Model.from_actuator(
                actuator,
                fluid,
                tau_source=tables["fluid"]["tau_source"],
                layout=layout,
                n_modes=n_modes,
                n_pressure_modes=n_pm,
            )
        else:
            m = tables["model"]
            model = Model(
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
    return model


def _beam(tables, model, n_modes, n_pm, inlet, grids, method, choices, actuator, source):
    """The beam theory and, when asked (``auto`` N or M, or the beam's r², s² known), the
    planner's N and M for the grids ``(T, nu, X)``. Returns ``(model, N, M, beam)``."""
    solver = tables["solver"]
    accuracy = solver["accuracy"]
    T, nu, X = grids
    if actuator is not None:
        groups = actuator.beam_parameters()
    elif "rotary_inertia" in tables["model"]:
        groups = {k: float(tables["model"][k]) for k in ("rotary_inertia", "shear_flexibility")}
    else:
        groups = None
    beam_request = solver["beam"]
    if beam_request == "auto" and T is not None and method not in ("closed", "lti"):
        # the Timoshenko basis is validated for the closed forms and lti; ode/pde/fd stay EB
        beam_request = "euler-bernoulli"
        note = (
            f"auto → euler-bernoulli: method {method!r} (auto chooses Timoshenko for closed, lti)"
        )
    else:
        note = None
    beam: dict = {"beam": "euler-bernoulli", "estimate": None, "reason": "no r², s²: not estimated"}
    wants_plan = "auto" in (solver["n_modes"], solver["n_pressure_modes"]) or groups is not None
    if wants_plan:
        try:
            model, n_modes, n_pm, beam = _planned_model(
                model, inlet, T, nu, X, accuracy, solver, method, choices, beam_request, groups
            )
        except (ValueError, TypeError) as e:
            # The planner could not meet the accuracy within the limits of N and M.
            raise _prefix(source, "[solver]", e) from None
    choices["beam"] = beam["reason"] if note is None else f"{note}; {beam['reason']}"
    if note is not None:
        beam["request"] = "auto"
    return model, n_modes, n_pm, beam


def _planned_model(
    model, inlet, T, nu, X, accuracy, solver, method, choices, beam="auto", groups=None
):
    """N, M and the beam theory from :func:`efn_jax._planner.plan` for each requested output.

    The larger N and M win; the beam is Timoshenko when any output's plan chooses it (its
    Euler–Bernoulli error estimate exceeds the accuracy target there).

    Returns:
        ``(model, N, M, beam)`` with ``beam = {"beam", "estimate", "reason", "per_output"}``
        (``estimate``: the largest Euler–Bernoulli error estimate, or None without r², s²).
    """
    from .._analysis._planner import plan as plan_model

    given = {
        key: int(solver[key]) for key in ("n_modes", "n_pressure_modes") if solver[key] != "auto"
    }
    common = {"tolerance": accuracy, "beam": beam, **(groups or {}), **given}
    plans = []
    if T is not None:
        plans.append(
            plan_model(
                model,
                inlet,
                T=T,
                X=X,
                method=method if method in ("closed", "lti") else None,
                **common,
            )
        )
    if nu is not None:
        plans.append(plan_model(model, nu=nu, X=X, **common))
    if not plans:
        return (
            model,
            model.n_modes,
            model.n_pressure_modes,
            {
                "beam": model.beam,
                "estimate": None,
                "reason": "nothing to plan",
            },
        )
    n_modes = max(p.n_modes for p in plans)
    n_pm = max(p.n_pressure_modes for p in plans)
    estimate = max(p.estimated_error for p in plans)
    chosen = max(plans, key=lambda p: p.beam.fidelity)  # the first of the most detailed
    errors = [p.beam_error for p in plans if p.beam_error is not None]
    beam_info = {
        "beam": chosen.beam,
        "estimate": max(errors) if errors else None,
        "target": accuracy,
        "request": beam,
        "reason": " | ".join(p.beam_reason for p in plans),
        "per_output": {
            ("time_response" if T is not None and i == 0 else "frf"): {
                "beam": p.beam,
                "estimate": p.beam_error,
                "detail": p.beam_estimate,
            }
            for i, p in enumerate(plans)
        },
    }
    for key, value in (("n_modes", n_modes), ("n_pressure_modes", n_pm)):
        if key not in given:
            choices[key] = (
                f"planned: {value} (estimated error {estimate:.1e} of the static scale, "
                f"target {accuracy:g})"
            )
    choices["plan"] = " | ".join(p.reason for p in plans)
    choices["beam"] = beam_info["reason"]
    model = dataclasses.replace(chosen, n_modes=n_modes, n_pressure_modes=n_pm).apply(model)
    return model, n_modes, n_pm, beam_info


def load_scene(path=None, overrides=(), *, text=None, name=None) -> Scene:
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
