"""Scene files: a small TOML document saying what to compute (schema: ``docs/scenes.md``).

A scene is read in three steps, each reporting problems as one line per problem that names
the file and the key path (``scene.toml: [inlet] kind: unknown value 'stpe' (did you mean
'step'?)``), raised together as one :class:`SceneError`:

1. :func:`read_scene` parses the TOML and applies ``--set`` overrides (:func:`parse_override`);
2. :func:`validate` checks every table against :data:`SCHEMA` (unknown tables and keys with the
   nearest valid name, types, ranges, mutually exclusive keys, missing files) and fills in the
   defaults;
3. :func:`build` turns the validated tables into library objects — the :class:`Model`, the
   inlet, the output grids and the solver choice — in a :class:`Scene`, which :func:`execute`
   runs.

The schema (every table, ``[design]`` and ``[fit]`` included) is :mod:`efn_jax._schema`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._core import _params as _parameters
from .._core._inlets import Bump, Inlet, Release, Samples, Sine, SmoothedStep, Step
from .._core._layouts import Chebyshev, ModeIsolating, Sampled, Segments, Uniform
from .._core._model import Model
from .._core._params import Actuator
from .._core._validate import checked_inputs
from .._io._files import write_atomic as write_atomic
from .._solvers import _frf as _frfs
from .._solvers import _response as _responses
from ._schema import SCHEMA as SCHEMA
from ._schema import SceneError as SceneError
from ._schema import prefixed as _prefix_error
from ._schema import validate as validate

__all__ = [
    "SCHEMA",
    "Scene",
    "SceneError",
    "build",
    "build_inlet",
    "default_scene_text",
    "execute",
    "load_scene",
    "parse_override",
    "read_scene",
    "validate",
    "write_atomic",
]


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
        except UnicodeDecodeError as err:
            raise SceneError(
                f"{source}: not a UTF-8 text file (byte 0x{err.object[err.start]:02x} at "
                f"offset {err.start}); save the scene as UTF-8"
            ) from None
        except IsADirectoryError:
            raise SceneError(f"{source}: is a folder, not a scene file") from None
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
    return _prefix_error(source, where, error)


def _alpha_sq(n):
    from .._core._modes import cantilever_eigenvalues

    return np.asarray(cantilever_eigenvalues(n), float) ** 2


def _read_samples(source, path, columns=2):
    """Two numeric columns of a CSV file; header and comment lines (#) are skipped."""
    rows = []
    try:
        text = Path(path).read_text("utf-8")
    except UnicodeDecodeError as err:
        raise SceneError(
            f"{source}: [inlet] file: {path}: not a UTF-8 text file (byte "
            f"0x{err.object[err.start]:02x} at offset {err.start})"
        ) from None
    for lineno, row in enumerate(csv.reader(text.splitlines()), 1):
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


def build_inlet(spec: dict, source: str = "<scene>", actuator=None, where: str = "[inlet]"):
    """The inlet of a validated ``[inlet]`` table (SI keys need the ``actuator``).

    Raises:
        SceneError: a value the library rejects, prefixed with the file and ``where``.
    """
    import jax.numpy as jnp

    omega = E = None
    if actuator is not None:
        omega, E = float(actuator.omega), float(actuator.E)
    kind = spec["kind"]

    def nd_time(key):
        if key in spec:
            return spec[key]
        if key + "_s" in spec:
            return spec[key + "_s"] * omega
        return None

    amplitude: Any = spec.get("amplitude")
    if "pressure_pa" in spec:
        amplitude = spec["pressure_pa"] / E
    try:
        if kind == "step":
            inlet: Inlet = Step(amplitude)
        elif kind == "release":
            inlet = Release(amplitude)
        elif kind == "smoothed_step":
            delta = nd_time("delta")
            inlet = SmoothedStep(amplitude, jnp.asarray(0.1) if delta is None else delta)
        elif kind == "sine":
            nu = (
                spec["frequency"]
                if "frequency" in spec
                else (2 * math.pi * spec["frequency_hz"] / omega)
            )
            inlet = Sine(amplitude, nu, spec.get("phase", 0.0))
        elif kind == "bump":
            width = nd_time("width")
            inlet = Bump(amplitude, jnp.asarray(0.1) if width is None else width)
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
            inlet = Samples(times, values)
    except SceneError:
        raise  # already names the file and the key
    except (ValueError, TypeError) as e:
        raise _prefix(source, f"{where} ({kind})", e) from None
    return inlet


def build(tables: dict, source: str = "<scene>", name: str | None = None) -> Scene:
    """Library objects and grids for validated tables (see :func:`validate`).

    Raises:
        SceneError: a value the library rejects, prefixed with the file and table.
    """

    actuator = fluid = None
    omega = None
    if "model" not in tables:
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
        omega = float(actuator.omega)

    # inlet
    kind = tables["inlet"]["kind"]
    inlet = build_inlet(tables["inlet"], source, actuator)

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
        assert grid is not None
        dt = float(np.min(np.diff(grid))) if grid.size > 1 else float(grid[0] or 1.0)
        nyquist = math.pi / dt if dt > 0 else 1e3
        if isinstance(inlet, Sine):
            content.append(float(inlet.frequency))
        elif isinstance(inlet, Bump):
            content.append(min(6 * math.pi / float(inlet.width), nyquist))
        elif isinstance(inlet, SmoothedStep):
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
                f"{source}: [solver] method: 'closed' needs a step, smoothed_step, release or "
                f"sine inlet, not {kind!r}; use 'lti' or 'auto'"
            )
    options = {}
    if method in ("lti",):
        max_step = solver.get("max_step")
        if max_step is None and isinstance(inlet, Bump):
            max_step = float(inlet.width) / 40.0
        elif max_step is None and isinstance(inlet, Sine | SmoothedStep):
            max_step = 0.05 / max(nu_content, 1e-9)
        if max_step is not None:
            options["max_step"] = max_step
    elif method == "ode" and solver.get("max_step") is not None:
        options["max_step"] = solver["max_step"]

    # layout and model
    layout_spec = tables["layout"]
    try:
        layout = _layout(layout_spec, actuator)
    except (ValueError, TypeError) as e:
        raise _prefix(source, f"[layout] ({layout_spec['kind']})", e) from None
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


