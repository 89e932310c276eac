"""Chamber patterns: the geometry a mould needs and a discrete row of chambers.

A serpentine network is a row of **chambers**: straight channel segments across the beam, each
of width ``b = channel_aspect · h_f`` along the beam and length ``l_f`` across it, joined at
alternate ends. Chamber i sits at ``x_i`` (mm from the clamp) on side ``s_i = ±1`` of the
neutral plane (+1: the side of ``Φ > 0``). The model's density is ``Φ = φ/φ*`` with ``φ`` the
chambers per metre (paper (6)), so one chamber carries ``∫Φ dX = 1/(φ* L)``.

Chambers need a wall ``w_min`` between them and at the clamp and tip: centres obey
``x_{i+1} − x_i ≥ p = b + w_min`` and ``w_min + b/2 ≤ x_i ≤ L − w_min − b/2``; the largest
chamber count per unit length is ``1/p``, i.e. ``Φ_max = 1/(p φ*)``
(:attr:`ChamberGeometry.phi_max`), the density bound of :mod:`efn_jax._design._stroke`.

**The buildable layout.** A pattern is evaluated as what it is: a :class:`~efn_jax.Segments`
layout that is zero between chambers and ``s_i/(φ* b)`` over each chamber's footprint
``[x_i − b/2, x_i + b/2]`` (so each carries exactly ``1/(φ* L)``). The channel coordinate then
jumps by one chamber's length across each footprint and grows as ``(L/l) X`` between them,
like the real channel. With several networks each network's buildable layout is its own
chambers only (:meth:`ChamberPattern.layout` with ``network=i``).

Where chambers go is :mod:`efn_jax._design._placement`'s; the files (table, SVG, DXF) are
:mod:`efn_jax._io._chamber_files`'.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .._core._layouts import Segments
from .._io import _chamber_files

__all__ = ["ChamberGeometry", "ChamberPattern"]


def _positive(name, value):
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite length > 0 (mm), got {value!r}")
    return value


@dataclasses.dataclass(frozen=True)
class ChamberGeometry:
    """What the mould needs from the actuator, in millimetres (module docstring).

    Attributes:
        L_mm: beam length ``L``.
        w_mm: beam width ``w`` (across the beam, the drawing's y).
        chamber_width_mm: ``b``, a chamber's extent along the beam (the channel's width).
        segment_length_mm: ``l_f``, a chamber's channel length across the beam.
        min_wall_mm: ``w_min``, the least elastomer between chambers and at the beam's ends.
        phi_star: ``φ*`` in chambers per metre (``Φ = φ/φ*``).
        phi_bar: the actuator's own uniform density ``Φ̄`` (the stroke reference).
        length_ratio: ``L/l``.
    """

    L_mm: float
    w_mm: float
    chamber_width_mm: float
    segment_length_mm: float
    min_wall_mm: float
    phi_star: float
    phi_bar: float = 1.0
    length_ratio: float = 0.0

    def __post_init__(self):
        for name in ("L_mm", "w_mm", "chamber_width_mm", "segment_length_mm", "min_wall_mm"):
            object.__setattr__(
                self, name, _positive(f"ChamberGeometry.{name}", getattr(self, name))
            )
        for name in ("phi_star", "phi_bar"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ChamberGeometry.{name} must be finite and > 0, got {value!r}")
            object.__setattr__(self, name, value)
        ratio = float(self.length_ratio)
        if not (math.isfinite(ratio) and ratio >= 0):
            raise ValueError(f"ChamberGeometry.length_ratio must be >= 0, got {ratio!r}")
        object.__setattr__(self, "length_ratio", ratio)
        if self.max_chambers < 1:
            raise ValueError(
                f"ChamberGeometry: no chamber fits: L = {self.L_mm} mm < chamber width "
                f"{self.chamber_width_mm} mm + 2 walls of {self.min_wall_mm} mm"
            )

    @classmethod
    def from_actuator(cls, actuator, min_wall=None) -> ChamberGeometry:
        """The geometry of an :class:`efn_jax.Actuator` (SI in, mm out).

        Args:
            actuator: the actuator; ``b = channel_aspect · h_f``, ``l_f = (l − L)/(φL)``.
            min_wall: least wall in metres (default ``h_f``: as thick as the channel is high).
        """
        h_f = float(actuator.h_f)
        wall = h_f if min_wall is None else float(min_wall)
        if not (math.isfinite(wall) and wall > 0):
            raise ValueError(f"min_wall must be a finite length > 0 in metres, got {min_wall!r}")
        return cls(
            L_mm=1e3 * float(actuator.L),
            w_mm=1e3 * float(actuator.w),
            chamber_width_mm=1e3 * float(actuator.channel_aspect) * h_f,
            segment_length_mm=1e3 * float(actuator.segment_length),
            min_wall_mm=1e3 * wall,
            phi_star=float(actuator.phi_star),
            phi_bar=float(actuator.phi_bar),
            length_ratio=float(actuator.length_ratio),
        )

    @property
    def pitch_mm(self) -> float:
        """The least centre-to-centre distance ``p = b + w_min``."""
        return self.chamber_width_mm + self.min_wall_mm

    @property
    def phi_max(self) -> float:
        """``Φ_max = 1/(p φ*)``: the densest layout the walls allow (dimensionless)."""
        return 1e3 / (self.pitch_mm * self.phi_star)

    @property
    def chambers_per_unit_phi(self) -> float:
        """``φ* L``: chambers per unit of ``∫|Φ| dX``."""
        return self.phi_star * self.L_mm * 1e-3

    @property
    def bounds_mm(self) -> tuple[float, float]:
        """Where chamber centres may lie: ``[w_min + b/2, L − w_min − b/2]``."""
        half = 0.5 * self.chamber_width_mm
        return self.min_wall_mm + half, self.L_mm - self.min_wall_mm - half

    @property
    def max_chambers(self) -> int:
        """The most chambers that fit along the beam."""
        lo, hi = self.bounds_mm
        if hi < lo:
            return 0
        return math.floor((hi - lo) / self.pitch_mm + 1e-9) + 1

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class ChamberPattern:
    """A discrete chamber pattern: centres ``x_mm`` (increasing) and sides ``±1``.

    Attributes:
        geometry: the :class:`ChamberGeometry`.
        x_mm: chamber centres from the clamp, mm, shape ``(n,)``.
        side: ``+1`` (the side of Φ > 0) or ``−1`` (the far side), shape ``(n,)``.
        displacement_mm: how far the wall projection moved each chamber from its quantile
            position (0 for a pattern read from a table).
        network: which channel network each chamber belongs to, ``1 … I`` (default all 1);
            every network from 1 to the largest label must own at least one chamber.
    """

    geometry: ChamberGeometry
    x_mm: np.ndarray
    side: np.ndarray
    displacement_mm: np.ndarray | None = None
    network: np.ndarray | None = None

    def __post_init__(self):
        x = np.asarray(self.x_mm, dtype=np.float64).reshape(-1)
        side = np.asarray(self.side).reshape(-1)
        if x.size == 0:
            raise ValueError("ChamberPattern needs at least one chamber, got none")
        if side.shape != x.shape:
            raise ValueError(f"ChamberPattern.side has shape {side.shape}, x_mm has {x.shape}")
        if not np.all(np.isin(side, (-1, 1))):
            raise ValueError(f"ChamberPattern.side must be +1 or -1, got {sorted(set(side))}")
        g = self.geometry
        lo, hi = g.bounds_mm
        tol = 1e-9 * g.L_mm
        if not (np.all(np.isfinite(x)) and x.min() >= lo - tol and x.max() <= hi + tol):
            raise ValueError(
                f"ChamberPattern.x_mm must lie in [{lo:.6g}, {hi:.6g}] mm (walls of "
                f"{g.min_wall_mm} mm at the ends), got [{x.min():.6g}, {x.max():.6g}]"
            )
        gaps = np.diff(x)
        if gaps.size and gaps.min() < g.pitch_mm - tol:
            i = int(np.argmin(gaps))
            raise ValueError(
                f"ChamberPattern: chambers {i + 1} and {i + 2} are {gaps[i]:.6g} mm apart, less "
                f"than the pitch b + min_wall = {g.pitch_mm:.6g} mm"
            )
        object.__setattr__(self, "x_mm", x)
        object.__setattr__(self, "side", side.astype(int))
        if self.displacement_mm is None:
            object.__setattr__(self, "displacement_mm", np.zeros_like(x))
        if self.network is None:
            net = np.ones(x.shape, dtype=int)
        else:
            net = np.asarray(self.network).reshape(-1)
            if net.shape != x.shape:
                raise ValueError(
                    f"ChamberPattern.network has shape {net.shape}, x_mm has {x.shape}"
                )
            if not (np.all(np.isfinite(net)) and np.all(net == np.round(net)) and net.min() >= 1):
                raise ValueError(
                    "ChamberPattern.network must be integers >= 1 (the network of each chamber), "
                    f"got {sorted(set(net.tolist()))}"
                )
            net = net.astype(int)
            empty = sorted(set(range(1, int(net.max()) + 1)) - set(net.tolist()))
            if empty:
                raise ValueError(
                    f"ChamberPattern.network: networks {empty} own no chamber (networks are "
                    f"numbered 1 … {int(net.max())})"
                )
        object.__setattr__(self, "network", net)

    @property
    def n_chambers(self) -> int:
        return int(self.x_mm.size)

    @property
    def n_networks(self) -> int:
        """How many channel networks share the beam (the largest ``network`` label)."""
        assert self.network is not None  # filled in by __post_init__
        return int(self.network.max())

    def of_network(self, network: int) -> ChamberPattern:
        """The chambers of one network (1-based) as a one-network pattern.

        Raises:
            ValueError: ``network`` not in ``1 … n_networks``.
        """
        if isinstance(network, bool) or not isinstance(network, int | np.integer):
            raise ValueError(
                f"network must be an integer in [1, {self.n_networks}], got {network!r}"
            )
        if not 1 <= int(network) <= self.n_networks:
            raise ValueError(f"network must be in [1, {self.n_networks}], got {network}")
        keep = self.network == int(network)
        assert self.displacement_mm is not None
        return ChamberPattern(
            self.geometry, self.x_mm[keep], self.side[keep], self.displacement_mm[keep]
        )

    def layouts(self) -> list[Segments]:
        """One buildable layout per network (:meth:`layout` of each :meth:`of_network`)."""
        return [self.of_network(i).layout() for i in range(1, self.n_networks + 1)]

    def layout(self, network: int | None = None) -> Segments:
        """The buildable layout: ``s_i/(φ* b)`` on each footprint, zero between (docstring).

        Args:
            network: with several networks, whose chambers (1-based; required then: each
                network is its own channel, with its own pressure and channel coordinate).

        Raises:
            ValueError: several networks and no ``network`` given.
        """
        if network is not None:
            return self.of_network(network).layout()
        if self.n_networks > 1:
            raise ValueError(
                f"this pattern holds {self.n_networks} networks: give layout(network=i) "
                f"with i in [1, {self.n_networks}] (or use layouts())"
            )
        g = self.geometry
        half = 0.5 * g.chamber_width_mm
        starts = (self.x_mm - half) / g.L_mm
        ends = (self.x_mm + half) / g.L_mm
        edges = np.concatenate([[0.0], np.stack([starts, ends], 1).ravel(), [1.0]])
        density = 1e3 / (g.phi_star * g.chamber_width_mm)
        values = np.zeros(2 * self.n_chambers + 1)
        values[1::2] = self.side * density
        return Segments(values, edges)

    def summary(self) -> dict:
        g = self.geometry
        gaps = np.diff(self.x_mm) - g.chamber_width_mm
        assert self.displacement_mm is not None and self.network is not None  # __post_init__
        out: dict[str, Any] = {
            "n_chambers": self.n_chambers,
            "near_side": int(np.sum(self.side > 0)),
            "far_side": int(np.sum(self.side < 0)),
            "side_changes": int(np.sum(np.diff(self.side) != 0)),
            "min_wall_mm": float(gaps.min()) if gaps.size else None,
            "max_displacement_mm": float(np.max(np.abs(self.displacement_mm))),
            "phi_max": g.phi_max,
            "geometry": g.as_dict(),
        }
        if self.n_networks > 1:
            out["n_networks"] = self.n_networks
            out["per_network"] = [
                {
                    "network": i,
                    "n_chambers": int(np.sum(self.network == i)),
                    "near_side": int(np.sum((self.network == i) & (self.side > 0))),
                    "far_side": int(np.sum((self.network == i) & (self.side < 0))),
                }
                for i in range(1, self.n_networks + 1)
            ]
        return out

    # -- table ------------------------------------------------------------------------------

    # -- files (:mod:`efn_jax._io._chamber_files`) ------------------------------------------
    def table(self) -> str:
        """The chamber table as CSV text (``#`` header lines carry the geometry)."""
        return _chamber_files.table_text(self)

    def svg(self) -> str:
        """A dimensioned top view (1 user unit = 1 mm): outline, chambers, channel, dimensions
        (:func:`efn_jax._io._chamber_files.svg_text`)."""
        return _chamber_files.svg_text(self)

    def dxf(self) -> str:
        """The top view as DXF R2010 text in millimetres (needs ``ezdxf``: extra ``cad``;
        :func:`efn_jax._io._chamber_files.dxf_text`)."""
        return _chamber_files.dxf_text(self)
