"""Solvers as objects: a time-response method, its options, its cost and what it supports.

:func:`efn_jax.response` takes ``method=`` as a solver object (``ej.ODE(rtol=1e-9)``) or as
a name with keyword options (``method="ode", rtol=1e-9``), which
:func:`efn_jax._solvers._methods.as_solver` parses once, at the entry. A solver's options are
its fields, with their defaults in one place (the class); it estimates its own cost before it
runs (:meth:`Solver.cost`, held against the budgets by :func:`efn_jax.response`), and
says what it supports (:attr:`Solver.supports`): traced times under ``jax.jit``,
``jax.vmap``, reverse-mode (``jax.grad``) and forward-mode (``jax.jvp``) derivatives — which
:func:`efn_jax.response` reads to refuse what a solver cannot do with a clear message — and
which models and beam theories it accepts.

Concrete solvers are final (equinox's abstract/final pattern). A new solver is one module
with its subclass of :class:`Solver`, one entry in the table of
:mod:`efn_jax._solvers._methods` and its test.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar, NamedTuple, Self

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from .._core._inlets import Inlet
from .._core._model import Model
from .._core._modes import BeamTheory
from .._core._solution import Response, TimeGrid
from .._core._validate import check_final, check_time_grid
from ._costs import AnyModel, Cost, Fields, Times, model_of
from ._poles import PreparedModel

__all__ = ["Solver", "Supports", "concrete_times"]


class Supports(NamedTuple):
    """What a solver supports.

    Attributes:
        jit: the output times may be traced (the whole call under ``jax.jit``); when
            ``False`` T must be concrete, since the solver builds its step grid from it. The
            model's and the inlet's values may be traced for every solver.
        vmap: batches of models and inlets under ``jax.vmap``.
        grad: reverse-mode derivatives (``jax.grad``, ``jax.vjp``).
        jvp: forward-mode derivatives (``jax.jvp``, ``jax.jacfwd``, ``jax.hessian``).
    """

    jit: bool
    vmap: bool
    grad: bool
    jvp: bool


class Solver(eqx.Module):
    """A time-response method: ``solve``, ``cost`` and what it ``supports``.

    Every field is an option (static configuration, hashable), with its default on the class.

    Class variables:
        name: the method's name (``method="ode"``, ``Response.method``, messages).
        supports: :class:`Supports`.
        model_types: the model types it solves (default a Model or a PreparedModel).
        beam_theories: the beam theories it solves (``None``: any).
    """

    name: eqx.AbstractClassVar[str]
    supports: eqx.AbstractClassVar[Supports]
    model_types: ClassVar[tuple[type, ...]] = (Model, PreparedModel)
    beam_theories: ClassVar[tuple[type[BeamTheory], ...] | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        check_final(cls, Solver)

    @classmethod
    def from_options(cls, options: dict[str, Any]) -> Self:
        """The solver with these keyword options (refusing an unknown one by name)."""
        names = {field.name for field in dataclasses.fields(cls)}
        unknown = sorted(set(options) - names)
        if unknown and not names:
            raise TypeError(f"method={cls.name!r} takes no options, got {unknown}")
        if unknown:
            raise TypeError(f"method={cls.name!r} got unknown options {unknown}")
        return cls(**options)

    def options(self) -> dict[str, Any]:
        """The options by name (every field)."""
        return {field.name: getattr(self, field.name) for field in dataclasses.fields(self)}

    def check_model(self, model: object) -> None:
        """Refuse a model this solver does not solve (its type, its beam theory)."""
        if not isinstance(model, self.model_types):
            names = " or ".join(t.__name__ for t in self.model_types)
            raise TypeError(f"model must be an efn_jax.{names}, got {type(model).__name__}")
        beam = model_of(model).beam  # type: ignore[arg-type]  # checked just above
        if not self.solves_theory(beam):
            allowed = " or ".join(t.title for t in self.beam_theories or ())
            raise ValueError(
                f"method={self.name!r} solves the {allowed} beam only; model.beam = "
                f"{beam.name!r} needs another method"
            )

    @classmethod
    def solves_theory(cls, beam: BeamTheory) -> bool:
        """Whether this solver accepts a model on the beam theory ``beam``."""
        return cls.beam_theories is None or isinstance(beam, cls.beam_theories)

    @abc.abstractmethod
    def solve(
        self, model: AnyModel, inlet: Inlet, T: Times, X: jax.Array, fields: Fields
    ) -> Response:
        """The response at times T and points X.

        Args:
            model: a Model or PreparedModel (checked by :meth:`check_model`).
            inlet: the checked inlet.
            T: the output times as the caller gave them (an array, possibly traced when
                :attr:`supports` ``.jit``, or a :class:`~efn_jax.TimeGrid`).
            X: the output points, ``(P,)`` (the prepared ones for a PreparedModel).
            fields: the requested output fields (the modal solvers compute only those).
        """

    @abc.abstractmethod
    def cost(
        self, model: AnyModel, inlet: Inlet, T: ArrayLike, X: ArrayLike | None, fields: Fields | int
    ) -> Cost | None:
        """The estimated cost of :meth:`solve` (``None``: nothing to estimate, e.g. traced T).

        Reads shapes, mode counts and, where a step count depends on it, the concrete last
        time; never compiles or runs anything.
        """

    def check_budget(
        self, model: AnyModel, inlet: Inlet, T: ArrayLike, X: ArrayLike | None, fields: Fields | int
    ) -> None:
        """Refuse (:class:`~efn_jax.ResourceError`) a call whose :meth:`cost` is over budget."""
        cost = self.cost(model, inlet, T, X, fields)
        if cost is not None:
            cost.check()


def concrete_times(T: Times) -> jax.Array:
    """Concrete output times as a float array, for the solvers that step on a grid.

    Their step grids are built from the values (and they read X), so the array is made under
    ``jax.ensure_compile_time_eval``: under the caller's ``jax.jit`` a jnp array made here
    would otherwise be a staged tracer, not a constant.
    """
    T_np = check_time_grid("T", T.times() if isinstance(T, TimeGrid) else T)
    with jax.ensure_compile_time_eval():
        return jnp.asarray(T_np, dtype=jnp.result_type(float))
