"""The one optimisation loop: any optax transformation, one compiled step, stopping rules.

Every minimisation of the design layer — a layout design (:func:`efn_jax.optimise`), the rounds
of a leakage–stroke front (:func:`efn_jax.trace_front`), the refinement of chamber positions
(:func:`efn_jax.refine_pattern`) — is :func:`minimise` of a loss ``loss(θ, args) -> scalar``:

* the **optimizer** is any :class:`optax.GradientTransformation` (names are parsed at the
  edge by :func:`optimizer_from_name`: ``"lbfgs"`` is ``optax.lbfgs()`` with its zoom line
  search, ``"adam"`` is ``optax.adam(learning_rate)``). A transformation that keeps the value
  and gradient of its line search in its state (``optax.lbfgs``, the backtracking line
  searches, :func:`projected_descent`) gets them back through
  :func:`optax.value_and_grad_from_state` and is given ``value``, ``grad`` and ``value_fn``;
* one **compiled step** ``(θ, state, args) -> (θ', state', J(θ))`` (:class:`CompiledStep`):
  ``args`` (a pytree of numbers: a penalty weight, a floor and a multiplier) are traced, so a
  step compiles once per loss, however ``args`` change. With ``cache=True`` the loss itself is
  an argument too: the step is kept in a module-level cache keyed by the loss's structure (its
  static settings, its arrays' shapes) and every array of it is traced — τ, ζ, a band's rule,
  targets — so a second design of the same shapes compiles nothing (numbers may then round
  differently from a per-loss compile, by an ulp). The default compiles the loss's numbers in,
  as the designs recorded in ``design/results`` were made;
* the **driver** (:func:`minimise`) steps on the host: it stops on ``steps``, on a stopping
  rule (:func:`converged`, :func:`reached`, :func:`quiet`), on a non-finite value (rolling
  back to the last good iterate, or keeping the current one), when a transformation reports
  that it is ``stalled``, on Ctrl-C (``interruptible``: after the current step) or when a
  callback raises; it reports each step to callbacks (progress lines and checkpoints are
  callbacks, written by :mod:`efn_jax._io._checkpoints`, not here) and returns a
  :class:`LoopResult`.

Example:
    >>> import jax.numpy as jnp
    >>> from efn_jax._design._loop import minimise, optimizer_from_name, converged
    >>> r = minimise(lambda x, args: jnp.sum((x - 3.0) ** 2), jnp.zeros(2),
    ...              optimizer=optimizer_from_name("lbfgs"), steps=20, stop=[converged(1e-12)])
    >>> r.status, [round(float(v), 6) for v in r.theta]
    ('converged', [3.0, 3.0])
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

__all__ = [
    "OPTIMIZERS",
    "CompiledStep",
    "LoopResult",
    "Progress",
    "converged",
    "initial_state",
    "minimise",
    "optimizer_from_name",
    "projected_descent",
    "quiet",
    "reached",
]

#: The optimizers a name selects (scene files, keyword arguments).
OPTIMIZERS = ("lbfgs", "adam")

#: Traces of the compiled step (a Python side effect: it runs once per compilation).
TRACE_COUNT = {"step": 0}

#: Statuses of a loop that is over for good (a resumed run with one of them takes no step).
FINISHED = ("converged", "target", "nonfinite", "stopped by callback", "stalled")


@functools.lru_cache(maxsize=32)
def _named(name: str, learning_rate: float) -> optax.GradientTransformation:
    if name == "lbfgs":
        return optax.lbfgs()
    return optax.adam(learning_rate)


def optimizer_from_name(optimizer="lbfgs", learning_rate: float = 0.05):
    """An optax transformation from a name (``"lbfgs"``, ``"adam"``), or ``optimizer`` itself.

    The named ones are built once per (name, learning rate): the same object each time, so
    a cached step (:class:`CompiledStep` with ``cache=True``) finds it again.

    Raises:
        ValueError: an unknown name; TypeError: neither a name nor a transformation.
    """
    if isinstance(optimizer, optax.GradientTransformation):
        return optimizer
    if isinstance(optimizer, str):
        if optimizer not in OPTIMIZERS:
            raise ValueError(
                f"optimizer must be 'lbfgs', 'adam' or an optax.GradientTransformation, got "
                f"{optimizer!r}"
            )
        return _named(optimizer, float(learning_rate))
    raise TypeError(
        f"optimizer must be 'lbfgs', 'adam' or an optax.GradientTransformation, got {optimizer!r}"
    )


def initial_state(optimizer, theta):
    """``optimizer.init(θ)`` with strong-typed leaves.

    optax's initial states hold weak-typed scalars that its updates return strong, which would
    make a compiled step compile twice (once for the first step, once for the rest).
    """
    return jax.tree.map(
        lambda x: jnp.asarray(x, dtype=x.dtype) + jnp.zeros((), x.dtype), optimizer.init(theta)
    )


def _update(loss, optimizer, theta, state, args):
    """One step of ``optimizer`` on ``loss(·, args)`` from ``(θ, state)``: ``(θ', state', J(θ))``."""
    TRACE_COUNT["step"] += 1  # Python side effect: runs once per trace
    value_fn = lambda p: loss(p, args)
    stored = (
        optax.tree.get(state, "value") is not None and optax.tree.get(state, "grad") is not None
    )
    if stored:  # a line search kept J and ∇J of the accepted point: reuse them
        value, grad = optax.value_and_grad_from_state(value_fn)(theta, state=state)
        updates, state = optimizer.update(
            grad, state, theta, value=value, grad=grad, value_fn=value_fn
        )
    else:
        value, grad = jax.value_and_grad(value_fn)(theta)
        updates, state = optimizer.update(grad, state, theta)
    return optax.apply_updates(theta, updates), state, value


@eqx.filter_jit
def _cached_step(loss, optimizer, theta, state, args):
    # Module level: the compiled program is cached by the structure of (loss, optimizer, θ,
    # state, args) — static settings and array shapes — with every array traced.
    return _update(loss, optimizer, theta, state, args)


class CompiledStep:
    """``(θ, state, args) -> (θ', state', J(θ))`` for one loss and optimizer, compiled once.

    Args:
        loss: ``loss(θ, args) -> scalar`` (an :class:`equinox.Module` or any callable).
        optimizer: an optax transformation (:func:`optimizer_from_name`).
        cache: trace the loss's arrays and keep the program in the module-level cache keyed
            by structure (module docstring); default: the loss's numbers are compiled in.
    """

    def __init__(self, loss, optimizer, cache: bool = False):
        self.loss, self.optimizer = loss, optimizer
        self._step: Callable
        if cache:
            self._step = functools.partial(_cached_step, loss, optimizer)
        else:
            self._step = eqx.filter_jit(
                lambda theta, state, args: _update(loss, optimizer, theta, state, args)
            )

    def init(self, theta):
        """The optimizer's initial state at θ (:func:`initial_state`)."""
        return initial_state(self.optimizer, theta)

    def __call__(self, theta, state, args):
        return self._step(theta, state, args)


