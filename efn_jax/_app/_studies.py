"""Design scenes beyond one optimisation: fronts, several networks, FRF shaping, drawings.

What ``efn-jax design SCENE.toml`` runs when a design scene has more than a ``[design]``
table (keys: :data:`efn_jax._schema.SCHEMA`, documented in ``docs/scenes.md``):

* ``[front]`` — the leakage–stroke Pareto front of ``Isolate(mode)`` by continuation over
  the stroke floors, one front per τ (:func:`efn_jax.trace_front`, a
  :class:`efn_jax.BoundedChebyshev` layout with ``|Φ| < phi_max``), compared with ``Ψ_k''``
  at the density bound (:func:`efn_jax.mode_isolating_reference`); the points in
  ``report_at`` are re-evaluated in time (an lti bump response projected on the modes, an lti
  step response's settled tip).
* ``[[network]]`` — several channel networks (:class:`efn_jax.Networks`), each with its own
  layout (optimised to isolate its ``mode``, or given), τ, gain, inlet and side; the
  cross-leakage matrix (:func:`efn_jax.network_energies`), each inlet's leakage from a time
  response and the superposition of the inlets in time.
* ``[design] objective = "peak_at"`` / ``"match_magnitude"`` (:class:`efn_jax.PeakAt`,
  :class:`efn_jax.MatchMagnitude`) and ``stroke_floor`` (:class:`efn_jax.StrokeFloor`) — one
  optimisation through :func:`efn_jax.design`, checked against lti sine responses.
* ``[fabrication]`` — the chamber pattern of each final design (:func:`efn_jax.chamber_pattern`)
  as a CSV table, an SVG and a DXF drawing, the continuous-to-buildable loss
  (:func:`efn_jax.fabrication_loss`) and a round trip: the table read back gives the layout
  whose leakage and stroke are reported.

Every file goes through the run's :class:`efn_jax._io._files.RunFolder` (atomic, in the
manifest); a front checkpoints after each point (``front_checkpoint.json``) and a network
design after every ``checkpoint_every`` steps (``network<i>_checkpoint.eqx``), so ``--resume``
continues where a run stopped. Nothing here computes physics: it calls the library.

The pieces: :mod:`efn_jax._app._study_checks` (cross-table checks),
:mod:`efn_jax._app._study_objects` (the ``[design]`` strings made objects),
:mod:`efn_jax._app._study_runs` (one design, networks), :mod:`efn_jax._app._study_front`
(fronts), :mod:`efn_jax._app._study_files` (chamber drawings, losses, round trips),
:mod:`efn_jax._app._study_time` (second paths in time) and :mod:`efn_jax._app._study_text`
(the command's headline).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ._study_checks import check_dxf as check_dxf
from ._study_checks import check_study as check_study
from ._study_front import FRONT_CHECKPOINT as FRONT_CHECKPOINT
from ._study_front import run_front
from ._study_objects import geometry_of as geometry_of
from ._study_objects import objects as objects
from ._study_runs import run_networks, run_single
from ._study_text import headline as headline
from ._study_time import sine_amplitude as sine_amplitude

__all__ = ["FRONT_CHECKPOINT", "Study", "check_study", "headline", "run_study"]


@dataclasses.dataclass
class Study:
    """A validated design scene and the library objects it needs.

    Attributes:
        kind: ``"design"`` (one optimisation, or a ``fixed`` layout), ``"front"`` or
            ``"networks"``.
        source: the scene's label in messages; plan: the :class:`efn_jax._scene.Scene`.
        spec: ``[design]`` (defaults filled in); front, fabrication: those tables or ``None``;
        networks: the ``[[network]]`` entries or ``None``.
        objective: what is minimised (for a front: the :class:`efn_jax.Isolate` measure);
        measure: the objective without a stroke floor (what reports and drawings use);
        parametrisation: the layout family (``None`` for ``fixed``);
        reference: ``Φ_ref``, the uniform layout of stroke fraction 1 (``Φ̄``, or 1);
        phi_max: the density bound; geometry: the :class:`efn_jax.ChamberGeometry` or ``None``.
        fingerprint: the scene hash stored in checkpoints.
    """

    kind: str
    source: str
    plan: Any
    spec: dict
    front: dict | None
    fabrication: dict | None
    networks: list | None
    objective: Any
    measure: Any
    parametrisation: Any
    reference: float
    phi_max: float
    geometry: Any
    fingerprint: str = ""

    @property
    def model(self):
        return self.plan.model


def run_study(run, study: Study, resume: bool) -> dict:
    """Run a study into an open :class:`efn_jax._io._files.RunFolder`; returns its summary."""
    if study.kind == "front":
        return run_front(run, study, resume)
    if study.kind == "networks":
        return run_networks(run, study, resume)
    return run_single(run, study, resume)
