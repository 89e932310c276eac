"""A chamber pattern's files: its table (CSV), a dimensioned SVG and a DXF drawing.

The pattern (:class:`efn_jax.ChamberPattern`) is read by its attributes (``geometry``,
``x_mm``, ``side``, ``network``, ``n_chambers``, ``n_networks``, ``summary()``); the design
layer builds patterns, this module writes them. The CSV table stores every number with 17
significant digits (``repr``), so reading it back (:func:`parse_table`, which
:func:`efn_jax.read_chamber_table` turns into a pattern) rebuilds the identical layout. DXF
needs ``ezdxf`` (the ``cad`` extra): :func:`require_ezdxf` says so before anything is written.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ._files import write_atomic

__all__ = [
    "DXF_NEEDS",
    "HEADER",
    "HEADER_NETWORKS",
    "TABLE_VERSION",
    "dxf_text",
    "parse_table",
    "require_ezdxf",
    "svg_file_text",
    "svg_text",
    "table_text",
    "write_chamber_pattern",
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

KINDS = ("csv", "svg", "dxf")


# --------------------------------------------------------------------------------------------
# the table


def table_text(pattern) -> str:
    """The chamber table as CSV text (``#`` header lines carry the geometry)."""
    g = pattern.geometry
    half = 0.5 * g.chamber_width_mm
    lines = [f"# {TABLE_VERSION}"]
    lines += [f"# {k}={float(v)!r}" for k, v in g.as_dict().items()]
    lines.append("# side: +1 = near side of the neutral plane (Φ > 0), -1 = far side")
    several = pattern.n_networks > 1
    if several:
        lines.append(
            f"# network: the channel network (own inlet) of the chamber, 1 … {pattern.n_networks}"
        )
    lines.append(HEADER_NETWORKS if several else HEADER)
    for i, (x, s, k) in enumerate(zip(pattern.x_mm, pattern.side, pattern.network), start=1):
        row = f"{i},{float(x)!r},{float(x - half)!r},{float(x + half)!r},{int(s)}"
        lines.append(row + (f",{int(k)}" if several else ""))
    return "\n".join(lines) + "\n"


def parse_table(text: str, source: str):
    """``(meta, x_mm, side, network)`` of a chamber table: the ``# key=value`` header lines
    (strings) and the rows (``network`` all 1 without a network column).

    Raises:
        ValueError: not a chamber table, an unexpected header, a row of the wrong width or
            that cannot be read (naming ``source`` and the line); no row (``rows`` empty:
            the caller reports it after the geometry).
    """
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
    if not rows:
        return meta, None, None, None
    x, side, network = (np.asarray(v) for v in zip(*rows))
    return meta, x, side, network


# --------------------------------------------------------------------------------------------
# the SVG top view


def _drawn_length(g) -> float:
    """The chambers' drawn length across the beam: ``l_f``, or the usable width if shorter."""
    return min(g.segment_length_mm, g.w_mm - 2.0 * g.min_wall_mm)


def _svg_beam(svg, g, ox, oy) -> None:
    body = ET.SubElement(svg, "g", id="beam", stroke="black", fill="none")
    ET.SubElement(body, "rect", x=f"{ox}", y=f"{oy}", width=f"{g.L_mm}", height=f"{g.w_mm}").set(
        "stroke-width", "0.5"
    )
    clamp = ET.SubElement(svg, "g", id="clamp", stroke="black")
    ET.SubElement(clamp, "line", x1=f"{ox}", y1=f"{oy - 5}", x2=f"{ox}", y2=f"{oy + g.w_mm + 5}")
    for k in range(int(g.w_mm // 5) + 2):
        y = oy - 5 + 5 * k
        ET.SubElement(clamp, "line", x1=f"{ox - 6}", y1=f"{y + 5}", x2=f"{ox}", y2=f"{y}")


def _svg_chambers(svg, pattern, ox, y0, a) -> None:
    g = pattern.geometry
    half = 0.5 * g.chamber_width_mm
    chambers = ET.SubElement(svg, "g", id="chambers")
    several = pattern.n_networks > 1
    for i, (x, s, k) in enumerate(zip(pattern.x_mm, pattern.side, pattern.network), start=1):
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


def _svg_channels(svg, pattern, ox, y0, a) -> None:
    """The serpentine of each network: inlet along the lower edge to its first chamber, then
    alternate ends (several networks: each its own path, drawn schematically)."""
    several = pattern.n_networks > 1
    for k in range(1, pattern.n_networks + 1):
        xs = pattern.x_mm[pattern.network == k]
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


def _svg_dimensions(svg, pattern, ox, oy) -> None:
    g = pattern.geometry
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
    for i, x in enumerate(pattern.x_mm, start=1):
        xx = ox + x
        ET.SubElement(dims, "line", x1=f"{xx:.6f}", y1=f"{yb + 1}", x2=f"{xx:.6f}", y2=f"{yb + 6}")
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


def _svg_notes(svg, pattern, a, margin, y) -> None:
    """The title block: the counts per side (and network), b, l_f, w_min, the pitch, Φ_max."""
    g = pattern.geometry
    s = pattern.summary()
    notes = [
        f"{pattern.n_chambers} chambers ({s['near_side']} near side, filled; "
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
        ET.SubElement(block, "text", x=f"{margin}", y=f"{y + 5 * k}").text = line


def svg_text(pattern) -> str:
    """A dimensioned top view (1 user unit = 1 mm): outline, chambers, channel, dimensions.

    Near-side chambers are filled, far-side chambers dashed (hidden). Ordinate dimensions
    give every chamber centre from the clamp; the title block gives b, l_f, w_min, Φ_max.
    """
    g = pattern.geometry
    margin, top = 30.0, 40.0
    tick_space = 14.0 + 2.2 * max(len(f"{x:.2f}") for x in pattern.x_mm)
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
    _svg_beam(svg, g, ox, oy)
    a = _drawn_length(g)
    y0 = oy + 0.5 * (g.w_mm - a)
    _svg_chambers(svg, pattern, ox, y0, a)
    _svg_channels(svg, pattern, ox, y0, a)
    _svg_dimensions(svg, pattern, ox, oy)
    _svg_notes(svg, pattern, a, margin, oy + g.w_mm + tick_space + 10)
    ET.indent(svg)
    return ET.tostring(svg, encoding="unicode", xml_declaration=False)


def svg_file_text(pattern) -> str:
    """:func:`svg_text` with its XML declaration: what a ``.svg`` file holds."""
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + svg_text(pattern)


# --------------------------------------------------------------------------------------------
# the DXF drawing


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


def dxf_text(pattern) -> str:
    """The top view of a :class:`~efn_jax.ChamberPattern` as DXF R2010 text in millimetres
    (needs ``ezdxf``: extra ``cad``).

    Layers: ``OUTLINE`` (beam), ``CHAMBERS_NEAR``, ``CHAMBERS_FAR`` (dashed), ``CHANNEL``
    (the serpentine's centre line), ``DIMENSIONS`` (L, w and a chain of chamber pitches).
    With several networks the chamber and channel layers are per network:
    ``NETWORK<i>_NEAR``, ``NETWORK<i>_FAR`` (dashed) and ``NETWORK<i>_CHANNEL``.
    """
    require_ezdxf()
    import ezdxf
    from ezdxf import units

    g = pattern.geometry
    several = pattern.n_networks > 1
    assert pattern.network is not None

    def layer(k: int, what: str) -> str:
        if several:
            return f"NETWORK{k}_{what}"
        return "CHANNEL" if what == "CHANNEL" else f"CHAMBERS_{what}"

    doc = ezdxf.new("R2010", setup=True)
    doc.units = units.MM
    layers = [("OUTLINE", 7, "CONTINUOUS")]
    for k in range(1, pattern.n_networks + 1):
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
    a = _drawn_length(g)
    y0 = 0.5 * (g.w_mm - a)
    half = 0.5 * g.chamber_width_mm
    for x, s, k in zip(pattern.x_mm, pattern.side, pattern.network):
        msp.add_lwpolyline(
            [(x - half, y0), (x + half, y0), (x + half, y0 + a), (x - half, y0 + a)],
            close=True,
            dxfattribs={"layer": layer(int(k), "NEAR" if s > 0 else "FAR")},
        )
    for k in range(1, pattern.n_networks + 1):
        xs = pattern.x_mm[pattern.network == k]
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
    chain = np.concatenate([[0.0], pattern.x_mm])
    for x0, x1 in zip(chain[:-1], chain[1:]):
        msp.add_linear_dim(base=(0, -10), p1=(x0, y0), p2=(x1, y0), dxfattribs=dim).render()
    msp.add_text(
        f"{pattern.n_chambers} chambers; b = {g.chamber_width_mm:.3g} mm, l_f = "
        f"{g.segment_length_mm:.4g} mm, min wall {g.min_wall_mm:.3g} mm",
        height=3.0,
        dxfattribs={"layer": "DIMENSIONS"},
    ).set_placement((0, -24))
    buffer = io.StringIO()
    doc.write(buffer)
    return buffer.getvalue()


# --------------------------------------------------------------------------------------------
# files


def file_text(pattern, kind: str) -> str:
    """What ``<stem>.<kind>`` holds: the table (``"csv"``), the SVG or the DXF drawing."""
    if kind == "csv":
        return table_text(pattern)
    if kind == "svg":
        return svg_file_text(pattern)
    return dxf_text(pattern)


def write_chamber_pattern(pattern, out_dir, stem: str = "chambers", kinds=KINDS) -> dict:
    """Write a chamber pattern's ``<stem>.csv``, ``<stem>.svg`` and ``<stem>.dxf`` into a folder.

    Each file is written atomically (:func:`efn_jax.write_atomic`); the table read back with
    :func:`efn_jax.read_chamber_table` gives the same pattern.

    Args:
        pattern: the :class:`~efn_jax.ChamberPattern`.
        out_dir: the folder (created if missing).
        stem: the files' name without the suffix.
        kinds: which of ``"csv"``, ``"svg"``, ``"dxf"`` to write (default all three).

    Returns:
        ``{kind: Path}`` of the files written.

    Raises:
        ImportError: ``"dxf"`` asked for and ``ezdxf`` (extra ``cad``) not installed;
            checked before anything is written, so nothing is left half done.
        ValueError: an unknown kind.

    Example:
        >>> import tempfile, efn_jax as ej
        >>> act = ej.Actuator.gamus2018()
        >>> pattern = ej.chamber_pattern(ej.Uniform(float(act.phi_bar)),
        ...                              ej.ChamberGeometry.from_actuator(act))
        >>> paths = ej.write_chamber_pattern(pattern, tempfile.mkdtemp(), kinds=("csv",))
        >>> ej.read_chamber_table(paths["csv"]).n_chambers
        25
    """
    kinds = tuple(kinds)
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise ValueError(f"kinds must be among 'csv', 'svg', 'dxf', got {unknown!r}")
    if "dxf" in kinds:
        require_ezdxf()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return {k: write_atomic(out / f"{stem}.{k}", file_text(pattern, k)) for k in kinds}
