"""Channel-layout design by gradient descent (paper §IV-C; docs/physics.md).

Three pieces are kept apart (the dynamax style): a **parametrisation**
(:mod:`efn_jax._design._parametrisations`) maps unconstrained leaves θ to a layout; an
**objective** (:mod:`efn_jax._design._objective`) is a function ``model -> scalar`` evaluated
on ``base.replace(layout=constrain(θ))`` (:func:`constrained_model`); the **loop** is the
design layer's one optax loop (:func:`efn_jax._design._loop.minimise`: L-BFGS, Adam or any
optax transformation, one compiled step, tolerance, target and non-finite stops, Ctrl-C).
:func:`optimise` adds the rounding ramp, the progress line and the checkpoints (callbacks of
the loop, written by :mod:`efn_jax._io._checkpoints`) and resume; :func:`design` the report,
the verification and the files (:mod:`efn_jax._io._design_files`). Scene files and output
folders are the application layer's (:func:`efn_jax._app._runs.run_design_scene`).

The channel budget (``budget="fixed"`` or ``"follow"``: whether τ follows the layout's channel
length) and the stroke fraction are defined in :mod:`efn_jax._design._objectives`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._layouts import Layout
from .._core._model import Model, describe_beam
from .._io import _checkpoints, _design_files
from . import _loop
from ._objective import AbstractModalMeasure, AbstractObjective, as_objective, prepared
from ._objectives import Eliminate as Eliminate
from ._objectives import Isolate as Isolate
from ._objectives import frequency_rule as frequency_rule
from ._objectives import leakage as leakage
from ._objectives import verify_leakage as verify_leakage
from ._parametrisations import AbstractParametrisation
from ._parametrisations import ChannelCounts as ChannelCounts
from ._parametrisations import SmoothChebyshev as SmoothChebyshev

__all__ = [
    "ChannelCounts",
    "DesignLoss",
    "DesignResult",
    "Eliminate",
    "Isolate",
    "SmoothChebyshev",
    "budget_model",
    "constrained_model",
    "design",
    "frequency_rule",
    "leakage",
    "optimise",
    "verify_leakage",
]

#: The step's traces, shared with the loop (:data:`efn_jax._design._loop.TRACE_COUNT`).
TRACE_COUNT = _loop.TRACE_COUNT

BUDGETS = ("fixed", "follow")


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


def budget_model(base: Model, layout: Layout, budget: str = "fixed") -> Model:
    """``base`` with ``layout``, and τ per the channel budget (module docstring of
    :mod:`efn_jax._design._objectives`): kept (``"fixed"``) or ``τ_ref (S(1)/S_ref)²``
    (``"follow"``). Traceable in the layout."""
    if budget == "follow":
        rule = layout.rule(base.panels, base.order)
        S = rule.integrate(jnp.abs(layout(rule.nodes))) + base.length_ratio
        return base.replace(layout=layout, tau=base.tau * (S / (1.0 + base.length_ratio)) ** 2)
    return base.replace(layout=layout)


def constrained_model(base, parametrisation, theta, budget: str = "fixed"):
    """The model a design evaluates at the unconstrained parameters θ (the one ``constrain``
    step between what is optimised and the model).

    ``layout = parametrisation.constrain(θ)``; the base model's τ is kept (``budget="fixed"``)
    or follows the layout's channel length, ``τ = τ_ref (S(1)/S_ref)²`` (``"follow"``; module
    docstring of :mod:`efn_jax._design._objectives`). Differentiable in θ, so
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
    if budget not in BUDGETS:
        raise ValueError(f"budget must be 'fixed' or 'follow', got {budget!r}")
    return budget_model(base, parametrisation.constrain(theta), budget)


class DesignLoss(eqx.Module):
    """``J(θ, ρ) = objective(constrained_model(base, p, θ)) + p.penalty(θ, ρ)``: what
    :func:`optimise` hands the loop (``ρ`` the rounding weight of the step)."""

    objective: AbstractObjective
    base: Model
    parametrisation: AbstractParametrisation
    budget: str = eqx.field(static=True, default="fixed")

    def __call__(self, theta, weight):
        model = budget_model(self.base, self.parametrisation.constrain(theta), self.budget)
        return self.objective(model) + self.parametrisation.penalty(theta, weight)


# --------------------------------------------------------------------------------------------
# arguments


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


def _check_loop_options(optimizer, learning_rate, steps, tol, target, budget, rounding, every):
    """The numbers of :func:`optimise`, before anything is traced (one line each)."""
    if isinstance(optimizer, str) and optimizer not in _loop.OPTIMIZERS:
        raise ValueError(f"optimizer must be 'lbfgs' or 'adam', got {optimizer!r}")
    if budget not in BUDGETS:
        raise ValueError(f"budget must be 'fixed' or 'follow', got {budget!r}")
    if not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    if not (isinstance(every, int) and every >= 1):
        raise ValueError(f"checkpoint_every must be an integer >= 1, got {every!r}")
    _check_number("learning_rate", learning_rate, 0.0, 1e3, low_open=True)
    _check_number("tol", tol, 0.0, math.inf)
    _check_number("rounding", rounding, 0.0, math.inf)
    if target is not None:
        _check_number("target", target, -math.inf, math.inf)


