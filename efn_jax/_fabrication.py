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

import jax
import jax.numpy as jnp
import numpy as np

from ._layouts import Layout, Segments

__all__ = [
    "ChamberGeometry",
    "ChamberPattern",
    "chamber_pattern",
    "fabrication_loss",
    "read_chamber_table",
]

TABLE_VERSION = "efn_jax chamber table v1"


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
    """

    geometry: ChamberGeometry
    x_mm: np.ndarray
    side: np.ndarray
    displacement_mm: np.ndarray | None = None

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

    @property
    def n_chambers(self) -> int:
        return int(self.x_mm.size)

    def layout(self) -> Segments:
        """The buildable layout: ``s_i/(φ* b)`` on each footprint, zero between (docstring)."""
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
        assert self.displacement_mm is not None  # filled in by __post_init__
        return {
            "n_chambers": self.n_chambers,
            "near_side": int(np.sum(self.side > 0)),
            "far_side": int(np.sum(self.side < 0)),
            "side_changes": int(np.sum(np.diff(self.side) != 0)),
            "min_wall_mm": float(gaps.min()) if gaps.size else None,
            "max_displacement_mm": float(np.max(np.abs(self.displacement_mm))),
            "phi_max": g.phi_max,
            "geometry": g.as_dict(),
        }

    # -- table ------------------------------------------------------------------------------
    def table(self) -> str:
        """The chamber table as CSV text (``#`` header lines carry the geometry)."""
        g = self.geometry
        half = 0.5 * g.chamber_width_mm
        lines = [f"# {TABLE_VERSION}"]
        lines += [f"# {k}={float(v)!r}" for k, v in g.as_dict().items()]
        lines.append("# side: +1 = near side of the neutral plane (Φ > 0), -1 = far side")
        lines.append("index,x_mm,x_start_mm,x_end_mm,side")
        for i, (x, s) in enumerate(zip(self.x_mm, self.side), start=1):
            lines.append(f"{i},{float(x)!r},{float(x - half)!r},{float(x + half)!r},{int(s)}")
        return "\n".join(lines) + "\n"

    def to_csv(self, path) -> Path:
        path = Path(path)
        path.write_text(self.table(), encoding="utf-8")
        return path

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
        for i, (x, s) in enumerate(zip(self.x_mm, self.side), start=1):
            attrs = {
                "x": f"{ox + x - half:.6f}",
                "y": f"{y0:.6f}",
                "width": f"{g.chamber_width_mm:.6f}",
                "height": f"{a:.6f}",
                "id": f"chamber-{i}",
                "class": "near" if s > 0 else "far",
                "stroke": "#1f4e9e" if s > 0 else "#b22222",
                "stroke-width": "0.3",
                "fill": "#9ec3ff" if s > 0 else "none",
            }
            if s < 0:
                attrs["stroke-dasharray"] = "1.5,1"
            ET.SubElement(chambers, "rect", attrs)
        # The serpentine: inlet along the lower edge to chamber 1, then alternate ends.
        path = [f"M {ox - 8:.3f} {y0 + a:.3f}", f"L {ox + self.x_mm[0]:.3f} {y0 + a:.3f}"]
        end_y = y0 + a
        for x0, x1 in zip(self.x_mm[:-1], self.x_mm[1:]):
            end_y = y0 if end_y == y0 + a else y0 + a
            path.append(f"L {ox + x0:.3f} {end_y:.3f} L {ox + x1:.3f} {end_y:.3f}")
        path.append(f"L {ox + self.x_mm[-1]:.3f} {y0 if end_y == y0 + a else y0 + a:.3f}")
        channel = ET.SubElement(svg, "path", id="channel", d=" ".join(path), fill="none")
        channel.set("stroke", "#555555")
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
        path = Path(path)
        path.write_text('<?xml version="1.0" encoding="UTF-8"?>\n' + self.svg(), encoding="utf-8")
        return path

    def to_dxf(self, path) -> Path:
        """Write :meth:`dxf` to ``path``."""
        path = Path(path)
        path.write_text(self.dxf(), encoding="utf-8")
        return path

    def dxf(self) -> str:
        """The top view as DXF R2010 text in millimetres (needs ``ezdxf``: extra ``cad``).

        Layers: ``OUTLINE`` (beam), ``CHAMBERS_NEAR``, ``CHAMBERS_FAR`` (dashed), ``CHANNEL``
        (the serpentine's centre line), ``DIMENSIONS`` (L, w and a chain of chamber pitches).
        """
        require_ezdxf()
        import ezdxf
        from ezdxf import units

        g = self.geometry
        doc = ezdxf.new("R2010", setup=True)
        doc.units = units.MM
        for name, color, linetype in (
            ("OUTLINE", 7, "CONTINUOUS"),
            ("CHAMBERS_NEAR", 5, "CONTINUOUS"),
            ("CHAMBERS_FAR", 1, "DASHED"),
            ("CHANNEL", 8, "CONTINUOUS"),
            ("DIMENSIONS", 3, "CONTINUOUS"),
        ):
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
        for x, s in zip(self.x_mm, self.side):
            layer = "CHAMBERS_NEAR" if s > 0 else "CHAMBERS_FAR"
            msp.add_lwpolyline(
                [(x - half, y0), (x + half, y0), (x + half, y0 + a), (x - half, y0 + a)],
                close=True,
                dxfattribs={"layer": layer},
            )
        points = [(-8.0, y0), (self.x_mm[0], y0)]
        end_y = y0
        for x0, x1 in zip(self.x_mm[:-1], self.x_mm[1:]):
            end_y = y0 + a if end_y == y0 else y0
            points += [(x0, end_y), (x1, end_y)]
        points.append((self.x_mm[-1], y0 + a if end_y == y0 else y0))
        msp.add_lwpolyline(points, dxfattribs={"layer": "CHANNEL"})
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
    header_seen = False
    for number, line in enumerate(lines[1:], start=2):
        if line.startswith("#"):
            key, sep, value = line[1:].strip().partition("=")
            if sep:
                meta[key.strip()] = value.strip()
            continue
        if not header_seen:
            if line != "index,x_mm,x_start_mm,x_end_mm,side":
                raise ValueError(f"{source}: line {number}: unexpected header {line!r}")
            header_seen = True
            continue
        fields = line.split(",")
        if len(fields) != 5:
            raise ValueError(f"{source}: line {number}: expected 5 fields, got {len(fields)}")
        try:
            rows.append((float(fields[1]), int(fields[4])))
        except ValueError:
            raise ValueError(f"{source}: line {number}: cannot read {line!r}") from None
    names = [f.name for f in dataclasses.fields(ChamberGeometry)]
    missing = [n for n in names if n not in meta]
    if missing:
        raise ValueError(f"{source}: the header lacks {missing}")
    geometry = ChamberGeometry(**{n: float(meta[n]) for n in names})
    if not rows:
        raise ValueError(f"{source}: the table lists no chamber")
    x, side = (np.asarray(v) for v in zip(*rows))
    return ChamberPattern(geometry, x, side)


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
    X = _invert_arc(layout, (np.arange(n) + 0.5) / n)
    phi = np.asarray(layout(jnp.asarray(X)))
    side = np.where(phi < 0, -1, 1)
    target = X * geometry.L_mm
    p = geometry.pitch_mm
    lo, hi = geometry.bounds_mm
    shift = np.arange(n) * p
    y = np.clip(_isotonic(target - shift), lo, hi - (n - 1) * p)
    x = y + shift
    # Rounding in y + shift can leave a gap a few ulp short of the pitch: nudge forwards.
    for i in range(1, n):
        x[i] = max(x[i], x[i - 1] + p)
    return ChamberPattern(geometry, x, side, displacement_mm=x - target)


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
    import equinox as eqx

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
