"""The paper's figures (Gamus et al. 2018, Figs. 2, 3, 4 and a stepped-sine Fig. 6).

Each ``paper_figure_*`` builds its models, computes and returns ``(figure, note)``: a
matplotlib Figure (drawn with :mod:`efn_jax._io._plot`) and a JSON-ready dict of the parameters
and checks; :func:`reproduce` (``efn-jax reproduce``) has a
:class:`efn_jax._io._files.RunFolder` write both.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .._core import _modes as _beam_modes
from .._core._inlets import Bump, Sine, SmoothedStep, Step
from .._core._layouts import ModeIsolating
from .._core._model import Model
from .._core._params import Actuator
from .._io._files import RunFolder, check_out
from .._io._plot import (
    figure,
    plot_frf,
    plot_layout,
    plot_snapshots,
    plot_step_responses,
    plot_stepped_sine,
    png_bytes,
)
from .._solvers import _frf as _frfs
from .._solvers import _response as _responses

__all__ = [
    "paper_figure_2",
    "paper_figure_3",
    "paper_figure_4_layout",
    "paper_figure_4a",
    "paper_figure_4b",
    "paper_figure_6",
    "reproduce",
]

# --------------------------------------------------------------------------------------------
# the paper's figures (used by `efn-jax reproduce` and the notebook)
#
# Each returns ``(figure, note)``: the note records the parameters, for a JSON file beside the
# PNG. Grids are keyword arguments so that the notebook can use smaller ones.

#: 1 bar, the paper's inlet amplitude (§IV-A), in Pa.
ONE_BAR = 1.0e5
PAPER_FLUIDS = ("air", "water", "glycerol")


def _paper_model(fluid, tau_source="paper", layout=None, n_modes=20, n_pressure_modes=200):
    act = Actuator.gamus2018()
    name = f"{fluid}_paper"
    model = Model.from_actuator(
        act,
        name,
        tau_source=tau_source,
        layout=layout,
        n_modes=n_modes,
        n_pressure_modes=n_pressure_modes,
    )
    return act, model


def paper_figure_2(t_end_s=6.0, n_times=1200, delta=0.2, n_modes=20, n_pressure_modes=200):
    """Fig. 2: tip step response (1 bar) for air, water, glycerol with the paper's τ.

    Each panel: the step response (paper τ, solid grey), the smoothed inlet
    ``1 − e^{−T/δ}`` (dashed blue) and, for comparison, the step response with τ from Table I
    (dotted orange). Deflection is plotted as ``−d(L, t)`` in mm (the paper's sign convention
    makes ``d`` negative for a positive pressure).
    """
    panels = []
    note = {
        "figure": "Fig. 2",
        "inlet_pa": ONE_BAR,
        "X": 1.0,
        "t_end_s": t_end_s,
        "n_times": n_times,
        "smoothed_delta_T": delta,
        "method": "closed",
        "n_modes": n_modes,
        "n_pressure_modes": n_pressure_modes,
        "fluids": {},
    }
    for name in PAPER_FLUIDS:
        act, model = _paper_model(name, "paper", n_modes=n_modes, n_pressure_modes=n_pressure_modes)
        _, table = _paper_model(name, "table", n_modes=n_modes, n_pressure_modes=n_pressure_modes)
        P = float(act.nondimensional_pressure(ONE_BAR))
        T = np.linspace(0.0, t_end_s * float(act.omega), n_times)
        t = np.asarray(act.to_time(T))

        def tip(m, inlet):
            return -np.asarray(act.to_deflection(_responses.response(m, inlet, T, 1.0).tip)) * 1e3

        curves = {
            "step, paper τ": (tip(model, Step(P)), {"color": "0.45"}),
            f"smoothed step 1 − exp(−T/δ), δ = {delta:g}, paper τ": (
                tip(model, SmoothedStep(P, delta)),
                {"color": "C0", "linestyle": "--"},
            ),
            "step, Table I τ": (tip(table, Step(P)), {"color": "C1", "linestyle": ":"}),
        }
        title = f"{name}\nτ = {float(model.tau):g}; Table I: {float(table.tau):.3g}"
        panels.append((title, t, curves))
        note["fluids"][name] = {
            "tau_paper": float(model.tau),
            "tau_table": float(table.tau),
            "tip_at_t_end_mm": float(curves[next(iter(curves))][0][-1]),
        }
    note["omega_rad_per_s"] = float(act.omega)
    return plot_step_responses(panels), note


def paper_figure_3(nu_min=0.3, nu_max=300.0, n_nu=800, n_modes=20):
    """Fig. 3: |D/P̄| at the tip for the three fluids (paper τ), exact pressure field."""
    nu = np.geomspace(nu_min, nu_max, n_nu)
    curves = {}
    note = {
        "figure": "Fig. 3",
        "X": 1.0,
        "nu": [nu_min, nu_max, n_nu],
        "pressure": "exact",
        "n_modes": n_modes,
        "tau": {},
    }
    styles = {
        "air": {"color": "k"},
        "water": {"color": "C0", "linestyle": "--"},
        "glycerol": {"color": "C3", "linestyle": "-."},
    }
    for name in PAPER_FLUIDS:
        _, model = _paper_model(name, "paper", n_modes=n_modes)
        f = _frfs.frf(model, nu, 1.0, pressure="exact")
        curves[f"{name}, τ = {float(model.tau):g}"] = (np.asarray(f.tip), styles[name])
        note["tau"][name] = float(model.tau)
    fig = plot_frf(nu, curves, title="FRF amplitude at X = 1 (dashed: ν = α_n²)")
    return fig, note


def _fig4_models(n_modes=20, n_pressure_modes=200):
    act = Actuator.gamus2018()
    uniform = Model.from_actuator(
        act, "air_paper", tau_source="paper", n_modes=n_modes, n_pressure_modes=n_pressure_modes
    )
    isolating = Model.from_actuator(
        act,
        "air_paper",
        tau_source="paper",
        layout=ModeIsolating(2),
        n_modes=n_modes,
        n_pressure_modes=n_pressure_modes,
    )
    return act, uniform, isolating


def paper_figure_4a(width=0.1, n_snapshots=8, n_points=61, n_modes=20, n_pressure_modes=200):
    """Fig. 4(a): snapshots D(X, T) after a bump inlet, uniform layout vs Φ = Ψ₂''.

    Air (τ = 1e-4, the inviscid limit of §IV-C), bump of width ``width`` and peak 1 bar, exact
    first-order-hold propagation (``lti``). Each panel spans one period of its dominant mode
    (mode 1 for uniform, mode 2 for Ψ₂''), starting when the bump has passed.
    """
    act, uniform, isolating = _fig4_models(n_modes, n_pressure_modes)
    P = float(act.nondimensional_pressure(ONE_BAR))
    inlet = Bump(P, width)
    X = np.linspace(0.0, 1.0, n_points)
    w = np.asarray(_beam_modes.cantilever_eigenvalues(2), float) ** 2
    fig, axes = figure(1, 2, figsize=(7.2, 3.0))
    note = {
        "figure": "Fig. 4(a)",
        "fluid": "air_paper",
        "tau": float(uniform.tau),
        "inlet": {"kind": "bump", "width_T": width, "peak_pa": ONE_BAR},
        "method": "lti",
        "max_step": width / 40,
        "n_modes": n_modes,
        "n_pressure_modes": n_pressure_modes,
        "snapshots": {},
    }
    for ax, model, omega_n, title in (
        (axes[0, 0], uniform, w[0], r"uniform $\Phi = \bar\Phi$"),
        (axes[0, 1], isolating, w[1], "Φ = Ψ₂''/α₂² (mode 2 isolated)"),
    ):
        period = 2 * np.pi / omega_n
        T = width + np.arange(n_snapshots) * period / n_snapshots
        r = _responses.response(model, inlet, T, X, method="lti", max_step=width / 40)
        plot_snapshots(X, T, np.asarray(r.deflection), ax=ax, title=title)
        note["snapshots"][title] = T.tolist()
    axes[0, 1].set_ylabel("")
    return fig, note


def paper_figure_4b(nu_min=0.3, nu_max=300.0, n_nu=800, n_modes=20):
    """Fig. 4(b): tip FRF, Φ = Ψ₂'' (dashed blue) vs uniform (solid black); air, paper τ."""
    _, uniform, isolating = _fig4_models(n_modes)
    nu = np.geomspace(nu_min, nu_max, n_nu)
    curves = {
        r"uniform $\Phi = \bar\Phi$": (
            np.asarray(_frfs.frf(uniform, nu, 1.0, "exact").tip),
            {"color": "k"},
        ),
        "Φ = Ψ₂''/α₂²": (
            np.asarray(_frfs.frf(isolating, nu, 1.0, "exact").tip),
            {"color": "C0", "linestyle": "--"},
        ),
    }
    fig = plot_frf(nu, curves, title="mode-2 isolation: FRF amplitude at X = 1")
    note = {
        "figure": "Fig. 4(b)",
        "fluid": "air_paper",
        "tau": float(uniform.tau),
        "nu": [nu_min, nu_max, n_nu],
        "pressure": "exact",
        "n_modes": n_modes,
    }
    return fig, note


def paper_figure_4_layout():
    """The Ψ₂'' layout of Fig. 4: Φ(X) and the channel sketch."""
    fig = plot_layout(ModeIsolating(2), title="mode-isolating layout Φ = Ψ₂''/α₂²")
    return fig, {"figure": "Fig. 4 layout", "layout": "ModeIsolating(2)", "scale": "1/α₂²"}


def paper_figure_6(
    f_min_hz=0.25,
    f_max_hz=3.0,
    n_points=12,
    settle_T=60.0,
    n_periods=3,
    n_per_period=200,
    n_modes=20,
    n_pressure_modes=200,
):
    """Stepped sine (Fig. 6 spirit): water (paper τ), tip amplitude in % of the FRF peak.

    At each frequency a sine inlet is switched on at rest; the response is evaluated in closed
    form over ``n_periods`` periods after ``settle_T`` (transients decay as e^{−ζT}) and its
    steady amplitude ``(max − min)/2`` is compared with ``|D/P̄|`` from the FRF.
    """
    act, model = _paper_model("water", "paper", n_modes=n_modes, n_pressure_modes=n_pressure_modes)
    to_nu = 2 * np.pi / float(act.omega)
    f_curve = np.linspace(0.05, f_max_hz * 1.15, 600)
    amp_curve = np.abs(np.asarray(_frfs.frf(model, f_curve * to_nu, 1.0).tip))
    f_pts = np.linspace(f_min_hz, f_max_hz, n_points)
    amp_pts = []
    for f in f_pts:
        nu = f * to_nu
        period = 2 * np.pi / nu
        T = settle_T + np.linspace(0.0, n_periods * period, n_periods * n_per_period)
        tip = np.asarray(_responses.response(model, Sine(1.0, nu), T, 1.0).tip)
        amp_pts.append(0.5 * (tip.max() - tip.min()))
    amp_pts = np.asarray(amp_pts)
    peak = amp_curve.max()
    fig = plot_stepped_sine(
        f_curve,
        100 * amp_curve / peak,
        f_pts,
        100 * amp_pts / peak,
        title="water, τ = 1e-2: stepped sine vs FRF at X = 1",
    )
    frf_at_pts = np.abs(np.asarray(_frfs.frf(model, f_pts * to_nu, 1.0).tip))
    note = {
        "figure": "Fig. 6 (stepped sine, simulated)",
        "fluid": "water_paper",
        "tau": float(model.tau),
        "frequencies_hz": f_pts.tolist(),
        "settle_T": settle_T,
        "n_periods": n_periods,
        "method": "closed",
        "steady_amplitude": amp_pts.tolist(),
        "frf_amplitude": frf_at_pts.tolist(),
        "max_relative_difference": float(np.max(np.abs(amp_pts - frf_at_pts) / frf_at_pts)),
        "f_peak_hz": float(f_curve[np.argmax(amp_curve)]),
        "f1_hz": float(act.natural_frequency_hz(1)),
    }
    return fig, note


#: The figures of ``efn-jax reproduce``: file stem → the function that makes it.
FIGURES: dict[str, Callable] = {
    "fig2_step_response": paper_figure_2,
    "fig3_frf": paper_figure_3,
    "fig4a_snapshots": paper_figure_4a,
    "fig4b_frf": paper_figure_4b,
    "fig4_layout": paper_figure_4_layout,
    "fig6_stepped_sine": paper_figure_6,
}


def reproduce(out_dir, force: bool = False, progress: Callable | None = None) -> dict:
    """Make every figure of :data:`FIGURES` and write ``NAME.png`` and ``NAME.json`` (its note,
    with ``wall_s``) into ``out_dir`` through one :class:`efn_jax._io._files.RunFolder`.

    Args:
        out_dir: the output folder (checked before anything is computed).
        force: reuse a non-empty folder (only efn_jax's files in it are replaced).
        progress: called as ``progress(name, seconds)`` after each figure.

    Returns:
        ``{"out": folder, "figures": [names], "wall_s": seconds}``.
    """
    out = check_out(Path(out_dir), force=force)
    t0 = time.perf_counter()
    with RunFolder(out, command="reproduce", force=force) as run:
        for name, maker in FIGURES.items():
            t = time.perf_counter()
            fig, note = maker()
            run.write(f"{name}.png", png_bytes(fig))
            note["wall_s"] = time.perf_counter() - t
            run.write_json(f"{name}.json", note)
            if progress is not None:
                progress(name, note["wall_s"])
    return {"out": out, "figures": list(FIGURES), "wall_s": time.perf_counter() - t0}