class Progress(NamedTuple):
    """What a callback of :func:`minimise` is told after each step.

    Attributes:
        step: steps done (in total, counting a resumed run's); value: ``J`` at the iterate
            the step started from; theta, state: the new iterate and optimizer state;
            history: every value so far (``history[-1] == value``).
    """

    step: int
    value: float
    theta: Any
    state: Any
    history: list


@dataclasses.dataclass
class LoopResult:
    """What :func:`minimise` returns.

    Attributes:
        theta, state: the final iterate and optimizer state (after a non-finite value: the
            last good one, or the current one, as ``nonfinite`` says).
        steps: steps done (in total); history: ``J`` per step.
        status: ``"max_steps"``, a stopping rule's status (``"converged"``, ``"target"``),
            ``"nonfinite: …"``, ``"stalled"``, ``"interrupted"`` or ``"stopped by callback"``.
        compile_time: seconds of this call's first step (which compiles).
    """

    theta: Any
    state: Any
    steps: int
    history: list
    status: str
    compile_time: float


def converged(tol: float, ready: Callable[[Any], bool] | None = None):
    """Stop (``"converged"``) when ``|J_k − J_{k−1}| ≤ tol · max(1, |J_k|)`` (and ``ready(args)``)."""

    def rule(history, args):
        if len(history) >= 2 and abs(history[-1] - history[-2]) <= tol * max(1.0, abs(history[-1])):
            if ready is None or ready(args):
                return "converged"
        return None

    return rule


