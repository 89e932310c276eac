"""The registry of beam theories, and the one place where their names are parsed.

A beam theory is an object (:class:`~efn_jax.BeamTheory`: :class:`~efn_jax.EulerBernoulli`,
:class:`~efn_jax.Timoshenko`); a string names one only at the edge — the ``beam=`` keyword of
:class:`~efn_jax.Model`, :meth:`~efn_jax.Model.from_actuator`, :func:`~efn_jax.plan` and
:meth:`~efn_jax.Actuator.summary`, and a scene's ``[solver] beam`` — and is turned into the object
here, once. A new theory is a module with its :class:`~efn_jax.BeamTheory` subclass (and its
basis), one entry in :data:`BEAM_THEORIES` and its test.

The keywords ``rotary_inertia`` and ``shear_flexibility`` of ``Model(...)`` predate the theory
objects; :func:`beam_theory` gives them to the theory that has them (``beam="timoshenko"``),
and refuses a non-zero value for a theory that has not.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ._modes import BeamTheory, EulerBernoulli
from ._timoshenko import Timoshenko
from ._validate import static_float

__all__ = ["BEAM_THEORIES", "beam_theory", "beam_theory_class", "theory_with"]

#: The beam theories by name, in order of fidelity (the planner's and the scenes' choices).
BEAM_THEORIES: dict[str, type[BeamTheory]] = {
    theory.name: theory for theory in (EulerBernoulli, Timoshenko)
}


def beam_theory_class(name: object, label: str = "beam") -> type[BeamTheory]:
    """The registered theory class named ``name`` (a string, a class or an instance's class).

    Raises:
        ValueError: ``name`` is not a registered theory (the message names ``label``).
    """
    if isinstance(name, BeamTheory):
        return type(name)
    if isinstance(name, type) and issubclass(name, BeamTheory):
        return name
    theory = BEAM_THEORIES.get(name) if isinstance(name, str) else None
    if theory is None:
        raise ValueError(f"{label} must be one of {tuple(BEAM_THEORIES)}, got {name!r}")
    return theory


def _owner(parameter: str) -> type[BeamTheory]:
    """The registered theory that has ``parameter``."""
    for theory in BEAM_THEORIES.values():
        if parameter in theory.parameter_names():
            return theory
    raise TypeError(f"no beam theory has a parameter named {parameter!r}")


def beam_theory(
    beam: BeamTheory | type[BeamTheory] | str,
    *,
    label: str = "Model.beam",
    actuator: Any = None,
    **parameters: object,
) -> BeamTheory:
    """Parse the ``beam`` keyword (and its legacy parameter keywords) into a theory object.

    Args:
        beam: a :class:`~efn_jax.BeamTheory` (kept), a registered theory class or its name
            (``"euler-bernoulli"``, ``"timoshenko"``).
        label: the keyword's name in messages (``"Model.beam"``); its prefix names the
            parameters (``"Model.rotary_inertia"``).
        actuator: an :class:`~efn_jax.Actuator` whose section groups a theory given by name
            takes (:meth:`~efn_jax.BeamTheory.from_actuator`); default the theory's defaults.
        **parameters: theory parameters (``rotary_inertia``, ``shear_flexibility``; ``None``:
            not given), which replace the theory's own.

    Returns:
        The theory.

    Raises:
        ValueError: an unknown name; a parameter out of its range; a non-zero parameter of a
            theory that has none of that name.

    Example:
        >>> beam_theory("timoshenko", rotary_inertia=3e-4).parameters()
        {'rotary_inertia': 0.0003, 'shear_flexibility': 0.0}
    """
    if isinstance(beam, BeamTheory):
        theory = beam
    else:
        cls = beam_theory_class(beam, label)
        theory = cls() if actuator is None else cls.from_actuator(actuator)
    prefix = label.rpartition(".")[0]
    own = {}
    for name, value in parameters.items():
        if value is None:
            continue
        qualified = f"{prefix}.{name}" if prefix else name
        value = _owner(name).check_parameter(qualified, static_float(value))
        if name in theory.parameter_names():
            own[name] = value
        elif value != 0.0:
            raise ValueError(
                f"{qualified} = {value!r} needs beam={_owner(name).name!r} (the {theory.title} "
                f"beam has no {name.replace('_', ' ')})"
            )
    return dataclasses.replace(theory, **own) if own else theory


def theory_with(**parameters: object) -> BeamTheory | None:
    """The registered theory of highest fidelity that has every given parameter, with them.

    ``theory_with(rotary_inertia=r², shear_flexibility=s²)`` is the real beam of a scene that
    knows its section groups (the planner's reference); ``None`` when no parameter is given.

    Raises:
        ValueError: some but not all of a theory's parameters are given, or one is out of range.
    """
    given = {name: value for name, value in parameters.items() if value is not None}
    if not given:
        return None
    theory = max(
        (t for t in BEAM_THEORIES.values() if set(parameters) <= set(t.parameter_names())),
        key=lambda t: t.fidelity,
    )
    if len(given) != len(parameters):
        missing = ", ".join(f"{name}={value!r}" for name, value in parameters.items())
        raise ValueError(
            "give both "
            + " and ".join(f"{name} ({theory.symbols.get(name, name)})" for name in parameters)
            + f", got {missing}"
        )
    return theory(
        **{name: theory.check_parameter(name, static_float(v)) for name, v in given.items()}
    )
