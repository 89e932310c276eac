"""The files of a design run: the layout table, ``layout.json``, ``summary.json``, figures.

The design layer (:func:`efn_jax.design`) computes what they show — the layout sampled on
501 points, the tip FRF before and after, the modal participations — and hands the numbers
here; this module formats and draws them (matplotlib on first use) and writes them, each file
atomically (into a folder, or staged in a :class:`~efn_jax._io._files.RunFolder`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _files

__all__ = ["design_figures", "design_files", "layout_csv", "layouts_csv", "write_files"]

#: Beam points of the layout tables.
X_TABLE = np.linspace(0.0, 1.0, 501)


def layout_csv(X, phi) -> str:
    """``X,Phi`` rows (X with 6 decimals, Φ with 12 significant digits)."""
    return "X,Phi\n" + "".join(f"{x:.6f},{p:.12g}\n" for x, p in zip(X, phi))


def layouts_csv(columns: dict, X=X_TABLE) -> str:
    """``X,<label>,...``: layouts ``{label: Φ}`` on the points X (Φ with 12 significant digits)."""
    import jax.numpy as jnp

    labels = list(columns)
    values = [np.asarray(columns[k](jnp.asarray(X))) for k in labels]
    lines = [",".join(["X", *labels])]
    for i, x in enumerate(X):
        lines.append(",".join([f"{x:.6f}", *(f"{v[i]:.12g}" for v in values)]))
    return "\n".join(lines) + "\n"


def design_figures(layout, nu, curves, resonances, participation=None) -> dict[str, bytes]:
    """``layout.png`` (Φ and the channel sketch), ``frf.png`` (the tip FRF ``curves``, dashed
    at the ``resonances``) and, given ``participation = (n, {label: E_n})``, the modal
    participation bars ``participation.png`` (PNG bytes)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from . import _plot

    files = {}
    fig = _plot.plot_layout(layout, title="optimised layout")
    files["layout.png"] = _plot.png_bytes(fig)
    fig = _plot.plot_frf(nu, curves, title="tip FRF before/after", resonances=resonances)
    files["frf.png"] = _plot.png_bytes(fig)
    if participation is not None:
        n, energies = participation
        fig, axes = _plot.figure(1, 1)
        ax = axes[0, 0]
        for shift, (label, E) in zip((-0.2, 0.2), energies.items()):
            E = np.asarray(E)
            ax.bar(n + shift, np.maximum(E / E.sum(), 1e-18), width=0.4, label=label)
        ax.set_yscale("log")
        ax.set_xlabel("mode n")
        ax.set_ylabel("participation $E_n/\\Sigma E$")
        ax.legend()
        files["participation.png"] = _plot.png_bytes(fig)
    return files


def design_files(X, phi, layout: dict, summary: dict, figures: dict | None = None) -> dict:
    """``{name: text or bytes}``: ``layout.csv`` (:func:`layout_csv`), ``layout.json``,
    ``summary.json`` and the ``figures`` (:func:`design_figures`)."""
    files: dict = {
        "layout.csv": layout_csv(X, phi),
        "layout.json": _files.json_text(layout),
        "summary.json": _files.json_text(summary),
    }
    files.update(figures or {})
    return files


def write_files(out_dir, files: dict) -> None:
    """Write ``{name: data}`` into ``out_dir``: staged in a run folder, or each file atomically
    into a plain folder (created if missing)."""
    if isinstance(out_dir, _files.RunFolder):
        for name, data in files.items():
            out_dir.write(name, data)
        return
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        _files.write_atomic(out / name, data)