def _rounding_weight(rounding: float, steps: int):
    """The rounding penalty's weight at each step: ramped linearly to ``rounding`` over the
    first 80 % of the steps (a traced argument of the step: it compiles once)."""
    return lambda done: jnp.asarray(
        rounding * min(1.0, (done + 1) / max(0.8 * steps, 1)), dtype=float
    )


def _saver(out_dir, fingerprint, prefix):
    """``save(θ, state, step, history, status)`` into ``out_dir``'s checkpoint, or ``None``."""
    if out_dir is None:
        return None
    return lambda theta, state, step, history, status: _checkpoints.save_checkpoint(
        out_dir, theta, state, step, history, status, fingerprint, prefix
    )


def _callbacks(line, callback, save, every) -> list:
    """The loop's callbacks, in order: the progress line, the user's ``callback(step,
    value)``, a checkpoint every ``every`` steps."""
    out = [lambda p: line.update(p.step, p.value)]
    if callback is not None:
        out.append(lambda p: callback(p.step, p.value))
    if save is not None:
        out.append(
            lambda p: (
                save(p.theta, p.state, p.step, p.history, "running")
                if p.step % every == 0
                else None
            )
        )
    return out


def optimise(
    objective: Callable,
    base_model: Model,
    parametrisation,
    start="uniform",
    *,
    optimizer="lbfgs",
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
        objective: an objective (:class:`Isolate`, ...) or a traceable ``model -> scalar``.
        base_model: supplies τ, ζ, K, mode counts (its layout is replaced).
        parametrisation: an :class:`~efn_jax._design._parametrisations.AbstractParametrisation`
            (:class:`SmoothChebyshev`, :class:`ChannelCounts`, ...).
        start: passed to ``parametrisation.init``.
        optimizer: ``"lbfgs"`` (``optax.lbfgs`` with its zoom line search), ``"adam"``
            (``optax.adam(learning_rate)``) or any ``optax.GradientTransformation``.
        steps: maximum number of steps (total, counting resumed ones).
        tol: stop when the objective changes by less than ``tol · max(1, |J|)`` over a step.
        target: stop when the objective falls below it.
        budget: ``"fixed"`` or ``"follow"`` (module docstring).
        rounding: final weight ρ of the rounding penalty (ramped linearly over the steps).
        out_dir: checkpoint folder (``checkpoint.eqx``, ``history.json``: every
            ``checkpoint_every`` steps and at the end; :mod:`efn_jax._io._checkpoints`).
        resume: continue from the checkpoint in ``out_dir``.
        progress: write a one-line progress bar to stderr.
        callback: ``callback(step, value)`` after each step; raise StopIteration to stop.
        fingerprint: a hash of the problem (the scene) stored in the checkpoint; a resume
            with another fingerprint is refused (:class:`efn_jax._io._files.CheckpointError`).
        checkpoint_prefix: prepended to the checkpoint's file names (several designs in one
            folder, e.g. ``"network1_"``: ``network1_checkpoint.eqx``).

    Ctrl-C (SIGINT) stops the loop after the current step with status ``"interrupted"``; the
    checkpoint is saved first. Resuming a finished run (converged, target, non-finite)
    returns it unchanged, without another step.

    Returns:
        A :class:`DesignResult` (the last finite iterate; ``status`` says why it stopped).
    """
    _check_loop_options(
        optimizer, learning_rate, steps, tol, target, budget, rounding, checkpoint_every
    )
    if resume and out_dir is None:
        raise ValueError("resume=True needs out_dir (where the checkpoint is)")
    tx = _loop.optimizer_from_name(optimizer, learning_rate)
    theta = parametrisation.init(start)
    model0 = constrained_model(base_model, parametrisation, theta, budget)
    objective = prepared(as_objective(objective), model0)
    value0 = float(objective(model0))
    if not np.isfinite(value0):
        raise ValueError(f"the objective is not finite at the start ({value0!r})")
    step = _loop.CompiledStep(DesignLoss(objective, base_model, parametrisation, budget), tx)
    state, history, done, status = step.init(theta), [], 0, "max_steps"
    if out_dir is not None and resume:
        theta, state, done, history, stored = _checkpoints.load_checkpoint(
            out_dir, theta, state, fingerprint, checkpoint_prefix
        )
        if stored.startswith(_loop.FINISHED):
            status = stored
    start_time = time.perf_counter()
    line = _checkpoints.ProgressLine(steps, start_time, progress)
    save = _saver(out_dir, fingerprint, checkpoint_prefix)
    callbacks = _callbacks(line, callback, save, checkpoint_every)
    ready = lambda w: rounding == 0.0 or w >= rounding
    stop = ([_loop.reached(target)] if target is not None else []) + [_loop.converged(tol, ready)]
    compile_time = 0.0
    if not status.startswith(_loop.FINISHED):  # a finished run is resumed unchanged
        run = _loop.minimise(
            step, theta, steps=steps, args=_rounding_weight(rounding, steps), state=state,
            done=done, history=history,
            stop=stop, callbacks=callbacks, interruptible=True,
        )  # fmt: skip
        theta, state, done, history = run.theta, run.state, run.steps, run.history
        status, compile_time = run.status, run.compile_time
    line.update(done, history[-1] if history else value0, end=True)
    if save is not None:  # the last good iterate (a non-finite step's is discarded)
        save(theta, state, done, history, status)
    model = constrained_model(base_model, parametrisation, theta, budget)
    wall = time.perf_counter() - start_time
    layout = parametrisation.constrain(theta)
    return DesignResult(theta, layout, model, history, status, done, wall, compile_time)


# --------------------------------------------------------------------------------------------
# the documented entry point


def _summary(objective, model, result, model0, before, budget, parametrisation) -> dict:
    return {
        "status": result.status,
        "steps": result.steps,
        "wall_time_s": result.wall_time,
        "compile_time_s": result.compile_time,
        "objective_initial": float(objective(model0)),
        "objective_final": result.history[-1] if result.history else None,
        "objective": objective.describe(),
        "budget": budget,
        "tau": float(result.model.tau),
        "zeta": float(model.zeta),
        "n_modes": model.n_modes,
        "n_pressure_modes": model.n_pressure_modes,
        **describe_beam(model),
        "initial": before,
        "final": objective.report(result.model),
        "layout": parametrisation.describe(result.params),
        "jax_version": jax.__version__,
        "device": str(jax.devices()[0]),
    }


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
        objective: an :class:`Isolate`, :class:`Eliminate` (any objective) or a callable
            ``model -> scalar``.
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
    objective = prepared(as_objective(objective), model)
    parametrisation = parametrisation or SmoothChebyshev(12)
    budget = options.get("budget", "fixed")
    model0 = constrained_model(model, parametrisation, parametrisation.init(start), budget)
    before = objective.report(model0)
    result = optimise(
        objective, model, parametrisation, start, out_dir=out_dir, resume=resume, **options
    )
    if result.status == "interrupted":
        # Ctrl-C: the checkpoint is saved; a report now would look like a finished result.
        result.summary = {"status": result.status, "steps": result.steps}
        return result
    summary = _summary(objective, model, result, model0, before, budget, parametrisation)
    evaluated = result.model
    rounded_layout = parametrisation.rounded_layout(result.params)
    if rounded_layout is not None:
        rounded = budget_model(model, rounded_layout, budget)
        summary["rounded"] = objective.report(rounded)
        summary["rounded"]["tau"] = float(rounded.tau)
        evaluated = rounded
    if isinstance(objective, Isolate):
        from .._core._layouts import ModeIsolating

        reference = model.replace(layout=ModeIsolating(objective.mode))
        summary["mode_isolating_reference"] = objective.report(reference)
    if verify and isinstance(objective, Isolate):
        summary["verification"] = verify_leakage(
            evaluated, objective.mode, inviscid=objective.inviscid, **(verify_options or {})
        )
    result.summary = summary
    if out_dir is not None:
        shown = _figure_data(model0, evaluated, objective) if figures else None
        _design_files.write_files(out_dir, design_files(result, parametrisation, evaluated, shown))
    return result


def design_files(result, parametrisation, evaluated, figure_data=None) -> dict:
    """The files of a design run, ``{name: bytes or text}``: layout.csv/json, summary.json
    and, given :func:`_figure_data`'s numbers, the figures
    (:func:`efn_jax._io._design_files.design_figures`)."""
    X = np.linspace(0.0, 1.0, 501)
    phi = np.asarray(evaluated.layout(jnp.asarray(X)))
    shown = None if figure_data is None else _design_files.design_figures(**figure_data)
    return _design_files.design_files(
        X, phi, parametrisation.describe(result.params), result.summary, shown
    )


def _figure_data(model0, model1, objective) -> dict:
    """What the design figures show: the layout, the tip FRF before and after (at the model's
    own resonances), and for a modal measure the participations ``E_n`` before and after."""
    from .._solvers._frf import frf

    resonances = np.asarray(model1.basis.frequencies(), float)  # the model's own ω_n
    top = float(resonances[-1])
    nu = np.geomspace(0.3, min(300.0, 0.9 * top), 400)
    curves = {
        "initial": np.asarray(frf(model0, nu).tip),
        "optimised": np.asarray(frf(model1, nu).tip),
    }
    participation = None
    if isinstance(objective, AbstractModalMeasure):
        energies = {"initial": objective.energies(model0), "optimised": objective.energies(model1)}
        participation = (np.arange(1, model1.n_modes + 1), energies)
    return {
        "layout": model1.layout,
        "nu": nu,
        "curves": curves,
        "resonances": resonances,
        "participation": participation,
    }
