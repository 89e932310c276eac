"""What a design minimises: the abstract objective, and plain callables wrapped once.

An objective is an :class:`equinox.Module` (a pytree: its arrays are leaves, its settings
static) with one abstract method, ``objective(model) -> scalar`` (traceable: ``jax.grad``
flows through it into the layout). Three more have honest defaults:

* ``check(model)`` validates the objective against the model before anything heavy is
  compiled, and returns the objective **prepared** for it (frequency grids built from the
  model's resonances; the default has nothing to prepare and returns ``self``). Objects are
  immutable, so the prepared objective is a new one: use what ``check`` returns;
* ``report(model) -> dict``, what a summary records (default ``{"objective": value}``);
* ``describe() -> dict``, the objective's settings for ``summary.json``.

:class:`AbstractModalMeasure` adds the modal energies ``E_n`` (``energies(model)``) that
leakage, participation, the participation figure and :func:`efn_jax.network_energies` read.
Concrete objectives are final (equinox's abstract/final pattern): a new objective subclasses
:class:`AbstractObjective` (or :class:`AbstractModalMeasure`), never a concrete one.

A plain function ``model -> scalar`` is still accepted wherever an objective is: it is wrapped
once, at the entry point, by :func:`as_objective` (a :class:`FunctionObjective`).

Example: a new objective is one subclass (here the static tip stroke, to maximise).

    >>> import efn_jax as ej
    >>> class TipStroke(ej.AbstractObjective):
    ...     def __call__(self, model):
    ...         return model.static_deflection(1.0)  # D_s(1) = −K I₂[Φ](1) < 0: minimise it
    >>> base = ej.Model(tau=1e-2, zeta=0.11)
    >>> round(float(TipStroke()(base)), 12), TipStroke().describe()
    (-0.5, {'objective': 'TipStroke'})
    >>> TipStroke().check(base).report(base)["objective"] == float(TipStroke()(base))
    True
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax

from .._core._validate import check_final

__all__ = ["AbstractModalMeasure", "AbstractObjective", "FunctionObjective", "as_objective"]


class AbstractObjective(eqx.Module):
    """A scalar function of a :class:`~efn_jax.Model` that a design minimises (module doc)."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        check_final(cls, AbstractObjective)

    @abc.abstractmethod
    def __call__(self, model) -> jax.Array:
        """The objective's value on ``model`` (a scalar; traceable)."""

    def check(self, model) -> AbstractObjective:
        """Validate against ``model`` and return the objective prepared for it.

        Raises:
            ValueError: a setting the model cannot serve (a mode it does not hold, a band
                past its highest resonance, ...), before anything is compiled.
        """
        del model
        return self

    def report(self, model) -> dict[str, Any]:
        """What a summary records of ``model`` (default: the objective's value)."""
        return {"objective": float(self(model))}

    def describe(self) -> dict[str, Any] | str:
        """The objective's settings, JSON-ready (default: its class name)."""
        return {"objective": type(self).__name__}


class AbstractModalMeasure(AbstractObjective):
    """An objective built on the modal energies ``E_n`` of a frequency weight.

    Attributes:
        mode: the mode k the measure is about (1-based).
    """

    mode: eqx.AbstractVar[int]

    @abc.abstractmethod
    def energies(self, model) -> jax.Array:
        """``E_n`` per unit inlet amplitude, shape ``(N,)`` (traceable)."""


class FunctionObjective(AbstractObjective):
    """A plain function ``model -> scalar`` as an objective (what :func:`as_objective` wraps).

    Attributes:
        function: the callable (static: compared by identity).
    """

    function: Callable = eqx.field(static=True)

    def __call__(self, model) -> jax.Array:
        return self.function(model)

    def describe(self) -> str:
        return "callable"


def as_objective(objective, name: str = "objective") -> AbstractObjective:
    """``objective`` as an :class:`AbstractObjective` (a plain callable is wrapped once).

    Raises:
        TypeError: neither an objective nor a callable.
    """
    if isinstance(objective, AbstractObjective):
        return objective
    if callable(objective):
        return FunctionObjective(objective)
    raise TypeError(
        f"{name} must be an objective or a callable (model -> scalar), got {objective!r}"
    )


def prepared(objective: AbstractObjective, model) -> AbstractObjective:
    """``objective.check(model)``, accepting a user ``check`` that returns nothing (``self``)."""
    out = objective.check(model)
    return objective if out is None else out