def reached(target: float):
    """Stop (``"target"``) when ``J_k ≤ target``."""
    return lambda history, args: "target" if history[-1] <= target else None


def quiet(tol: float, count: int = 3, after: int = 5):
    """Stop (``"converged"``) after ``count`` quiet steps in a row (``|ΔJ| ≤ tol · max(1, |J|)``),
    never within the first ``after`` steps of the call (a fresh L-BFGS state creeps for a few)."""

    def rule(history, args):
        run = 0
        for k in range(len(history) - 1, -1, -1):
            previous = history[k - 1] if k > 0 else math.inf
            if abs(previous - history[k]) > tol * max(1.0, abs(history[k])):
                break
            run += 1
        return "converged" if len(history) - 1 >= after and run >= count else None

    return rule


class _StopOnSigint:
    """Turn Ctrl-C into a request to stop after the current step (a second Ctrl-C aborts).

    Only the main thread can own signal handlers; elsewhere Ctrl-C keeps its default effect.
    """

    def __init__(self, enabled: bool = True):
        self.enabled, self.requested, self._previous = enabled, False, None

    def _handler(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self):
        import signal
        import threading

        if self.enabled and threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


def _finite(value, theta) -> bool:
    return bool(np.isfinite(value)) and all(
        bool(jnp.all(jnp.isfinite(leaf))) for leaf in jax.tree.leaves(theta)
    )


def _stalled(state) -> bool:
    flag = optax.tree.get(state, "stalled")
    return flag is not None and bool(flag)


def minimise(
    loss,
    theta,
    *,
    optimizer=None,
    steps: int,
    args: Any = None,
    state=None,
    done: int = 0,
    history: Sequence[float] = (),
    stop: Sequence[Callable] = (),
    callbacks: Sequence[Callable[[Progress], None]] = (),
    nonfinite: str = "rollback",
    interruptible: bool = False,
) -> LoopResult:
    """Minimise ``loss(θ, args)`` from θ by steps of an optax transformation (module doc).

    Args:
        loss: ``loss(θ, args) -> scalar``, or a :class:`CompiledStep` (reused across calls:
            a front's rounds compile once).
        theta: the start (any pytree of arrays).
        optimizer: an optax transformation (with a loss; a :class:`CompiledStep` has its own).
        steps: the most steps, in total (a resumed run counts its ``done`` ones).
        args: the loss's second argument, or a callable ``step -> args`` (``step`` = steps
            done before this one; e.g. a penalty weight ramped over the run).
        state: the optimizer state to continue from (default a fresh one at θ).
        done, history: a resumed run's steps and values.
        stop: rules ``rule(history, args) -> status | None``, asked after each step.
        callbacks: ``callback(Progress)`` after each step, before the rules; one that raises
            ``StopIteration`` stops the loop (``"stopped by callback"``), ``KeyboardInterrupt``
            interrupts it (``"interrupted"``).
        nonfinite: on a non-finite value or iterate, ``"rollback"`` returns the iterate before
            the one that gave it (its step is not counted) or ``"keep"`` the current one.
        interruptible: Ctrl-C (SIGINT) stops after the current step (``"interrupted"``).

    Returns:
        A :class:`LoopResult`.
    """
    step = loss if isinstance(loss, CompiledStep) else CompiledStep(loss, optimizer)
    state = step.init(theta) if state is None else state
    args_at = args if callable(args) else (lambda k: args)
    history = list(history)
    status, compile_time = "max_steps", 0.0
    good = (theta, state)
    sigint = _StopOnSigint(interruptible)
    try:
        with sigint:
            while done < steps and not sigint.requested:
                step_args = args_at(done)
                t0 = time.perf_counter()
                new_theta, new_state, value = step(theta, state, step_args)
                value = float(value)
                if compile_time == 0.0:
                    compile_time = time.perf_counter() - t0
                if not _finite(value, new_theta):
                    if nonfinite == "rollback":
                        # J is evaluated at the incoming iterate, so the iterate that made it
                        # non-finite is the current θ: fall back to the one before it.
                        theta, state = good
                        done = max(done - 1, 0)
                        history = history[:done]
                        status = (
                            f"nonfinite: step {done + 2} gave objective {value!r} (or non-finite "
                            f"parameters); kept the last good iterate (step {done})"
                        )
                    else:
                        status = f"nonfinite: step {done + 1} gave objective {value!r}"
                    break
                if _stalled(new_state):  # the transformation found no descent: θ is final
                    status = "stalled"
                    break
                good = (theta, state)
                theta, state = new_theta, new_state
                history.append(value)
                done += 1
                for callback in callbacks:
                    callback(Progress(done, value, theta, state, history))
                reason = next((r for r in (rule(history, step_args) for rule in stop) if r), None)
                if reason is not None:
                    status = reason
                    break
    except KeyboardInterrupt:
        status = "interrupted"
    except StopIteration:
        status = "stopped by callback"
    if sigint.requested:
        status = "interrupted"
    return LoopResult(theta, state, done, history, status, compile_time)


