"""Matplotlib figures (Agg backend; every function returns the Figure, the caller saves it).

Publication defaults (:data:`STYLE`): serif-free 9 pt text, thin lines, light grids, a fixed
figure size so that the PNG's pixel size is ``figsize × dpi`` (no tight bounding box).
:func:`save` writes a figure atomically.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

__all__ = [
    "STYLE",
    "figure",
    "plot_frf",
    "plot_layout",
    "plot_pressure",
    "plot_snapshots",
    "plot_step_responses",
    "plot_stepped_sine",
    "plot_time_response",
    "png_bytes",
    "save",
]

#: rcParams applied to every figure made here.
STYLE = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "mathtext.fontset": "dejavusans",
}

#: Default figure size in inches (6.4 × 4.0 → 960 × 600 px at 150 dpi).
FIGSIZE = (6.4, 4.0)


def figure(nrows=1, ncols=1, figsize=FIGSIZE, **kwargs):
    """A new ``(fig, axes)`` with :data:`STYLE` and a constrained layout."""
    with plt.rc_context(STYLE):
        fig = Figure(figsize=figsize, layout="constrained")
        axes = fig.subplots(nrows, ncols, squeeze=False, **kwargs)
        for ax in axes.flat:
            _style_axes(ax)
    return fig, axes


def _style_axes(ax):
    for key, value in (("top", False), ("right", False)):
        ax.spines[key].set_visible(value)
    ax.grid(True, alpha=0.3, linewidth=0.5, which="major")
    ax.tick_params(labelsize=8)


def png_bytes(fig: Figure, dpi: int = 150) -> bytes:
    """The PNG encoding of ``fig`` at ``dpi`` (pixel size ``figsize × dpi``)."""
    buffer = io.BytesIO()
    # matplotlib's stubs want Literal rc keys; STYLE's keys are valid rcParams names
    with plt.rc_context(STYLE):  # type: ignore[arg-type]
        fig.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()


def save(fig: Figure, path, dpi: int = 150) -> None:
    """Save ``fig`` as PNG at ``path`` with :func:`efn_jax._files.write_atomic`."""
    from ._files import write_atomic

    write_atomic(path, png_bytes(fig, dpi))


def _resonance_lines(ax, nu_min, nu_max, n=8, frequencies=None):
    """Dashed lines at the resonances: the EB ``α_n²`` (n ≤ 8) or the given ``frequencies``."""
    from .._core._modes import cantilever_eigenvalues

    if frequencies is None:
        values, name = np.asarray(cantilever_eigenvalues(n), float) ** 2, r"\alpha_{k}^2"
    else:
        values, name = np.asarray(frequencies, float).ravel(), r"\omega_{k}"
    for k, w in enumerate(values, 1):
        if nu_min <= w <= nu_max:
            ax.axvline(w, color="0.4", linestyle="--", linewidth=0.7, zorder=0)
            ax.annotate(
                "$" + name.replace("{k}", f"{{{k}}}") + "$",
                (w, 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(2, -2),
                textcoords="offset points",
                fontsize=7,
                va="top",
                color="0.3",
            )


def plot_time_response(T, curves, *, xlabel="$T = \\Omega t$", ylabel="$D = d/h$", title=None):
    """Lines ``curves[label](T)``: ``curves`` maps labels to arrays of shape ``T.shape``."""
    fig, axes = figure()
    ax = axes[0, 0]
    for label, y in curves.items():
        ax.plot(T, y, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_xlim(float(np.min(T)), float(np.max(T)))
    if title:
        ax.set_title(title)
    if len(curves) > 1:
        ax.legend()
    return fig


def plot_step_responses(panels, *, xlabel="$t$ [s]", ylabel="$-d(L, t)$ [mm]"):
    """Fig. 2: one panel per fluid.

    Args:
        panels: list of ``(title, t, {label: (y, style_dict)})``.
    """
    fig, axes = figure(1, len(panels), figsize=(7.2, 3.0), sharey=True)
    for ax, (title, t, curves) in zip(axes[0], panels):
        for label, (y, style) in curves.items():
            ax.plot(t, y, label=label, **style)
        ax.set_title(title)
        ax.set_xlabel(xlabel)
        ax.set_xlim(float(t[0]), float(t[-1]))
    axes[0, 0].set_ylabel(ylabel)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(labels))
    return fig


def plot_frf(
    nu,
    curves,
    *,
    xlabel="$\\nu = \\omega/\\Omega$",
    ylabel="$|D/\\bar P|$",
    title=None,
    resonances=True,
    phase=False,
):
    """FRF amplitude on log–log axes with dashed resonance lines.

    Args:
        nu: frequencies ``(F,)`` (ν, or Hz with a matching ``xlabel``; resonance lines assume ν).
        curves: ``{label: complex or real array (F,)}`` or ``{label: (array, style_dict)}``.
        resonances: ``True`` for the EB ``α_n²`` (n ≤ 8), ``False`` for none, or an array of
            the model's own ``ω_n`` (``model.basis.frequencies()``; a Timoshenko beam's are lower).
        phase: add a second panel with ``arg D`` in radians.
    """
    fig, axes = figure(2 if phase else 1, 1, figsize=(6.4, 5.0) if phase else FIGSIZE, sharex=True)
    ax = axes[0, 0]
    for label, value in curves.items():
        y, style = value if isinstance(value, tuple) else (value, {})
        ax.loglog(nu, np.abs(y), label=label, **style)
        if phase:
            axes[1, 0].semilogx(nu, np.unwrap(np.angle(y)), label=label, **style)
    if resonances is not False and resonances is not None:
        given = None if resonances is True else resonances
        for a in axes[:, 0]:
            _resonance_lines(a, float(np.min(nu)), float(np.max(nu)), frequencies=given)
    ax.set_ylabel(ylabel)
    ax.set_xlim(float(np.min(nu)), float(np.max(nu)))
    ax.grid(True, which="minor", alpha=0.12, linewidth=0.4)
    if phase:
        axes[1, 0].set_ylabel(r"$\arg D$ [rad]")
        axes[1, 0].set_xlabel(xlabel)
    else:
        ax.set_xlabel(xlabel)
    if title:
        ax.set_title(title)
    if len(curves) > 1 or phase:
        ax.legend(loc="lower left")
    return fig


def plot_snapshots(X, T, D, *, title=None, ax=None, cmap="viridis", ylabel="$D = d/h$"):
    """Spatial snapshots ``D(X, T_k)`` in the style of Fig. 4(a): one line per time.

    Args:
        X: ``(Q,)`` beam points; T: ``(S,)`` times; D: ``(S, Q)``.
        ax: draw into this Axes (then the returned figure is the axes' figure).
    """
    if ax is None:
        fig, axes = figure()
        ax = axes[0, 0]
    else:
        fig = ax.figure
    colors = matplotlib.colormaps[cmap](np.linspace(0.0, 0.9, len(T)))
    for k, (t, c) in enumerate(zip(T, colors)):
        ax.plot(X, D[k], color=c, label=f"T = {t:.3g}")
    ax.axhline(0.0, color="0.5", linewidth=0.6)
    ax.set_xlabel("$X = x/L$")
    ax.set_ylabel(ylabel)
    ax.set_xlim(0.0, 1.0)
    if title:
        ax.set_title(title)
    ax.legend(fontsize=6.5, ncol=2, loc="best")
    return fig


def plot_pressure(T, X, P, *, xlabel="$T = \\Omega t$"):
    """Pressure ``P(X, T)`` at the output points: one line per X."""
    curves = {f"X = {x:g}": P[:, k] for k, x in enumerate(X)}
    return plot_time_response(T, curves, xlabel=xlabel, ylabel="$P = p/E$")


def plot_elastica(shape, *, title=None):
    """The exact static shape (elastica) and the linear theory's, in units of L.

    Args:
        shape: an :class:`efn_jax.Elastica` (``x, z`` exact; linear ``(X, z_linear)``).
        title: optional title.
    """
    fig, axes = figure()
    ax = axes[0, 0]
    ax.plot(np.asarray(shape.x), np.asarray(shape.z), color="C0", label="exact (elastica)")
    ax.plot(
        np.asarray(shape.X), np.asarray(shape.z_linear), "--", color="C3", label="linear theory"
    )
    ax.plot([0.0, 1.0], [0.0, 0.0], color="0.6", linewidth=0.8, label="undeformed")
    ax.set_xlabel("$x/L$")
    ax.set_ylabel("$z/L$")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    error = 100 * float(shape.tip_error)
    ax.set_title(title or f"static shape: linear tip off the exact one by {error:.2g} %")
    return fig


def plot_layout(layout, *, n_channels=60, title=None):
    """The channel layout: Φ(X) (top) and a sketch of the serpentine channels on the beam.

    The sketch draws the beam as a rectangle with its neutral plane dashed; channel segments
    are vertical strokes above the midline where Φ > 0 and below where Φ < 0, spaced so that
    their local density follows |Φ| (``n_channels`` strokes for the whole beam), joined at
    alternate ends like the serpentine they are.
    """
    X = np.linspace(0.0, 1.0, 801)
    phi = np.asarray(layout(X), float)
    fig, axes = figure(2, 1, figsize=(6.4, 4.2), sharex=True, height_ratios=[1.6, 1.0])
    ax, sk = axes[0, 0], axes[1, 0]
    ax.plot(X, phi, color="C0")
    ax.fill_between(X, phi, 0.0, where=phi >= 0, color="C0", alpha=0.15, linewidth=0)
    ax.fill_between(X, phi, 0.0, where=phi < 0, color="C3", alpha=0.15, linewidth=0)
    ax.axhline(0.0, color="0.5", linewidth=0.6)
    ax.set_ylabel(r"$\Phi(X)$")
    if title:
        ax.set_title(title)

    # sketch: positions X_k with ∫_0^{X_k} |Φ| = (k + 1/2) S(1)/n
    density = np.abs(phi)
    S = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(X))])
    sk.add_patch(
        matplotlib.patches.Rectangle(
            (0.0, -1.0), 1.0, 2.0, facecolor="0.93", edgecolor="0.3", linewidth=0.8
        )
    )
    sk.plot([0, 1], [0, 0], color="0.5", linestyle="--", linewidth=0.6)
    sk.add_patch(
        matplotlib.patches.Rectangle(
            (-0.03, -1.3), 0.03, 2.6, facecolor="0.6", hatch="///", edgecolor="0.3", linewidth=0.6
        )
    )
    if S[-1] > 0:
        targets = (np.arange(n_channels) + 0.5) * S[-1] / n_channels
        xs = np.interp(targets, S, X)
        signs = np.sign(np.interp(xs, X, phi))
        prev = None
        for k, (x, s) in enumerate(zip(xs, signs)):
            if s == 0:
                prev = None
                continue
            y0, y1 = (0.15, 0.85) if s > 0 else (-0.85, -0.15)
            color = "C0" if s > 0 else "C3"
            sk.plot([x, x], [y0, y1], color=color, linewidth=0.9)
            if prev is not None and prev[1] == s:
                y = y1 if k % 2 else y0
                sk.plot([prev[0], x], [y, y], color=color, linewidth=0.9)
            prev = (x, s)
    sk.set_xlim(-0.04, 1.0)
    sk.set_ylim(-1.4, 1.4)
    sk.set_yticks([-0.5, 0.5], ["Φ < 0", "Φ > 0"])
    sk.grid(False)
    sk.set_xlabel("$X = x/L$ (clamped at X = 0, inlet at the clamp)")
    return fig


def plot_stepped_sine(
    f_curve,
    amp_curve,
    f_points,
    amp_points,
    *,
    xlabel="$f$ [Hz]",
    ylabel="amplitude [% of peak]",
    title=None,
):
    """Fig. 6-style stepped sine: the FRF curve (line) and steady amplitudes (crosses)."""
    fig, axes = figure()
    ax = axes[0, 0]
    ax.plot(f_curve, amp_curve, color="k", label="FRF (closed form)")
    ax.plot(
        f_points,
        amp_points,
        "x",
        color="C3",
        markersize=7,
        mew=1.5,
        label="stepped sine (time domain, steady amplitude)",
    )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_xlim(float(np.min(f_curve)), float(np.max(f_curve)))
    if title:
        ax.set_title(title)
    ax.legend()
    return fig
