"""Channel-layout design by gradient descent: the optimiser loop (paper §IV-C; docs/physics.md).

Three pieces are kept apart (the dynamax style): a **parametrisation**
(:mod:`efn_jax._parametrisations`) maps unconstrained leaves θ to a layout; an
**objective** (:mod:`efn_jax._objectives`) is a function ``model -> scalar`` evaluated on
``Model(layout=constrain(θ), τ=…)``; the **loop** here (:func:`optimise`, :func:`design`)
is optax (Adam or L-BFGS) with one jitted step, a progress line, checkpoints, resume,
tolerance and non-finite stops. Scene files and output folders are the application
layer's (:func:`efn_jax._app.run_design_scene`).

The channel budget (``budget="fixed"`` or ``"follow"``: whether τ follows the layout's channel
length) and the stroke fraction are defined in :mod:`efn_jax._objectives`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from .._core._layouts import Layout
from .._core._model import Model, describe_beam
from .._io import _files
from ._objectives import Eliminate as Eliminate
from ._objectives import Isolate as Isolate
from ._objectives import _inviscid_g as _inviscid_g
from ._objectives import frequency_rule as frequency_rule
from ._objectives import leakage as leakage
from ._objectives import modal_energies as modal_energies
from ._objectives import verify_leakage as verify_leakage
from ._parametrisations import ChannelCounts as ChannelCounts
from ._parametrisations import SmoothChebyshev as SmoothChebyshev

__all__ = [
    "ChannelCounts",
    "DesignResult",
    "Eliminate",
    "Isolate",
    "SmoothChebyshev",
    "constrained_model",
    "design",
    "design_files",
    "frequency_rule",
    "leakage",
    "optimise",
    "verify_leakage",
]

# --------------------------------------------------------------------------------------------
# the loop

TRACE_COUNT = {"step": 0}


@dataclasses.dataclass
class DesignResult:
    """What a design run returns.

    Attributes:
        params: the final θ (the best finite iterate).
        layout: ``constrain(params)`` (for :class:`ChannelCounts`, the relaxed layout).
        model: the model with that layout (and τ per the budget).
        history: objective value per step.
        status: ``"converged"``, ``"target"``, ``"max_steps"``, ``"nonfinite: …"`` or
            ``"interrupted"``.
        steps: steps taken (in total, across resumes).
        wall_time: seconds of this run, compile_time: seconds of the first (compiling) step.
        summary: the report (objective values, leakage, rounding, verification…).
    """

    params: jax.Array
    layout: Layout
    model: Model
    history: list
    status: str
    steps: int
    wall_time: float
    compile_time: float
    summary: dict = dataclasses.field(default_factory=dict)


def _model_for(base, parametrisation, budget, theta, layout=None):
    layout = parametrisation.constrain(theta) if layout is None else layout
    tau = base.tau
    if budget == "follow":
        rule = layout.rule(base.panels, base.order)
        S = rule.integrate(jnp.abs(layout(rule.nodes))) + base.length_ratio
        tau = base.tau * (S / (1.0 + base.length_ratio)) ** 2
    return eqx.tree_at(lambda m: (m.layout, m.tau), base, (layout, tau))


def constrained_model(base, parametrisation, theta, budget: str = "fixed"):
    """The model a design evaluates at the unconstrained parameters θ (the one ``constrain``
    step between what is optimised and the model).

    ``layout = parametrisation.constrain(θ)``; the base model's τ is kept (``budget="fixed"``)
    or follows the layout's channel length, ``τ = τ_ref (S(1)/S_ref)²`` (``"follow"``; module
    docstring of :mod:`efn_jax._objectives`). Differentiable in θ, so
    ``jax.grad(lambda θ: objective(constrained_model(base, p, θ)))`` is what :func:`optimise`
    descends.

    Args:
        base: the :class:`~efn_jax.Model` supplying τ, ζ, K and the mode counts.
        parametrisation: e.g. :class:`SmoothChebyshev` or :class:`ChannelCounts`.
        theta: unconstrained parameters, the parametrisation's shape.
        budget: ``"fixed"`` or ``"follow"``.

    Returns:
        A :class:`~efn_jax.Model` with the constrained layout.

    Example:
        >>> import jax.numpy as jnp, efn_jax as ej
        >>> base = ej.Model(tau=1e-2, zeta=0.11, n_modes=4, n_pressure_modes=8)
        >>> p = ej.SmoothChebyshev(3)
        >>> model = ej.constrained_model(base, p, p.init("uniform"))
        >>> type(model.layout).__name__, float(model.tau)
        ('Chebyshev', 0.01)
    """
    if budget not in ("fixed", "follow"):
        raise ValueError(f"budget must be 'fixed' or 'follow', got {budget!r}")
    return _model_for(base, parametrisation, budget, theta)


def _save_checkpoint(out_dir, theta, state, step, history, status, fingerprint=None, prefix=""):
    import io

    target = _files.store(out_dir)
    buffer = io.BytesIO()
    eqx.tree_serialise_leaves(buffer, (theta, state, jnp.asarray(step)))
    target.write_live(f"{prefix}checkpoint.eqx", buffer.getvalue())
    record = {"step": step, "history": history, "status": status, "scene_hash": fingerprint}
    target.write_live(f"{prefix}history.json", _files.json_text(record))


#: Statuses of a run that is over: ``--resume`` returns it unchanged instead of stepping on.
_FINISHED = ("converged", "target", "nonfinite", "stopped by callback")


def _load_checkpoint(out_dir, theta, state, fingerprint=None, prefix=""):
    """``(theta, state, step, history, status)`` from a checkpoint folder.

    Raises:
        CheckpointError: a missing or unreadable file (one line naming it), or a checkpoint
            written for another scene (``fingerprint`` differs from the stored one).
    """
    folder = _files.store(out_dir).folder
    checkpoint = folder / f"{prefix}checkpoint.eqx"
    record_file = folder / f"{prefix}history.json"
    redo = "delete it, or start again without --resume (with --force)"
    for path in (checkpoint, record_file):
        if not path.is_file():
            raise _files.CheckpointError(f"{path}: not found, cannot resume; {redo}")
    try:
        record = json.loads(record_file.read_text("utf-8"))
        history = [float(v) for v in record["history"]]
        recorded_step = int(record["step"])
        status = str(record.get("status", "running"))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise _files.CheckpointError(
            f"{record_file}: unreadable (truncated, empty or not written by efn-jax); {redo}"
        ) from None
    stored = record.get("scene_hash")
    if fingerprint is not None and stored is not None and stored != fingerprint:
        raise _files.CheckpointError(
            f"{checkpoint}: written for a different scene (scene hash {str(stored)[:12]}, "
            f"now {fingerprint[:12]}); a changed [design] or model cannot continue this run: "
            "start again without --resume (with --force), or restore the scene"
        )
    like = (theta, state, jnp.asarray(0))
    try:
        theta, state, step = eqx.tree_deserialise_leaves(checkpoint, like)
    except Exception:
        raise _files.CheckpointError(
            f"{checkpoint}: unreadable (truncated, empty, corrupt or from another design); {redo}"
        ) from None
    if int(step) != recorded_step or len(history) != recorded_step:
        raise _files.CheckpointError(
            f"{checkpoint}: step {int(step)} disagrees with {record_file.name} (step "
            f"{recorded_step}, {len(history)} values): the run was killed while saving; {redo}"
        )
    return theta, state, int(step), history, status


class _StopOnSigint:
    """Turn Ctrl-C into a request to stop after the current step (a second Ctrl-C aborts).

    Only the main thread can own signal handlers; elsewhere Ctrl-C keeps its default effect.
    """

    def __init__(self):
        self.requested = False
        self._previous = None

    def _handler(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self):
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


class _ProgressLine:
    """The design loop's one-line progress on stderr, redrawn at most every ``interval`` s.

    Steps of a small design take microseconds: a line per step would write megabytes per
    minute to the terminal (or fill a pipe that nobody reads, which blocks the run, Ctrl-C
    included).
    """

    def __init__(self, steps, start, enabled, interval=0.1):
        self.steps, self.start, self.enabled, self.interval = steps, start, enabled, interval
        self._shown_at = -math.inf

    def update(self, step, value, end=False):
        if not self.enabled:
            return
        now = time.perf_counter()
        if not end and step != 1 and now - self._shown_at < self.interval:
            return
        self._shown_at = now
        width = 24
        done = int(width * step / max(self.steps, 1))
        rate = step / max(now - self.start, 1e-9)
        sys.stderr.write(
            f"\r  design [{'#' * done}{'.' * (width - done)}] {step}/{self.steps} "
            f"objective {value: .6e}  {rate:.1f} it/s"
        )
        if end:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _check_number(name, value, low, high, low_open=False) -> None:
    """Raise ``ValueError`` unless ``value`` is a finite real number in the range."""
    import numbers

    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"design: {name} must be a real number, got {value!r}")
    value = float(value)
    inside = (value > low if low_open else value >= low) and value <= high
    if not (math.isfinite(value) and inside):
        lo = "(" if low_open else "["
        raise ValueError(
            f"design: {name} must be finite and in {lo}{low:g}, {high:g}], got {value!r}"
        )


def _check_design_call(objective, start, options) -> None:
    """The arguments of :func:`design` that fail before anything is traced (one line each)."""
    import inspect

    from .._core._validate import suggest

    if not callable(objective):
        raise TypeError(f"design: objective must be callable (model -> scalar), got {objective!r}")
    valid = [k for k in inspect.signature(optimise).parameters if k not in _NOT_OPTIONS]
    for key in options:
        if key not in valid:
            raise TypeError(
                f"design: unknown option {key!r}{suggest(key, valid)}; valid: {', '.join(valid)}"
            )
    for name, low, high, low_open in (
        ("learning_rate", 0.0, 1e3, True),
        ("tol", 0.0, math.inf, False),
        ("rounding", 0.0, math.inf, False),
    ):
        if name in options:
            _check_number(name, options[name], low, high, low_open=low_open)
    if options.get("target") is not None:
        _check_number("target", options["target"], -math.inf, math.inf)
    if isinstance(start, str):
        k = start.split(":", 1)[1] if start.startswith("mode:") else ""
        if start != "uniform" and not (k.isdigit() and int(k) >= 1):
            raise ValueError(
                f"design: start must be 'uniform', 'mode:K' with an integer K >= 1, or an "
                f"array θ, got {start!r}"
            )


#: parameters of :func:`optimise` that :func:`design` passes itself
_NOT_OPTIONS = ("objective", "base_model", "parametrisation", "start", "out_dir", "resume")


def optimise(
    objective: Callable,
    base_model: Model,
    parametrisation,
    start="uniform",
    *,
    optimizer: str = "lbfgs",
    learning_rate: float = 0.05,
    steps: int = 200,
    tol: float = 1e-10,
    target: float | None = None,
    budget: str = "fixed",
    rounding: float = 0.0,
    out_dir=None,
    checkpoint_every: int = 10,
    resume: bool = False,
    progress: bool = True,
    callback: Callable | None = None,
    fingerprint: str | None = None,
    checkpoint_prefix: str = "",
) -> DesignResult:
    """Minimise ``objective(model(constrain(θ)))`` over θ with optax.

    Args:
        objective: ``model -> scalar`` (traceable).
        base_model: supplies τ, ζ, K, mode counts (its layout is replaced).
        parametrisation: :class:`SmoothChebyshev`, :class:`ChannelCounts` or any object with
            ``init(start)``, ``constrain(θ) -> Layout`` and ``penalty(θ, weight)``.
        start: passed to ``parametrisation.init``.
        optimizer: ``"lbfgs"`` (``optax.lbfgs`` with its zoom line search) or ``"adam"``.
        steps: maximum number of steps (total, counting resumed ones).
        tol: stop when the objective changes by less than ``tol · max(1, |J|)`` over a step.
        target: stop when the objective falls below it.
        budget: ``"fixed"`` or ``"follow"`` (module docstring).
        rounding: final weight ρ of the rounding penalty (ramped linearly over the steps).
        out_dir: checkpoint folder (``checkpoint.eqx`` + ``history.json``, written atomically
            every ``checkpoint_every`` steps and at the end).
        resume: continue from the checkpoint in ``out_dir``.
        progress: write a one-line progress bar to stderr.
        callback: ``callback(step, value)`` after each step; raise StopIteration to stop.
        fingerprint: a hash of the problem (the scene) stored in the checkpoint; a resume
            with another fingerprint is refused (:class:`efn_jax._files.CheckpointError`).
        checkpoint_prefix: prepended to the checkpoint's file names (several designs in one
            folder, e.g. ``"network1_"``: ``network1_checkpoint.eqx``).

    Ctrl-C (SIGINT) stops the loop after the current step with status ``"interrupted"``; the
    checkpoint is saved first. Resuming a finished run (converged, target, non-finite)
    returns it unchanged, without another step.

    Returns:
        A :class:`DesignResult` (the last finite iterate; ``status`` says why it stopped).
    """
    if optimizer not in ("lbfgs", "adam"):
        raise ValueError(f"optimizer must be 'lbfgs' or 'adam', got {optimizer!r}")
    if budget not in ("fixed", "follow"):
        raise ValueError(f"budget must be 'fixed' or 'follow', got {budget!r}")
    if not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    if not (isinstance(checkpoint_every, int) and checkpoint_every >= 1):
        raise ValueError(f"checkpoint_every must be an integer >= 1, got {checkpoint_every!r}")
    _check_number("learning_rate", learning_rate, 0.0, 1e3, low_open=True)
    _check_number("tol", tol, 0.0, math.inf)
    _check_number("rounding", rounding, 0.0, math.inf)
    if target is not None:
        _check_number("target", target, -math.inf, math.inf)
    if resume and out_dir is None:
        raise ValueError("resume=True needs out_dir (where the checkpoint is)")
    theta = parametrisation.init(start)
    model0 = _model_for(base_model, parametrisation, budget, theta)
    if hasattr(objective, "check"):
        objective.check(model0)
    value0 = float(objective(model0))
    if not np.isfinite(value0):
        raise ValueError(f"the objective is not finite at the start ({value0!r})")

    tx = optax.lbfgs() if optimizer == "lbfgs" else optax.adam(learning_rate)
    # Strong-typed leaves: optax's initial state has weak-typed scalars that its update returns
    # strong, which would make the jitted step compile twice.
    state = jax.tree.map(
        lambda x: jnp.asarray(x, dtype=x.dtype) + jnp.zeros((), x.dtype), tx.init(theta)
    )

    def loss(theta, weight):
        model = _model_for(base_model, parametrisation, budget, theta)
        return objective(model) + parametrisation.penalty(theta, weight)

    @eqx.filter_jit
    def step_fn(theta, state, weight):
        TRACE_COUNT["step"] += 1  # Python side effect: runs once per trace
        if optimizer == "lbfgs":
            value_fn = lambda p: loss(p, weight)
            value, grad = optax.value_and_grad_from_state(value_fn)(theta, state=state)
            updates, state = tx.update(
                grad, state, theta, value=value, grad=grad, value_fn=value_fn
            )
        else:
            value, grad = jax.value_and_grad(loss)(theta, weight)
            updates, state = tx.update(grad, state, theta)
        return optax.apply_updates(theta, updates), state, value

    history: list[float] = []
    done = 0
    status = "max_steps"
    if out_dir is not None and resume:
        theta, state, done, history, stored = _load_checkpoint(
            out_dir, theta, state, fingerprint, checkpoint_prefix
        )
        if stored.startswith(_FINISHED):
            status = stored

    start_time = time.perf_counter()
    compile_time = 0.0
    good = (theta, state)
    sigint = _StopOnSigint()
    progress_line = _ProgressLine(steps, start_time, progress)
    try:
        with sigint:
            while done < steps and not status.startswith(_FINISHED):
                if sigint.requested:
                    break
                weight = jnp.asarray(
                    rounding * min(1.0, (done + 1) / max(0.8 * steps, 1)), dtype=float
                )
                t0 = time.perf_counter()
                new_theta, new_state, value = step_fn(theta, state, weight)
                value = float(value)
                if done == 0 or compile_time == 0.0:
                    compile_time = time.perf_counter() - t0
                finite = np.isfinite(value) and bool(jnp.all(jnp.isfinite(new_theta)))
                if not finite:
                    # The objective is evaluated at the incoming iterate, so the iterate that made
                    # it non-finite is the current θ: fall back to the one before it.
                    theta, state = good
                    done = max(done - 1, 0)
                    history = history[:done]
                    status = (
                        f"nonfinite: step {done + 2} gave objective {value!r} (or non-finite "
                        f"parameters); kept the last good iterate (step {done})"
                    )
                    break
                good = (theta, state)
                theta, state = new_theta, new_state
                history.append(value)
                done += 1
                progress_line.update(done, value)
                if callback is not None:
                    callback(done, value)
                if out_dir is not None and done % checkpoint_every == 0:
                    _save_checkpoint(
                        out_dir,
                        theta,
                        state,
                        done,
                        history,
                        "running",
                        fingerprint,
                        checkpoint_prefix,
                    )
                if target is not None and value <= target:
                    status = "target"
                    break
                if len(history) >= 2 and abs(history[-1] - history[-2]) <= tol * max(
                    1.0, abs(value)
                ):
                    if rounding == 0.0 or weight >= rounding:
                        status = "converged"
                        break
    except KeyboardInterrupt:
        status = "interrupted"
    except StopIteration:
        status = "stopped by callback"
    if sigint.requested:
        status = "interrupted"
    progress_line.update(done, history[-1] if history else value0, end=True)
    if status.startswith("nonfinite"):
        # The iterate of the failed step is discarded; the checkpoint on disk stays the last good.
        if out_dir is not None:
            _save_checkpoint(
                out_dir, theta, state, done, history, status, fingerprint, checkpoint_prefix
            )
    elif out_dir is not None:
        _save_checkpoint(
            out_dir, theta, state, done, history, status, fingerprint, checkpoint_prefix
        )
    wall = time.perf_counter() - start_time
    layout = parametrisation.constrain(theta)
    return DesignResult(
        params=theta,
        layout=layout,
        model=_model_for(base_model, parametrisation, budget, theta),
        history=history,
        status=status,
        steps=done,
        wall_time=wall,
        compile_time=compile_time,
    )


# --------------------------------------------------------------------------------------------
# the documented entry point


def _report(objective, model):
    if hasattr(objective, "report"):
        return objective.report(model)
    return {"objective": float(objective(model))}


def design(
    objective: Callable,
    model: Model,
    parametrisation=None,
    start="uniform",
    *,
    out_dir=None,
    resume: bool = False,
    verify: bool = True,
    verify_options: dict | None = None,
    figures: bool = True,
    **options,
) -> DesignResult:
    """Design a channel layout: optimise, evaluate (rounded, if discrete), verify, write.

    Args:
        objective: an :class:`Isolate`, :class:`Eliminate` or a callable ``model -> scalar``.
        model: the base :class:`Model` (τ, ζ, K, N, M; its layout is replaced).
        parametrisation: default ``SmoothChebyshev(12)``.
        start: initial design (``"uniform"``, ``"mode:K"`` or θ).
        out_dir: write ``checkpoint.eqx``, ``history.json``, ``layout.csv``, ``layout.json``,
            ``summary.json`` and figures (``layout.png``, ``frf.png``, ``participation.png``).
        resume: continue from ``out_dir``'s checkpoint.
        verify: for an isolation objective, recompute the bump leakage from a time response
            (:func:`verify_leakage`) and record both values.
        **options: passed to :func:`optimise` (optimizer, steps, learning_rate, tol, target,
            budget, rounding, checkpoint_every, progress).

    Returns:
        A :class:`DesignResult` whose ``summary`` is what ``summary.json`` holds.

    Example:
        >>> import efn_jax
        >>> from efn_jax import Isolate, SmoothChebyshev, design
        >>> base = efn_jax.Model(tau=1e-6, zeta=0.11, n_modes=10, n_pressure_modes=20)
        >>> r = design(Isolate(2, band=(0, 91), inviscid=True), base, SmoothChebyshev(9),
        ...            steps=150, progress=False, verify=False)  # doctest: +SKIP
    """
    _check_design_call(objective, start, options)
    parametrisation = parametrisation or SmoothChebyshev(12)
    budget = options.get("budget", "fixed")
    if hasattr(objective, "check"):
        objective.check(model)
    theta0 = parametrisation.init(start)
    model0 = _model_for(model, parametrisation, budget, theta0)
    before = _report(objective, model0)
    result = optimise(
        objective, model, parametrisation, start, out_dir=out_dir, resume=resume, **options
    )
    if result.status == "interrupted":
        # Ctrl-C: the checkpoint is saved; a report now would look like a finished result.
        result.summary = {"status": result.status, "steps": result.steps}
        return result
    summary = {
        "status": result.status,
        "steps": result.steps,
        "wall_time_s": result.wall_time,
        "compile_time_s": result.compile_time,
        "objective_initial": float(objective(model0)),
        "objective_final": result.history[-1] if result.history else None,
        "objective": objective.describe() if hasattr(objective, "describe") else "callable",
        "budget": budget,
        "tau": float(result.model.tau),
        "zeta": float(model.zeta),
        "n_modes": model.n_modes,
        "n_pressure_modes": model.n_pressure_modes,
        **describe_beam(model),
        "initial": before,
        "final": _report(objective, result.model),
        "layout": parametrisation.describe(result.params),
        "jax_version": jax.__version__,
        "device": str(jax.devices()[0]),
    }
    evaluated = result.model
    if isinstance(parametrisation, ChannelCounts):
        rounded = _model_for(
            model,
            parametrisation,
            budget,
            result.params,
            layout=parametrisation.rounded_layout(result.params),
        )
        summary["rounded"] = _report(objective, rounded)
        summary["rounded"]["tau"] = float(rounded.tau)
        evaluated = rounded
    if isinstance(objective, Isolate):
        from .._core._layouts import ModeIsolating

        reference = eqx.tree_at(lambda m: m.layout, model, ModeIsolating(objective.mode))
        summary["mode_isolating_reference"] = _report(objective, reference)
    if verify and isinstance(objective, Isolate):
        summary["verification"] = verify_leakage(
            evaluated, objective.mode, inviscid=objective.inviscid, **(verify_options or {})
        )
    result.summary = summary
    if out_dir is not None:
        files = design_files(result, parametrisation, model0, evaluated, objective, figures)
        if isinstance(out_dir, _files.RunFolder):
            for name, data in files.items():
                out_dir.write(name, data)
        else:
            write_outputs(out_dir, result, parametrisation, model0, evaluated, objective, figures)
    return result


def design_files(result, parametrisation, model0, evaluated, objective, figures=True):
    """The files of a design run, ``{name: bytes or text}``: layout.csv/json, summary.json
    and (optionally) the figures (:func:`design_figures`)."""
    X = np.linspace(0.0, 1.0, 501)
    phi = np.asarray(evaluated.layout(jnp.asarray(X)))
    files = {
        "layout.csv": "X,Phi\n" + "".join(f"{x:.6f},{p:.12g}\n" for x, p in zip(X, phi)),
        "layout.json": _files.json_text(parametrisation.describe(result.params)),
        "summary.json": _files.json_text(result.summary),
    }
    if figures:
        files.update(design_figures(model0, evaluated, objective))
    return files


def write_outputs(out_dir, result, parametrisation, model0, evaluated, objective, figures=True):
    """Write :func:`design_files` into ``out_dir`` (each file atomically)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in design_files(
        result, parametrisation, model0, evaluated, objective, figures
    ).items():
        _files.write_atomic(out / name, data)


