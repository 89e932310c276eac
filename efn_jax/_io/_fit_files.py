"""A calibration's files: ``summary.json`` and two figures (fitted vs measured, residuals).

The fit (:func:`efn_jax.fit`) returns a :class:`~efn_jax.FitResult`, which holds numbers only;
here they are drawn (matplotlib on first use) and written, each file atomically.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from . import _files

__all__ = ["fit_figures", "fit_files", "write_fit"]


def _frequency_figures(plt, result, label):
    nu, H, Hm = result.data.nu, result.data.response, result.fitted
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 5.6))
    a1.loglog(nu, np.abs(H), "o", ms=3, label="measured")
    a1.loglog(nu, np.abs(Hm), "-", label="fit")
    a1.set_ylabel("|D/P̄|")
    a1.legend()
    a1.set_title(label, fontsize=8)
    a2.semilogx(nu, np.unwrap(np.angle(H)), "o", ms=3)
    a2.semilogx(nu, np.unwrap(np.angle(Hm)), "-")
    a2.set_ylabel("phase (rad)")
    a2.set_xlabel("ν = ω/Ω")
    n = nu.size
    fig2, (b1, b2) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 4.8))
    b1.semilogx(nu, result.residuals[:n], ".")
    b1.set_ylabel("log-magnitude residual")
    b2.semilogx(nu, result.residuals[n:], ".")
    b2.set_ylabel("phase residual (rad)")
    b2.set_xlabel("ν = ω/Ω")
    for b in (b1, b2):
        b.axhline(0.0, color="k", lw=0.5)
    return fig, fig2


def _time_figures(plt, result, label):
    T = result.data.T
    fig, a1 = plt.subplots(figsize=(6.4, 4.0))
    a1.plot(T, result.data.D, ".", ms=2, label="measured")
    a1.plot(T, result.fitted, "-", lw=1.2, label="fit")
    a1.set_xlabel("T = Ωt")
    a1.set_ylabel("D = d/h")
    a1.legend()
    a1.set_title(label, fontsize=8)
    fig2, b1 = plt.subplots(figsize=(6.4, 3.0))
    b1.plot(T, result.residuals, ".", ms=2)
    b1.axhline(0.0, color="k", lw=0.5)
    b1.set_xlabel("T = Ωt")
    b1.set_ylabel("residual D")
    b1.set_title(f"σ = {result.sigma:.3g}", fontsize=8)
    return fig, fig2


def fit_figures(result):
    """``(fit_figure, residual_figure)`` of a :class:`~efn_jax.FitResult` (matplotlib,
    Agg-safe): the measured and fitted tip response (magnitude and phase of an FRF), and the
    residuals."""
    import matplotlib

    if matplotlib.get_backend().lower() not in (
        "agg",
        "module://matplotlib_inline.backend_inline",
    ):
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    label = ", ".join(
        f"{n} = {result.estimates[n]:.4g} ± {result.stderr[n]:.2g}" for n in result.names
    )
    draw = _frequency_figures if result.kind == "frequency_response" else _time_figures
    fig, fig2 = draw(plt, result, label)
    fig.tight_layout()
    fig2.tight_layout()
    return fig, fig2


def fit_files(result, summary: dict | None = None) -> dict[str, bytes | str]:
    """``{"fit.png": bytes, "residuals.png": bytes, "summary.json": text}`` (``summary``
    default: ``result.summary()``)."""
    import matplotlib.pyplot as plt

    out: dict[str, bytes | str] = {}
    fig_fit, fig_res = fit_figures(result)
    for name, fig in (("fit.png", fig_fit), ("residuals.png", fig_res)):
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=110)
        out[name] = buffer.getvalue()
        plt.close(fig)
    out["summary.json"] = _files.json_text(result.summary() if summary is None else summary)
    return out


def write_fit(result, out_dir) -> dict[str, str]:
    """Write a fit's ``summary.json``, ``fit.png`` (fitted vs measured) and ``residuals.png``
    into ``out_dir`` (created if missing), each file atomically.

    Returns:
        ``{"summary": path, "fit": path, "residuals": path}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, data in fit_files(result).items():
        paths[name.split(".")[0]] = str(_files.write_atomic(out / name, data))
    return paths