# --------------------------------------------------------------------------------------------
# a projected descent with backtracking (chamber positions between walls)


class ProjectedDescentState(NamedTuple):
    """State of :func:`projected_descent`: the trial step length, ``J`` and ``∇J`` of the
    current point (kept for :func:`optax.value_and_grad_from_state`), and whether the last
    step found no descent."""

    length: jax.Array
    value: jax.Array
    grad: Any
    stalled: jax.Array


def projected_descent(
    project: Callable, first: float, grow: float = 1.5, shrink: float = 0.5, least: float = 1e-4
) -> optax.GradientTransformationExtraArgs:
    """Projected gradient descent with backtracking, as an optax transformation.

    From x with ``J(x)`` and ``g = ∇J(x)``: the trial ``P(x − s g/|g|)`` (``P`` the
    projection) is accepted when ``J`` falls, else ``s`` is halved (``shrink``) until it is
    below ``least``; after an accepted step ``s`` grows by ``grow``. No descent (or a
    gradient that is zero or not finite) sets ``stalled``, and the update is zero.

    Args:
        project: ``P``, a traceable map onto the feasible set (same shape as x).
        first: the first step length ``s`` (x's units).
        grow, shrink, least: the step's growth after a success, its cut after a failure, and
            the shortest step tried.

    Returns:
        An :class:`optax.GradientTransformationExtraArgs` whose ``update`` needs ``value``,
        ``grad`` and ``value_fn`` (:func:`minimise` passes them).
    """

    def init(params):
        return ProjectedDescentState(
            jnp.asarray(first, dtype=jnp.result_type(float)),
            jnp.asarray(jnp.inf, dtype=jnp.result_type(float)),
            jnp.zeros_like(params),
            jnp.asarray(False),
        )

    def update(updates, state, params=None, *, value, grad, value_fn, **extra):
        del updates, extra
        norm = jnp.sqrt(jnp.dot(grad, grad))
        usable = jnp.isfinite(norm) & (norm > 0)
        value_and_grad = jax.value_and_grad(value_fn)

        def trial(length):
            candidate = project(params - length * grad / norm)
            v, g = value_and_grad(candidate)
            return length, candidate, v, g

        def search(_):
            def keep_going(carry):
                length, _, v, _ = carry
                return ~((v < value) | (length < least))

            def halve(carry):
                return trial(carry[0] * shrink)

            length, candidate, v, g = jax.lax.while_loop(keep_going, halve, trial(state.length))
            return length, candidate, v, g

        def give_up(_):
            return state.length, params, value, grad

        length, candidate, v, g = jax.lax.cond(usable, search, give_up, None)
        accepted = usable & (v < value)
        new = ProjectedDescentState(
            jnp.where(accepted, length * grow, state.length),
            jnp.where(accepted, v, value),
            jax.tree.map(lambda a, b: jnp.where(accepted, a, b), g, grad),
            ~accepted,
        )
        step = jnp.where(accepted, candidate - params, jnp.zeros_like(params))
        return step, new

    return optax.GradientTransformationExtraArgs(init, update)
