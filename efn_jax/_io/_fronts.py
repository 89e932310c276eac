"""A leakage–stroke front as a CSV table and a figure (:func:`efn_jax.trace_front`'s points).

The points are read by their attributes (``floor``, ``stroke``, ``leakage``, ``steps``,
``multiplier``, ``dominated``); the non-dominated envelope is the design layer's
(:func:`efn_jax._design._stroke.front_envelope`) and is handed in.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

__all__ = ["front_csv", "front_figure", "plot_front"]

_COLUMNS = [
    "label",
    "floor",
    "stroke_fraction",
    "leakage",
    "steps",
    "multiplier",
    "dominated",
    "envelope_leakage",
    "envelope_floor",
]


def front_csv(fronts: dict, envelopes: dict) -> str:
    """Fronts ``{label: [point, ...]}`` as CSV text, one row per point (``repr``: 17 digits).

    Args:
        fronts: the points of each front.
        envelopes: ``{label: [(envelope leakage, index of the point that gives it), ...]}``
            (index ``-1``: no design feasible there).
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(_COLUMNS)
    for label, points in fronts.items():
        for p, (L_env, j) in zip(points, envelopes[label]):
            writer.writerow(
                [
                    label,
                    repr(float(p.floor)),
                    repr(float(p.stroke)),
                    repr(float(p.leakage)),
                    p.steps,
                    repr(float(p.multiplier)),
                    int(p.dominated),
                    repr(float(L_env)),
                    repr(float(points[j].floor)) if j >= 0 else "nan",
                ]
            )
    return buffer.getvalue()


def front_figure(fronts: dict, references: dict | None = None, mode: int = 2):
    """Leakage vs stroke (log y), one curve per label; ``references``: {label: (f_max, L)}
    (``Ψ_k''`` at the density bound: dashed up to its largest stroke). Returns the figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for label, points in fronts.items():
        f = [p.stroke for p in points]
        L = [p.leakage for p in points]
        (line,) = ax.plot(f, L, "o-", ms=3, label=label)
        if references and label in references:
            f_max, L_ref = references[label]
            ax.plot([0, f_max], [L_ref, L_ref], "--", color=line.get_color(), lw=1)
            ax.plot([f_max], [L_ref], "x", color=line.get_color())
    ax.set_yscale("log")
    ax.set_xlabel("stroke fraction $f$ (uniform layout = 1)")
    ax.set_ylabel(f"leakage $L_{mode}$")
    ax.set_title(f"leakage–stroke fronts (dashed: $\\Psi_{mode}''$ at the density bound)")
    ax.legend(fontsize=8)
    return fig


def plot_front(path, fronts: dict, references: dict | None = None) -> Path:
    """Write :func:`front_figure` as a PNG (150 dpi), atomically."""
    import matplotlib.pyplot as plt

    from ._files import write_atomic

    fig = front_figure(fronts, references)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=150)
    plt.close(fig)
    return write_atomic(Path(path), buffer.getvalue())
