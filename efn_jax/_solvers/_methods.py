"""The registry of time-response solvers, and the one place where method names are parsed.

``method="ode", rtol=1e-9`` and ``method=ej.ODE(rtol=1e-9)`` are the same request:
:func:`as_solver` turns a name and keyword options into the solver object once, at the entry
of :func:`efn_jax.response` (and of the planner and the scenes, which take names). A new solver
is a module with its :class:`~efn_jax._solvers._solver.Solver` subclass, one entry in
:data:`SOLVERS` and its test; a new kind of model (a later geometrically exact rod) adds its
solvers and its default method to :data:`DEFAULT_METHODS`.
"""

from __future__ import annotations

from typing import Any

from jax.typing import ArrayLike

from .._core._inlets import Inlet
from .._core._model import Model
from ._closed import Closed
from ._costs import AnyModel, Fields
from ._fd import FD
from ._lti import LTI
from ._ode import ODE
from ._pde import PDE
from ._poles import PreparedModel
from ._solver import Solver

__all__ = ["DEFAULT_METHODS", "METHODS", "SOLVERS", "as_solver", "check_response"]

#: The time-response solvers by name.
SOLVERS: dict[str, type[Solver]] = {solver.name: solver for solver in (Closed, LTI, ODE, PDE, FD)}
#: The names of :data:`SOLVERS` (``efn_jax.METHODS``).
METHODS = tuple(SOLVERS)
#: The method :func:`efn_jax.response` uses for a model type when none is given.
DEFAULT_METHODS: dict[type, str] = {Model: Closed.name, PreparedModel: Closed.name}


def as_solver(
    method: Solver | type[Solver] | str | None,
    options: dict[str, Any] | None = None,
    model: object = None,
) -> Solver:
    """The solver object of ``method`` (a solver, a solver class or a name) and its options.

    Args:
        method: an :class:`Solver` (returned as it is), its class, or its name
            (one of :data:`METHODS`); ``None``: the default method of ``model``'s type.
        options: keyword options for a name or a class (the solver's fields).
        model: the model, for the default method.

    Raises:
        ValueError: an unknown name; TypeError: an unknown option, or options given with a
            solver object (give them to its constructor).

    Example:
        >>> as_solver("ode", {"rtol": 1e-9}).rtol
        1e-09
    """
    options = dict(options or {})
    if method is None:
        method = DEFAULT_METHODS.get(type(model), Closed.name)
    if isinstance(method, Solver):
        if options:
            raise TypeError(
                f"method={method.name!r} is a solver object: give its options to it "
                f"({type(method).__name__}(...)), not alongside it; got {sorted(options)}"
            )
        return method
    if isinstance(method, type) and issubclass(method, Solver):
        return method.from_options(options)
    solver = SOLVERS.get(method) if isinstance(method, str) else None
    if solver is None:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    return solver.from_options(options)


def check_response(
    model: AnyModel,
    inlet: Inlet,
    T: ArrayLike,
    X: ArrayLike | None,
    method: Solver | type[Solver] | str | None,
    options: dict[str, Any] | None = None,
    fields: Fields | int = 4,
) -> None:
    """Refuse a time response whose memory or work exceeds the budget, before running.

    The solver's own estimate (:meth:`Solver.check_budget`): shapes, the mode counts
    and, for the stepping methods, the concrete ``T[-1]`` and the options; anything it cannot
    read (a traced T) is left to the solver's own checks.
    """
    as_solver(method, options, model).check_budget(model, inlet, T, X, fields)