def design_figures(model0, model1, objective) -> dict[str, bytes]:
    """Φ and the channel sketch, FRF before/after, modal participation bars (PNG bytes)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from .._io import _plot
    from .._solvers._frf import frf

    files = {}
    fig = _plot.plot_layout(model1.layout, title="optimised layout")
    files["layout.png"] = _plot.png_bytes(fig)
    resonances = np.asarray(model1.basis.frequencies(), float)  # the model's own ω_n
    top = float(resonances[-1])
    nu = np.geomspace(0.3, min(300.0, 0.9 * top), 400)
    curves = {
        "initial": np.asarray(frf(model0, nu).tip),
        "optimised": np.asarray(frf(model1, nu).tip),
    }
    fig = _plot.plot_frf(nu, curves, title="tip FRF before/after", resonances=resonances)
    files["frf.png"] = _plot.png_bytes(fig)
    if hasattr(objective, "energies"):
        fig, axes = _plot.figure(1, 1)
        ax = axes[0, 0]
        n = np.arange(1, model1.n_modes + 1)
        for shift, (label, m) in zip((-0.2, 0.2), (("initial", model0), ("optimised", model1))):
            E = np.asarray(objective.energies(m))
            ax.bar(n + shift, np.maximum(E / E.sum(), 1e-18), width=0.4, label=label)
        ax.set_yscale("log")
        ax.set_xlabel("mode n")
        ax.set_ylabel("participation $E_n/\\Sigma E$")
        ax.legend()
        files["participation.png"] = _plot.png_bytes(fig)
    return files
