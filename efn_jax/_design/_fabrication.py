"""From a channel density Φ(X) to the chamber pattern a lab moulds (CSV, SVG, DXF).

A serpentine network is a row of **chambers**: straight channel segments across the beam, each
of width ``b = channel_aspect · h_f`` along the beam and length ``l_f`` across it, joined at
alternate ends. Chamber i sits at ``x_i`` (mm from the clamp) on side ``s_i = ±1`` of the
neutral plane (+1: the side of ``Φ > 0``). The model's density is ``Φ = φ/φ*`` with ``φ`` the
chambers per metre (paper (6)), so one chamber carries ``∫Φ dX = 1/(φ* L)`` and a layout with
``∫|Φ| dX = A`` holds ``n = φ* L A`` chambers.

**Placement** (quantiles of the arc length). Chamber i is put where the normalised arc length
reaches the middle of its share, ``∫₀^{X_i}|Φ| / ∫₀¹|Φ| = (i − ½)/n``, and takes the sign of Φ
there: the discrete pattern with the same cumulative channel count as Φ to within ½ chamber.

**Walls.** Chambers need a wall ``w_min`` between them and at the clamp and tip, so centres
obey ``x_{i+1} − x_i ≥ p = b + w_min`` and ``w_min + b/2 ≤ x_i ≤ L − w_min − b/2``. The
placement is projected onto that set in the least-squares sense: with ``y_i = x_i − i p`` the
constraints read "y non-decreasing in a box", whose L2 projection is the isotonic regression
(pool-adjacent-violators) clipped to the box. The largest chamber count per unit length is
``1/p``, i.e. ``Φ_max = 1/(p φ*)`` (:meth:`ChamberGeometry.phi_max`), the density bound of
:mod:`efn_jax._stroke`.

**The buildable layout.** A pattern is evaluated as what it is: a :class:`~efn_jax.Segments`
layout that is zero between chambers and ``s_i/(φ* b)`` over each chamber's footprint
``[x_i − b/2, x_i + b/2]`` (so each carries exactly ``1/(φ* L)``). The channel coordinate then
jumps by one chamber's length across each footprint and grows as ``(L/l) X`` between them,
like the real channel. The CSV table stores every number with 17 significant digits, so
reading it back rebuilds the identical layout (and the identical leakage and stroke).

**Several networks** (:func:`joint_chamber_pattern`) share one beam: their chambers obey the
one pitch between *any* two chambers, so the joint density ``Σ_i|Φ_i| ≤ Φ_max`` bounds them
together (:func:`joint_budget` scales all budgets by one factor to meet it). Each network's
chambers are put at its own quantiles, then all are projected together onto the walls' set and
keep their network label; each network's buildable layout is its own chambers only
(:meth:`ChamberPattern.layout` with ``network=i``), with its own channel coordinate.

**Refinement** (:func:`refine_pattern`): the placement ignores the objective, and quantising
a layout into chambers can cost more than a design can afford (study 8a: a resonance bound).
:class:`ChamberLayout` is the pattern's buildable layout with the centres as an array, whose
quadrature panels end at the chamber edges, so the model's integrals are exact and
differentiable functions of the centres; projected gradient descent on them (sides and count
kept, the walls' projection after each step) then re-optimises the built design itself.

Example:
    >>> import efn_jax
    >>> act = efn_jax.Actuator.gamus2018()
    >>> geom = efn_jax.ChamberGeometry.from_actuator(act)
    >>> pattern = efn_jax.chamber_pattern(efn_jax.Uniform(float(act.phi_bar)), geom)
    >>> pattern.n_chambers
    25
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._layouts import Layout, Segments
from .._core._quadrature import PanelRule, _gauss_legendre
from .._io._files import write_atomic

__all__ = [
    "ChamberGeometry",
    "ChamberPattern",
    "chamber_pattern",
    "fabrication_loss",
    "joint_budget",
    "joint_chamber_pattern",
    "read_chamber_table",
    "refine_pattern",
]

TABLE_VERSION = "efn_jax chamber table v1"

#: The table's column header (one network) and with several networks (a ``network`` column).
HEADER = "index,x_mm,x_start_mm,x_end_mm,side"
HEADER_NETWORKS = HEADER + ",network"

#: Drawing colours of networks 1, 2, … (stroke, fill of the near side).
_NETWORK_COLOURS = (
    ("#1f4e9e", "#9ec3ff"),
    ("#b8860b", "#ffe08a"),
    ("#2e7d32", "#a5d6a7"),
    ("#6a1b9a", "#ce93d8"),
)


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
    def table(self) -> str:
        """The chamber table as CSV text (``#`` header lines carry the geometry)."""
        g = self.geometry
        half = 0.5 * g.chamber_width_mm
        lines = [f"# {TABLE_VERSION}"]
        lines += [f"# {k}={float(v)!r}" for k, v in g.as_dict().items()]
        lines.append("# side: +1 = near side of the neutral plane (Φ > 0), -1 = far side")
        several = self.n_networks > 1
        if several:
            lines.append(
                f"# network: the channel network (own inlet) of the chamber, 1 … {self.n_networks}"
            )
        lines.append(HEADER_NETWORKS if several else HEADER)
        assert self.network is not None
        for i, (x, s, k) in enumerate(zip(self.x_mm, self.side, self.network), start=1):
            row = f"{i},{float(x)!r},{float(x - half)!r},{float(x + half)!r},{int(s)}"
            lines.append(row + (f",{int(k)}" if several else ""))
        return "\n".join(lines) + "\n"

    def to_csv(self, path) -> Path:
        """Write :meth:`table` to ``path`` (atomically)."""
        return write_atomic(Path(path), self.table())

    # -- drawings ---------------------------------------------------------------------------
    def _drawn_length(self) -> float:
        g = self.geometry
        return min(g.segment_length_mm, g.w_mm - 2.0 * g.min_wall_mm)

    def svg(self) -> str:
        """A dimensioned top view (1 user unit = 1 mm): outline, chambers, channel, dimensions.

        Near-side chambers are filled, far-side chambers dashed (hidden). Ordinate dimensions
        give every chamber centre from the clamp; the title block gives b, l_f, w_min, Φ_max.
        """
        g = self.geometry
        margin, top = 30.0, 40.0
        tick_space = 14.0 + 2.2 * max(len(f"{x:.2f}") for x in self.x_mm)
        width = g.L_mm + 2 * margin + 20.0
        height = top + g.w_mm + tick_space + 48.0
        svg = ET.Element(
            "svg",
            xmlns="http://www.w3.org/2000/svg",
            width=f"{width:.3f}mm",
            height=f"{height:.3f}mm",
            viewBox=f"0 0 {width:.3f} {height:.3f}",
        )
        ET.SubElement(svg, "title").text = "efn_jax chamber pattern (top view, mm)"
        ox, oy = margin + 10.0, top  # beam origin (clamp, y = 0 at the upper edge)
        body = ET.SubElement(svg, "g", id="beam", stroke="black", fill="none")
        ET.SubElement(
            body, "rect", x=f"{ox}", y=f"{oy}", width=f"{g.L_mm}", height=f"{g.w_mm}"
        ).set("stroke-width", "0.5")
        clamp = ET.SubElement(svg, "g", id="clamp", stroke="black")
        ET.SubElement(
            clamp, "line", x1=f"{ox}", y1=f"{oy - 5}", x2=f"{ox}", y2=f"{oy + g.w_mm + 5}"
        )
        for k in range(int(g.w_mm // 5) + 2):
            y = oy - 5 + 5 * k
            ET.SubElement(clamp, "line", x1=f"{ox - 6}", y1=f"{y + 5}", x2=f"{ox}", y2=f"{y}")
        a = self._drawn_length()
        y0 = oy + 0.5 * (g.w_mm - a)
        half = 0.5 * g.chamber_width_mm
        chambers = ET.SubElement(svg, "g", id="chambers")
        several = self.n_networks > 1
        assert self.network is not None
        for i, (x, s, k) in enumerate(zip(self.x_mm, self.side, self.network), start=1):
            stroke, fill = _NETWORK_COLOURS[(k - 1) % len(_NETWORK_COLOURS)]
            if not several:
                stroke = "#1f4e9e" if s > 0 else "#b22222"
            attrs = {
                "x": f"{ox + x - half:.6f}",
                "y": f"{y0:.6f}",
                "width": f"{g.chamber_width_mm:.6f}",
                "height": f"{a:.6f}",
                "id": f"chamber-{i}",
                "class": "near" if s > 0 else "far",
                "stroke": stroke,
                "stroke-width": "0.3",
                "fill": fill if s > 0 else "none",
            }
            if several:
                attrs["data-network"] = str(int(k))
            if s < 0:
                attrs["stroke-dasharray"] = "1.5,1"
            ET.SubElement(chambers, "rect", attrs)
        # The serpentine of each network: inlet along the lower edge to its first chamber, then
        # alternate ends (several networks: each its own path, drawn schematically).
        for k in range(1, self.n_networks + 1):
            xs = self.x_mm[self.network == k]
            path = [f"M {ox - 8:.3f} {y0 + a:.3f}", f"L {ox + xs[0]:.3f} {y0 + a:.3f}"]
            end_y = y0 + a
            for x0, x1 in zip(xs[:-1], xs[1:]):
                end_y = y0 if end_y == y0 + a else y0 + a
                path.append(f"L {ox + x0:.3f} {end_y:.3f} L {ox + x1:.3f} {end_y:.3f}")
            path.append(f"L {ox + xs[-1]:.3f} {y0 if end_y == y0 + a else y0 + a:.3f}")
            name = "channel" if not several else f"channel-{k}"
            channel = ET.SubElement(svg, "path", id=name, d=" ".join(path), fill="none")
            colour = _NETWORK_COLOURS[(k - 1) % len(_NETWORK_COLOURS)][0]
            channel.set("stroke", "#555555" if not several else colour)
            channel.set("stroke-width", "0.25")
        text = ET.SubElement(svg, "text", x=f"{ox - 8}", y=f"{y0 + a + 4}")
        text.set("font-size", "3")
        text.text = "inlet"
        dims = ET.SubElement(svg, "g", id="dimensions", stroke="black", fill="black")
        dims.set("font-size", "3")
        dims.set("font-family", "sans-serif")
        # overall length, above the beam
        yl = oy - 12
        ET.SubElement(dims, "line", x1=f"{ox}", y1=f"{yl}", x2=f"{ox + g.L_mm}", y2=f"{yl}")
        for xe in (ox, ox + g.L_mm):
            ET.SubElement(dims, "line", x1=f"{xe}", y1=f"{yl - 3}", x2=f"{xe}", y2=f"{oy - 1}")
        t = ET.SubElement(dims, "text", {"x": f"{ox + g.L_mm / 2}", "y": f"{yl - 1.5}"})
        t.set("text-anchor", "middle")
        t.set("class", "dim-L")
        t.text = f"L = {g.L_mm:.2f}"
        # width, right of the beam
        xw = ox + g.L_mm + 8
        ET.SubElement(dims, "line", x1=f"{xw}", y1=f"{oy}", x2=f"{xw}", y2=f"{oy + g.w_mm}")
        t = ET.SubElement(
            dims,
            "text",
            {"x": f"{xw + 2}", "y": f"{oy + g.w_mm / 2}", "class": "dim-w"},
        )
        t.text = f"w = {g.w_mm:.2f}"
        # ordinate dimensions: every chamber centre from the clamp, below the beam
        yb = oy + g.w_mm
        for i, x in enumerate(self.x_mm, start=1):
            xx = ox + x
            ET.SubElement(
                dims, "line", x1=f"{xx:.6f}", y1=f"{yb + 1}", x2=f"{xx:.6f}", y2=f"{yb + 6}"
            )
            t = ET.SubElement(
                dims,
                "text",
                {
                    "x": f"{xx + 1:.6f}",
                    "y": f"{yb + 8:.6f}",
                    "transform": f"rotate(90 {xx + 1:.6f} {yb + 8:.6f})",
                    "class": "dim-x",
                    "data-chamber": str(i),
                },
            )
            t.text = f"{x:.2f}"
        s = self.summary()
        notes = [
            f"{self.n_chambers} chambers ({s['near_side']} near side, filled; "
            f"{s['far_side']} far side, dashed); x = chamber centre from the clamp, mm",
        ]
        for row in s.get("per_network", []):
            colour = ("blue", "amber", "green", "purple")[(row["network"] - 1) % 4]
            notes.append(
                f"network {row['network']} ({colour}, own inlet): {row['n_chambers']} chambers "
                f"({row['near_side']} near, {row['far_side']} far)"
            )
        notes += [
            f"chamber width b = {g.chamber_width_mm:.3g} mm, segment length l_f = "
            f"{g.segment_length_mm:.4g} mm (drawn {a:.4g} mm), min wall {g.min_wall_mm:.3g} mm, "
            f"pitch >= {g.pitch_mm:.3g} mm (Phi_max = {g.phi_max:.4g})",
        ]
        if g.segment_length_mm > a:
            notes.append(
                "l_f exceeds the usable width: each chamber is a meander of length l_f "
                "within the drawn footprint"
            )
        block = ET.SubElement(svg, "g", id="title-block")
        block.set("font-size", "3.2")
        block.set("font-family", "sans-serif")
        for k, line in enumerate(notes):
            ET.SubElement(
                block, "text", x=f"{margin}", y=f"{yb + tick_space + 10 + 5 * k}"
            ).text = line
        ET.indent(svg)
        return ET.tostring(svg, encoding="unicode", xml_declaration=False)

    def to_svg(self, path) -> Path:
        """Write :meth:`svg` (with its XML declaration) to ``path`` (atomically)."""
        return write_atomic(Path(path), '<?xml version="1.0" encoding="UTF-8"?>\n' + self.svg())

    def to_dxf(self, path) -> Path:
        """Write :meth:`dxf` to ``path`` (atomically)."""
        return write_atomic(Path(path), self.dxf())

    def dxf(self) -> str:
        """The top view as DXF R2010 text in millimetres (needs ``ezdxf``: extra ``cad``).

        Layers: ``OUTLINE`` (beam), ``CHAMBERS_NEAR``, ``CHAMBERS_FAR`` (dashed), ``CHANNEL``
        (the serpentine's centre line), ``DIMENSIONS`` (L, w and a chain of chamber pitches).
        With several networks the chamber and channel layers are per network:
        ``NETWORK<i>_NEAR``, ``NETWORK<i>_FAR`` (dashed) and ``NETWORK<i>_CHANNEL``.
        """
        require_ezdxf()
        import ezdxf
        from ezdxf import units

        g = self.geometry
        several = self.n_networks > 1
        assert self.network is not None

        def layer(k: int, what: str) -> str:
            if several:
                return f"NETWORK{k}_{what}"
            return "CHANNEL" if what == "CHANNEL" else f"CHAMBERS_{what}"

        doc = ezdxf.new("R2010", setup=True)
        doc.units = units.MM
        layers = [("OUTLINE", 7, "CONTINUOUS")]
        for k in range(1, self.n_networks + 1):
            near, far = (5, 1) if not several else (1 + (k - 1) % 6, 1 + (k - 1) % 6)
            layers += [
                (layer(k, "NEAR"), near, "CONTINUOUS"),
                (layer(k, "FAR"), far, "DASHED"),
                (layer(k, "CHANNEL"), 8, "CONTINUOUS"),
            ]
        layers.append(("DIMENSIONS", 3, "CONTINUOUS"))
        for name, color, linetype in layers:
            doc.layers.add(name, color=color, linetype=linetype)
        msp = doc.modelspace()
        # y up in CAD: the beam spans y in [0, w]
        msp.add_lwpolyline(
            [(0, 0), (g.L_mm, 0), (g.L_mm, g.w_mm), (0, g.w_mm)],
            close=True,
            dxfattribs={"layer": "OUTLINE"},
        )
        a = self._drawn_length()
        y0 = 0.5 * (g.w_mm - a)
        half = 0.5 * g.chamber_width_mm
        for x, s, k in zip(self.x_mm, self.side, self.network):
            msp.add_lwpolyline(
                [(x - half, y0), (x + half, y0), (x + half, y0 + a), (x - half, y0 + a)],
                close=True,
                dxfattribs={"layer": layer(int(k), "NEAR" if s > 0 else "FAR")},
            )
        for k in range(1, self.n_networks + 1):
            xs = self.x_mm[self.network == k]
            points = [(-8.0, y0), (xs[0], y0)]
            end_y = y0
            for x0, x1 in zip(xs[:-1], xs[1:]):
                end_y = y0 + a if end_y == y0 else y0
                points += [(x0, end_y), (x1, end_y)]
            points.append((xs[-1], y0 + a if end_y == y0 else y0))
            msp.add_lwpolyline(points, dxfattribs={"layer": layer(k, "CHANNEL")})
        dim = {"layer": "DIMENSIONS"}
        msp.add_linear_dim(
            base=(0, g.w_mm + 12), p1=(0, g.w_mm), p2=(g.L_mm, g.w_mm), dxfattribs=dim
        ).render()
        msp.add_linear_dim(
            base=(g.L_mm + 10, 0), p1=(g.L_mm, 0), p2=(g.L_mm, g.w_mm), angle=90, dxfattribs=dim
        ).render()
        chain = np.concatenate([[0.0], self.x_mm])
        for x0, x1 in zip(chain[:-1], chain[1:]):
            msp.add_linear_dim(base=(0, -10), p1=(x0, y0), p2=(x1, y0), dxfattribs=dim).render()
        msp.add_text(
            f"{self.n_chambers} chambers; b = {g.chamber_width_mm:.3g} mm, l_f = "
            f"{g.segment_length_mm:.4g} mm, min wall {g.min_wall_mm:.3g} mm",
            height=3.0,
            dxfattribs={"layer": "DIMENSIONS"},
        ).set_placement((0, -24))
        import io

        buffer = io.StringIO()
        doc.write(buffer)
        return buffer.getvalue()

    def write(self, out_dir, stem: str = "chambers", kinds=("csv", "svg", "dxf")) -> dict:
        """Write ``<stem>.csv``, ``<stem>.svg`` and ``<stem>.dxf`` into ``out_dir``.

        Args:
            out_dir: the folder (created if missing).
            stem: the files' name without the suffix.
            kinds: which of ``"csv"``, ``"svg"``, ``"dxf"`` to write (default all three).

        Returns:
            ``{kind: Path}`` of the files written.

        Raises:
            ImportError: ``"dxf"`` asked for and ``ezdxf`` (extra ``cad``) not installed;
                checked before anything is written, so nothing is left half done.
            ValueError: an unknown kind.
        """
        kinds = tuple(kinds)
        unknown = [k for k in kinds if k not in ("csv", "svg", "dxf")]
        if unknown:
            raise ValueError(f"kinds must be among 'csv', 'svg', 'dxf', got {unknown!r}")
        if "dxf" in kinds:
            require_ezdxf()
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        writers = {"csv": self.to_csv, "svg": self.to_svg, "dxf": self.to_dxf}
        return {k: writers[k](out / f"{stem}.{k}") for k in kinds}


DXF_NEEDS = (
    "writing DXF needs the 'ezdxf' package: pip install 'efn_jax[cad]' (or pip install ezdxf)"
)


def require_ezdxf() -> None:
    """Raise ``ImportError`` (:data:`DXF_NEEDS`) unless ``ezdxf`` can be imported."""
    try:
        import ezdxf  # noqa: F401
        from ezdxf import units  # noqa: F401
    except ImportError as err:
        raise ImportError(DXF_NEEDS) from err


def _parse_table(text: str, source: str) -> ChamberPattern:
    meta, rows = {}, []
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    if not lines or lines[0] != f"# {TABLE_VERSION}":
        raise ValueError(f"{source}: not a chamber table (first line must be '# {TABLE_VERSION}')")
    header_seen, width = False, 5
    for number, line in enumerate(lines[1:], start=2):
        if line.startswith("#"):
            key, sep, value = line[1:].strip().partition("=")
            if sep:
                meta[key.strip()] = value.strip()
            continue
        if not header_seen:
            if line not in (HEADER, HEADER_NETWORKS):
                raise ValueError(
                    f"{source}: line {number}: unexpected header {line!r} (expected {HEADER!r} "
                    f"or {HEADER_NETWORKS!r})"
                )
            width = line.count(",") + 1
            header_seen = True
            continue
        fields = line.split(",")
        if len(fields) != width:
            raise ValueError(f"{source}: line {number}: expected {width} fields, got {len(fields)}")
        try:
            rows.append((float(fields[1]), int(fields[4]), int(fields[5]) if width == 6 else 1))
        except ValueError:
            raise ValueError(f"{source}: line {number}: cannot read {line!r}") from None
    names = [f.name for f in dataclasses.fields(ChamberGeometry)]
    missing = [n for n in names if n not in meta]
    if missing:
        raise ValueError(f"{source}: the header lacks {missing}")
    geometry = ChamberGeometry(**{n: float(meta[n]) for n in names})
    if not rows:
        raise ValueError(f"{source}: the table lists no chamber")
    x, side, network = (np.asarray(v) for v in zip(*rows))
    return ChamberPattern(geometry, x, side, network=network)


def read_chamber_table(path_or_text) -> ChamberPattern:
    """Read a chamber table written by :meth:`ChamberPattern.to_csv` (a path or the text)."""
    if isinstance(path_or_text, str) and path_or_text.startswith("#"):
        return _parse_table(path_or_text, "<text>")
    path = Path(path_or_text)
    return _parse_table(path.read_text(encoding="utf-8"), str(path))


def _isotonic(y: np.ndarray) -> np.ndarray:
    """Least-squares non-decreasing fit (pool adjacent violators)."""
    values, weights, counts = [], [], []
    for v in y:
        values.append(float(v))
        weights.append(1.0)
        counts.append(1)
        while len(values) > 1 and values[-2] > values[-1]:
            w = weights[-2] + weights[-1]
            v = (weights[-2] * values[-2] + weights[-1] * values[-1]) / w
            c = counts[-2] + counts[-1]
            del values[-1], weights[-1], counts[-1]
            values[-1], weights[-1], counts[-1] = v, w, c
    return np.repeat(values, counts)


def _invert_arc(layout: Layout, targets: np.ndarray, iterations: int = 60) -> np.ndarray:
    """X with ``∫₀^X|Φ| / ∫₀¹|Φ| = targets`` by vectorised bisection (the arc is monotone)."""
    total = float(layout.arc_length(1.0))
    lo, hi = np.zeros_like(targets), np.ones_like(targets)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        below = np.asarray(layout.arc_length(jnp.asarray(mid))) / total < targets
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def chamber_pattern(layout: Layout, geometry: ChamberGeometry, n_chambers=None) -> ChamberPattern:
    """The chamber pattern of a layout (module docstring: quantiles, then the wall projection).

    Args:
        layout: any :class:`~efn_jax.Layout`, in the actuator's units (``Φ = φ/φ*``).
        geometry: a :class:`ChamberGeometry` (e.g. ``ChamberGeometry.from_actuator(act)``).
        n_chambers: how many chambers; default ``round(φ* L ∫|Φ| dX)``, the layout's own
            channel budget. Any other count rescales the layout's budget to it.

    Returns:
        A :class:`ChamberPattern` whose ``displacement_mm`` says how far the walls moved each
        chamber from its quantile position.

    Raises:
        ValueError: if the chambers cannot fit with the walls (more than ``max_chambers``).
    """
    if not isinstance(layout, Layout):
        raise TypeError(f"layout must be an efn_jax Layout, got {type(layout).__name__}")
    arc = float(layout.arc_length(1.0))
    if not (math.isfinite(arc) and arc > 0):
        raise ValueError(f"layout has no channel: ∫|Φ| dX = {arc!r}")
    if n_chambers is None:
        n = round(geometry.chambers_per_unit_phi * arc)
        if n < 1:
            raise ValueError(
                f"the layout holds {geometry.chambers_per_unit_phi * arc:.3g} chambers (< 1/2): "
                "give n_chambers"
            )
    else:
        if isinstance(n_chambers, bool) or not isinstance(n_chambers, int | np.integer):
            raise ValueError(f"n_chambers must be an integer >= 1, got {n_chambers!r}")
        n = int(n_chambers)
        if n < 1:
            raise ValueError(f"n_chambers must be an integer >= 1, got {n}")
    if n > geometry.max_chambers:
        raise ValueError(
            f"n_chambers = {n} does not fit: at most {geometry.max_chambers} chambers of "
            f"{geometry.chamber_width_mm:.3g} mm with {geometry.min_wall_mm:.3g} mm walls fit in "
            f"L = {geometry.L_mm:.4g} mm"
        )
    target, side = _quantiles(layout, geometry, n)
    x = _project(target, geometry)
    return ChamberPattern(geometry, x, side, displacement_mm=x - target)


def _quantiles(layout: Layout, geometry: ChamberGeometry, n: int):
    """Chamber i's quantile position ``X_i L`` (mm) and the sign of Φ there (docstring)."""
    X = _invert_arc(layout, (np.arange(n) + 0.5) / n)
    phi = np.asarray(layout(jnp.asarray(X)))
    return X * geometry.L_mm, np.where(phi < 0, -1, 1)


def _project(target: np.ndarray, geometry: ChamberGeometry) -> np.ndarray:
    """The L2-nearest centres to ``target`` (sorted, mm) with pitch and end walls (docstring)."""
    n = target.size
    p = geometry.pitch_mm
    lo, hi = geometry.bounds_mm
    shift = np.arange(n) * p
    y = np.clip(_isotonic(target - shift), lo, hi - (n - 1) * p)
    x = y + shift
    # Rounding in y + shift can leave a gap a few ulp short of the pitch: nudge forwards.
    for i in range(1, n):
        x[i] = max(x[i], x[i - 1] + p)
    return x


def _grid_with_breaks(layouts) -> np.ndarray:
    X = np.linspace(0.0, 1.0, 4001)
    breaks = [np.asarray(lay.breakpoints(), float).reshape(-1) for lay in layouts]
    extra = np.concatenate([np.concatenate([b - 1e-12, b + 1e-12]) for b in breaks] + [X[:0]])
    return np.unique(np.clip(np.concatenate([X, extra]), 0.0, 1.0))


def joint_budget(layouts, geometry: ChamberGeometry) -> dict:
    """How many chambers each of several networks gets when they share one beam.

    Each network's own budget is ``φ* L ∫|Φ_i| dX``; sharing the beam, their chambers together
    obey the one pitch ``p``, so the **joint density** ``Σ_i |Φ_i(X)|`` must stay below
    ``Φ_max`` and the total below ``max_chambers``. All budgets are scaled by the one factor
    ``s = min(1, Φ_max / max_X Σ_i|Φ_i|, max_chambers / Σ_i n_i)`` (the networks keep their
    proportions; a pure rescaling leaves each network's τ-fixed leakage unchanged), then
    rounded (at least one chamber each; the largest trimmed until the total fits).

    Args:
        layouts: one :class:`~efn_jax.Layout` per network (signed: Φ < 0 on the far side).
        geometry: the shared :class:`ChamberGeometry`.

    Returns:
        ``{"own": [φ* L ∫|Φ_i|], "joint_peak_density": max Σ|Φ_i| (sampled on 4001 points and
        the breakpoints), "phi_max", "scale": s, "n_chambers": [n_i]}``.

    Raises:
        ValueError: a layout without channel, or more networks than chambers fit.
    """
    layouts = list(layouts)
    if not layouts:
        raise ValueError("layouts must give one layout per network, got none")
    own = []
    for i, lay in enumerate(layouts, start=1):
        if not isinstance(lay, Layout):
            raise TypeError(f"layouts[{i - 1}] must be an efn_jax Layout, got {type(lay).__name__}")
        arc = float(lay.arc_length(1.0))
        if not (math.isfinite(arc) and arc > 0):
            raise ValueError(f"network {i}'s layout has no channel: ∫|Φ| dX = {arc!r}")
        own.append(geometry.chambers_per_unit_phi * arc)
    if len(layouts) > geometry.max_chambers:
        raise ValueError(
            f"{len(layouts)} networks need one chamber each, but only {geometry.max_chambers} fit"
        )
    X = jnp.asarray(_grid_with_breaks(layouts))
    peak = float(np.max(sum(np.abs(np.asarray(lay(X))) for lay in layouts)))
    scale = min(1.0, geometry.phi_max / peak, geometry.max_chambers / sum(own))
    n = [max(1, round(scale * o)) for o in own]
    while sum(n) > geometry.max_chambers:
        n[int(np.argmax(n))] -= 1
    return {
        "own": own,
        "joint_peak_density": peak,
        "phi_max": geometry.phi_max,
        "scale": scale,
        "n_chambers": n,
    }


def joint_chamber_pattern(layouts, geometry: ChamberGeometry, n_chambers=None) -> ChamberPattern:
    """The chambers of several networks placed together on one beam, each labelled.

    Each network's chambers are first put at its own quantiles (as :func:`chamber_pattern`);
    then all of them, sorted along the beam, are projected together onto the walls' set (the
    pitch ``p = b + w_min`` between **any** two chambers, whatever their networks, and the end
    walls), so the networks' chambers interleave where both have channel. Chamber i keeps its
    network label and its side (the sign of its own Φ at its quantile).

    Args:
        layouts: one :class:`~efn_jax.Layout` per network (signed: Φ < 0 on the far side).
        geometry: the shared :class:`ChamberGeometry`.
        n_chambers: chambers per network (a sequence of integers ≥ 1); default
            :func:`joint_budget`'s.

    Returns:
        A :class:`ChamberPattern` with ``network`` labels ``1 … len(layouts)``.

    Raises:
        ValueError: a count that is not an integer ≥ 1, or a total that does not fit.
    """
    layouts = list(layouts)
    if n_chambers is None:
        counts = joint_budget(layouts, geometry)["n_chambers"]
    else:
        counts = list(n_chambers)
        if len(counts) != len(layouts):
            raise ValueError(
                f"n_chambers must give one count per network ({len(layouts)}), got {len(counts)}"
            )
        for i, c in enumerate(counts):
            if isinstance(c, bool) or not isinstance(c, int | np.integer) or c < 1:
                raise ValueError(f"n_chambers[{i}] must be an integer >= 1, got {c!r}")
    total = int(sum(counts))
    if total > geometry.max_chambers:
        raise ValueError(
            f"n_chambers = {list(counts)} (total {total}) does not fit: at most "
            f"{geometry.max_chambers} chambers of {geometry.chamber_width_mm:.3g} mm with "
            f"{geometry.min_wall_mm:.3g} mm walls fit in L = {geometry.L_mm:.4g} mm"
        )
    targets, sides, labels = [], [], []
    for k, (lay, n) in enumerate(zip(layouts, counts), start=1):
        if not isinstance(lay, Layout):
            raise TypeError(f"layouts[{k - 1}] must be an efn_jax Layout, got {type(lay).__name__}")
        t, s = _quantiles(lay, geometry, int(n))
        targets.append(t)
        sides.append(s)
        labels.append(np.full(int(n), k))
    target, side, network = (np.concatenate(v) for v in (targets, sides, labels))
    order = np.lexsort((network, target))  # along the beam; ties by network
    target, side, network = target[order], side[order], network[order]
    x = _project(target, geometry)
    return ChamberPattern(geometry, x, side, displacement_mm=x - target, network=network)


class ScaledLayout(Layout):
    """``Φ(X) = factor · base(X)``: any layout rescaled (its breakpoints kept).

    Attributes:
        base: the layout; factor: the scale (dimensionless).
    """

    base: Layout
    factor: jax.Array

    def __call__(self, X):
        return self.factor * self.base(X)

    def breakpoints(self):
        return self.base.breakpoints()


def scaled_to_pattern(layout: Layout, pattern: ChamberPattern):
    """The continuous layout scaled to the pattern's channel budget (the fair comparison).

    ``∫|Φ| dX`` becomes ``n/(φ* L)``, the budget of the n chambers; a pure rescaling, so the
    continuous layout's τ-fixed leakage is unchanged and only its stroke scales.

    Returns:
        ``(ScaledLayout, factor)``.
    """
    arc = float(layout.arc_length(1.0))
    factor = pattern.n_chambers / (pattern.geometry.chambers_per_unit_phi * arc)
    return ScaledLayout(layout, jnp.asarray(factor)), factor


def _evaluate(objective, model, geometry):
    report = dict(objective.report(model)) if hasattr(objective, "report") else {}
    report["objective"] = float(objective(model))
    tip = float(model.static_deflection(1.0))
    report["static_tip"] = tip
    report["stroke_vs_uniform"] = tip / (-float(model.gain) * geometry.phi_bar * 0.5)
    return report


def fabrication_loss(objective, model, continuous: Layout, pattern: ChamberPattern) -> dict:
    """What building costs: the objective's report for the continuous and the buildable layout.

    The continuous layout is first rescaled to the pattern's channel budget
    (:func:`scaled_to_pattern`), so both have the same number of chambers' worth of channel.

    Args:
        objective: an objective with ``objective(model)`` (and optionally ``report(model)``),
            e.g. :class:`efn_jax.Isolate`.
        model: the base :class:`~efn_jax.Model` (its layout is replaced).
        continuous: the continuous optimum.
        pattern: its :class:`ChamberPattern`.

    Returns:
        ``{"continuous": {...}, "buildable": {...}, "leakage_ratio": buildable/continuous
        (when both report a leakage), "stroke_ratio": …, "pattern": pattern.summary()}``;
        each report carries ``static_tip`` (``D(1)`` under a unit static pressure) and
        ``stroke_vs_uniform`` (over the actuator's uniform ``−K Φ̄/2``).
    """

    scaled, factor = scaled_to_pattern(continuous, pattern)
    cont = _evaluate(objective, eqx.tree_at(lambda m: m.layout, model, scaled), pattern.geometry)
    built = _evaluate(
        objective, eqx.tree_at(lambda m: m.layout, model, pattern.layout()), pattern.geometry
    )
    out = {"continuous": cont, "buildable": built, "budget_factor": factor}
    if "leakage" in cont and "leakage" in built:
        # An exactly isolating continuous layout (Ψ_k'' inviscid) has zero leakage.
        out["leakage_ratio"] = (
            built["leakage"] / cont["leakage"] if cont["leakage"] > 0 else math.inf
        )
    out["stroke_ratio"] = built["static_tip"] / cont["static_tip"]
    out["pattern"] = pattern.summary()
    return out


class ChamberLayout(Layout):
    """A chamber pattern's buildable layout, differentiable in the chamber centres.

    ``Φ = s_i ρ`` on ``[c_i − h, c_i + h]`` and zero elsewhere, with ``ρ = 1/(φ* b)`` (per
    metre → dimensionless: ``1e3/(φ* b_mm)``), ``h = b/(2L)``: the same function as
    :meth:`ChamberPattern.layout`, but the centres are an array (traced), not static edges. Its
    :meth:`rule` puts panel edges at the chamber edges as traced values (the uniform grid and
    the chamber edges sorted together, each panel halved: Φ is constant on a panel), so every
    integral of the model is an exact function of the centres, and its derivative is carried by
    the panels' widths and nodes. Centres must keep their order and not overlap (the walls).

    Attributes:
        centres: ``c_i = x_i/L``, shape ``(n,)``, increasing.
        sides: ``s_i = ±1`` (float), shape ``(n,)``.
        half: ``h = b/(2L)`` (static); density: ``ρ`` (static).
    """

    centres: jax.Array
    sides: jax.Array
    half: float = eqx.field(static=True)
    density: float = eqx.field(static=True)

    @classmethod
    def of(cls, pattern: ChamberPattern) -> ChamberLayout:
        """The layout of a one-network :class:`ChamberPattern` (or ``of_network(i)``'s)."""
        if pattern.n_networks != 1:
            raise ValueError(
                f"ChamberLayout.of needs one network, got {pattern.n_networks}: "
                "use pattern.of_network(i)"
            )
        g = pattern.geometry
        return cls(
            jnp.asarray(pattern.x_mm / g.L_mm),
            jnp.asarray(pattern.side, dtype=float),
            0.5 * g.chamber_width_mm / g.L_mm,
            1e3 / (g.phi_star * g.chamber_width_mm),
        )

    def _edges(self):
        return jnp.stack([self.centres - self.half, self.centres + self.half], 1).reshape(-1)

    def breakpoints(self) -> np.ndarray:
        """The chamber edges, when the centres are concrete.

        Raises:
            ValueError: under a trace: a computation that needs static breakpoints (e.g. the
                inviscid objectives' fixed rule) cannot follow moving chambers; use
                :meth:`ChamberPattern.layout` there, or a viscous/FRF objective.
        """
        try:
            return np.asarray(self._edges(), dtype=np.float64)
        except jax.errors.TracerArrayConversionError:
            raise ValueError(
                "ChamberLayout.breakpoints: the chamber centres are traced, and this "
                "computation needs static breakpoints (the inviscid objectives' fixed rule); "
                "refine with an objective that integrates on the model's rule (viscous "
                "Isolate, PeakAt, MatchMagnitude)"
            ) from None

    def __call__(self, X):
        X = jnp.asarray(X)
        index = jnp.searchsorted(self._edges(), X, side="right")
        chamber = jnp.clip((index - 1) // 2, 0, self.centres.shape[0] - 1)
        return jnp.where(index % 2 == 1, self.sides[chamber] * self.density, 0.0)

    def rule(self, n_panels: int = 64, order: int = 12) -> PanelRule:
        """Panels at the (traced) chamber edges and a uniform grid, each halved (docstring)."""
        t_np, w_np, _ = _gauss_legendre(order)
        dtype = self.centres.dtype
        t, w = jnp.asarray(t_np, dtype), jnp.asarray(w_np, dtype)
        grid = jnp.linspace(0.0, 1.0, n_panels + 1, dtype=dtype)
        edges = jnp.sort(jnp.concatenate([grid, jnp.clip(self._edges(), 0.0, 1.0)]))
        a, b = edges[:-1], edges[1:]
        mid = 0.5 * (a + b)
        sub_a = jnp.stack([a, mid], 1).reshape(-1)
        sub_b = jnp.stack([mid, b], 1).reshape(-1)
        width = sub_b - sub_a
        nodes = sub_a[:, None] + width[:, None] * (t[None, :] + 1.0) / 2.0
        weights = 0.5 * width[:, None] * w[None, :]
        return PanelRule(
            edges=jnp.concatenate([sub_a, sub_b[-1:]]), nodes=nodes, weights=weights, order=order
        )


def refine_pattern(
    objective, model, pattern: ChamberPattern, steps: int = 60, step_mm: float = 0.5
) -> tuple[ChamberPattern, dict]:
    """Re-optimise a pattern's chamber positions for ``objective`` (sides and count kept).

    Projected gradient descent with backtracking on the centres in mm: the gradient of
    ``objective(model with ChamberLayout(x))`` (exact, :class:`ChamberLayout`), a step along
    its direction, then the least-squares projection onto the walls (the placement's own
    projection: pitch ``b + w_min`` between neighbours, whatever their networks, and the end
    walls), accepted only if the objective falls (else the step is halved; the step grows ×1.5
    after a success). It stops after ``steps`` accepted steps, or when no step ≥ 1e-4 mm
    decreases the objective. With several networks the objective is the sum of one objective
    per network, each on its own model with its own chambers (e.g. ``Σ_i log10 L_i``).

    Args:
        objective: ``model -> scalar``, traceable (e.g. :class:`efn_jax.PeakAt`, checked); with
            several networks a sequence, one per network.
        model: the base :class:`~efn_jax.Model` (its layout is replaced); with several
            networks a sequence, one per network.
        pattern: a :class:`ChamberPattern` (its chambers' order along the beam is kept).
        steps: the most accepted steps (≥ 0; 0 returns the pattern unchanged).
        step_mm: the first step's length in mm (> 0).

    Returns:
        ``(refined pattern, {"objective_initial", "objective_final", "steps",
        "max_move_mm"})``; the refined pattern's ``displacement_mm`` is measured from the
        quantile positions of ``pattern`` (the moves add up).

    Raises:
        ValueError: a bad ``steps``/``step_mm``, or not one objective and model per network.
    """
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 0:
        raise ValueError(f"steps must be an integer >= 0, got {steps!r}")
    step_mm = float(step_mm)
    if not (math.isfinite(step_mm) and step_mm > 0):
        raise ValueError(f"step_mm must be a finite length > 0 (mm), got {step_mm!r}")
    g = pattern.geometry
    k = pattern.n_networks
    objectives = list(objective) if k > 1 else [objective]
    models = list(model) if k > 1 else [model]
    if len(objectives) != k or len(models) != k:
        raise ValueError(
            f"the pattern holds {k} networks: give one objective and one model per network, "
            f"got {len(objectives)} and {len(models)}"
        )
    assert pattern.network is not None
    index = [np.flatnonzero(pattern.network == i) for i in range(1, k + 1)]
    bases = [
        eqx.tree_at(lambda m: m.layout, m, ChamberLayout.of(pattern.of_network(i)))
        for i, m in enumerate(models, start=1)
    ]

    @jax.jit
    def value_and_grad(x_mm):
        def f(x):
            total = 0.0
            for q, base, rows in zip(objectives, bases, index):
                centres = x[rows] / g.L_mm
                total = total + q(eqx.tree_at(lambda m: m.layout.centres, base, centres))
            return total

        return jax.value_and_grad(f)(x_mm)

    x = np.asarray(pattern.x_mm, dtype=np.float64)
    value, grad = value_and_grad(jnp.asarray(x))
    value, grad = float(value), np.asarray(grad)
    first, taken, step = value, 0, step_mm
    while taken < steps:
        norm = float(np.linalg.norm(grad))
        if not (math.isfinite(norm) and norm > 0):
            break
        while True:
            trial = _project(x - step * grad / norm, g)
            v, gt = value_and_grad(jnp.asarray(trial))
            if float(v) < value or step < 1e-4:
                break
            step *= 0.5
        if not float(v) < value:
            break
        x, value, grad = trial, float(v), np.asarray(gt)
        taken += 1
        step *= 1.5
    assert pattern.displacement_mm is not None
    quantile = pattern.x_mm - pattern.displacement_mm
    refined = ChamberPattern(
        g, x, pattern.side, displacement_mm=x - quantile, network=pattern.network
    )
    return refined, {
        "objective_initial": first,
        "objective_final": value,
        "steps": taken,
        "max_move_mm": float(np.max(np.abs(x - pattern.x_mm))),
    }