def _default_t_end(inlet):
    if isinstance(inlet, Samples):
        return float(np.asarray(inlet.times)[-1])
    if isinstance(inlet, Sine):
        return max(40.0, 10 * 2 * math.pi / max(float(inlet.frequency), 1e-3))
    return 40.0


def _layout(spec, actuator):
    kind = spec["kind"]
    if kind == "uniform":
        if "value" in spec:
            return Uniform(spec["value"])
        return None if actuator is not None else Uniform(1.0)
    if kind == "segments":
        return Segments(spec["values"], spec.get("edges"))
    if kind == "mode_isolating":
        return ModeIsolating(spec["mode"], spec.get("scale"))
    if kind == "chebyshev":
        return Chebyshev(spec["coefficients"])
    return Sampled(spec["X"], spec["values"])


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


# --------------------------------------------------------------------------------------------
# running


def _truncation_estimate(plan, frequency: bool, computed) -> dict:
    """A-priori truncation error of the run's own model (N, M), from the planner's modal tails.

    Numpy only: no second model is compiled or run (:mod:`efn_jax._planner`). ``estimate`` is
    relative to the static scale ``S₀`` (``static_scale``, units of D); ``relative_to_max_abs``
    rescales it by the largest |D| the run computed.
    """
    from .._analysis._planner import plan as plan_model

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


def linearity_method(plan: Scene) -> str | None:
    """How the run's linearity report is made: ``"closed"`` or ``"lti"`` (the method of its
    response over the horizon), ``"static"`` (an FRF-only scene: the static numbers at the
    inlet's peak pressure), or ``None`` (no report: ``[output] linearity = "off"``, or a
    nondimensional scene, which has no ``h/L`` or ``A_P``).
    """
    if plan.tables["output"].get("linearity", "warn") == "off" or plan.actuator is None:
        return None
    if plan.T is None:
        return "static"
    method = plan.method if plan.method in ("closed", "lti") else "lti"
    if method == "closed" and not plan.inlet.is_exponential:
        method = "lti"
    return method


def _outputs(
    model, inlet, T, T_pressure, nu, X, snapshots, method, options, pressure_model, linearity
):
    """Every requested output of a run, for one trace.

    Returns:
        ``(response, pressure, frf, snapshots, linearity)``; ``linearity`` is the deflection
        on ``linearity = (T, points)`` that the linearity report reads (``None`` if not asked).
        Where the report's horizon is the response's, both come from one evaluation.
    """
    r = p = f = s = lin = None
    if linearity is not None:
        T_lin, X_lin = linearity
        if T is not None and T_lin is T:
            both = np.concatenate([np.asarray(X, float), X_lin])
            D = _responses.response(model, inlet, T, both, method=method, **options).deflection
            r, lin = D[:, : len(X)], D[:, len(X) :]
        else:
            lin = _responses.response(
                model, inlet, T_lin, X_lin, method=method, **options
            ).deflection
    if T is not None and r is None:
        r = _responses.response(model, inlet, T, X, method=method, **options).deflection
    if T_pressure is not None:
        p = _responses.pressure(model, inlet, T_pressure, X)
    if snapshots is not None:
        s = _responses.response(model, inlet, snapshots[0], snapshots[1], method=method, **options)
        s = s.deflection
    if nu is not None:
        f = _frfs.frf(model, nu, X, pressure=pressure_model).deflection
    return r, p, f, s, lin


def execute(plan: Scene) -> dict:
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
    linearity = None
    if plan.method == "closed" and linearity_method(plan) == "closed":
        # The report's response rides in the same compiled program (its points appended).
        from .._analysis._validity import linearity_points

        linearity = (plan.T, linearity_points())

    t0 = time.perf_counter()
    if plan.method == "closed":
        # The grids are closed over (concrete, as the solvers' checks need them); the model
        # is the one traced argument. (lti builds its hold grid from concrete inlet samples,
        # which an outer trace would hide.)
        # The model was checked when the scene was built, and checked_inputs() leaves the
        # run-time checks out: a program with their host callbacks is never written to the
        # persistent compilation cache, and the next run would compile it again.
        plan.model.checked()
        fused = eqx.filter_jit(lambda model: _outputs(model, *args, pressure_model, linearity))
        with checked_inputs():
            computed = fused(plan.model)
    else:  # lti / ode / pde / fd: their own grids, solvers and step control
        computed = _outputs(plan.model, *args, pressure_model, None)
    r, p, f, s, lin = (None if v is None else np.asarray(v) for v in computed)
    if lin is not None:
        res["linearity_deflection"] = lin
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
