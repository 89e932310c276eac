"""The tables and figures of an ``efn-jax run``: what a run's results are written as.

:func:`write_run_files` says, for each output a scene computed, which files hold it: a CSV
table in the scene's nondimensional units (``response.csv``, ``pressure.csv``, ``frf.csv``,
``snapshots.csv``), the same in SI units for a physical scene (``response_si.csv``,
``frf_si.csv``) and, with ``[output] plots``, a figure (``*.png``, drawn and encoded by
:mod:`efn_jax._io._plot`). The run's :class:`efn_jax._io._files.RunFolder` writes them
(:meth:`~efn_jax._io._files.RunFolder.write_csv`, :meth:`~efn_jax._io._files.RunFolder.write`):
this module decides what is written, :mod:`efn_jax._io` how.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ELASTICA_PLOT_THRESHOLD", "write_run_files"]

#: ``efn-jax run`` plots the exact static shape when the linear tip is off it by more than this.
ELASTICA_PLOT_THRESHOLD = 0.01


def _label(x: float) -> str:
    return f"{float(x):g}"


class _Files:
    """The run folder, the scene's figure settings and the names written so far."""

    def __init__(self, run, plan):
        self.run = run
        self.plan = plan
        self.dpi = plan.tables["output"]["dpi"]
        self.plots = plan.tables["output"]["plots"]
        self.columns = [_label(x) for x in plan.X]
        self.written: list[str] = []

    def csv(self, name: str, header, columns) -> None:
        self.run.write_csv(name, header, columns)
        self.written.append(name)

    def png(self, name: str, fig) -> None:
        from .._io._plot import png_bytes

        self.run.write(name, png_bytes(fig, self.dpi))
        self.written.append(name)


def write_run_files(run, plan, results, linearity) -> list[str]:
    """Stage the CSV tables and figures of a run in ``run``; returns the file names.

    Args:
        run: the :class:`efn_jax._io._files.RunFolder` of the run.
        plan: the :class:`efn_jax._app._scene.Scene` that was run.
        results: what :func:`efn_jax._app._execute.execute` computed.
        linearity: the run's linearity report (for ``elastica.png``), or ``None``.
    """
    files = _Files(run, plan)
    if "response" in results:
        _response(files, results["response"])
    if "pressure" in results:
        _pressure(files, results["pressure"])
    if "frf" in results:
        _frf(files, results["frf"])
    if "snapshots" in results:
        _snapshots(files, results["snapshots"], results["snapshot_X"])
    if files.plots:
        from .._io import _plot

        fig = _plot.plot_layout(plan.model.layout, title=f"{plan.name}: channel layout")
        files.png("layout.png", fig)
    _elastica(files, linearity)
    return files.written


def _response(files: _Files, D) -> None:
    """``response.csv`` (T, D), ``response_si.csv`` (t in s, d in mm) and ``response.png``."""
    plan, cols = files.plan, files.columns
    files.csv(
        "response.csv",
        ["T"] + [f"D(X={c})" for c in cols],
        [plan.T] + [D[:, k] for k in range(len(cols))],
    )
    act = plan.actuator
    if act is not None:
        t_s = np.asarray(act.to_time(plan.T))
        d_mm = np.asarray(act.to_deflection(D)) * 1e3
        files.csv(
            "response_si.csv",
            ["t_s"] + [f"d_mm(X={c})" for c in cols],
            [t_s] + [d_mm[:, k] for k in range(len(cols))],
        )
    if not files.plots:
        return
    from .._io import _plot

    title = f"{plan.name}: deflection"
    if act is not None:
        curves = {f"X = {c}": d_mm[:, k] for k, c in enumerate(cols)}
        fig = _plot.plot_time_response(
            t_s, curves, xlabel="$t$ [s]", ylabel="$d$ [mm]", title=title
        )
    else:
        curves = {f"X = {c}": D[:, k] for k, c in enumerate(cols)}
        fig = _plot.plot_time_response(plan.T, curves, title=title)
    files.png("response.png", fig)


def _pressure(files: _Files, P) -> None:
    """``pressure.csv`` (T, P at the output points) and ``pressure.png``."""
    plan, cols = files.plan, files.columns
    files.csv(
        "pressure.csv",
        ["T"] + [f"P(X={c})" for c in cols],
        [plan.T] + [P[:, k] for k in range(len(cols))],
    )
    if files.plots:
        from .._io import _plot

        files.png("pressure.png", _plot.plot_pressure(plan.T, plan.X, P))


def _frf(files: _Files, F) -> None:
    """``frf.csv`` (ν, |D|, arg D), ``frf_si.csv`` (f in Hz, mm per bar) and ``frf.png``."""
    plan, cols = files.plan, files.columns
    header, columns = ["nu"], [plan.nu]
    for k, c in enumerate(cols):
        header += [f"|D|(X={c})", f"arg D(X={c})"]
        columns += [np.abs(F[:, k]), np.angle(F[:, k])]
    files.csv("frf.csv", header, columns)
    act = plan.actuator
    if act is not None:
        f_hz = plan.nu * float(act.omega) / (2 * np.pi)
        mm_per_bar = float(act.h) * 1e3 * 1e5 / float(act.E)
        header, columns = ["f_hz"], [f_hz]
        for k, c in enumerate(cols):
            header += [f"|d|/p_mm_per_bar(X={c})", f"arg d(X={c})"]
            columns += [np.abs(F[:, k]) * mm_per_bar, np.angle(F[:, k])]
        files.csv("frf_si.csv", header, columns)
    if files.plots:
        from .._io import _plot

        fig = _plot.plot_frf(
            plan.nu,
            {f"X = {c}": F[:, k] for k, c in enumerate(cols)},
            title=f"{plan.name}: frequency response",
            phase=True,
            resonances=np.asarray(plan.model.basis.frequencies(), float)[:8],
        )
        files.png("frf.png", fig)


def _snapshots(files: _Files, S, Xs) -> None:
    """``snapshots.csv`` (X, D at each snapshot time) and ``snapshots.png``."""
    plan = files.plan
    files.csv(
        "snapshots.csv",
        ["X"] + [f"D(T={_label(t)})" for t in plan.snapshot_times],
        [Xs] + [S[k] for k in range(S.shape[0])],
    )
    if files.plots:
        from .._io import _plot

        fig = _plot.plot_snapshots(
            Xs, plan.snapshot_times, S, title=f"{plan.name}: snapshots D(X, T)"
        )
        files.png("snapshots.png", fig)


def _elastica(files: _Files, linearity) -> None:
    """``elastica.png`` (exact vs linear static shape at the inlet's peak pressure) when the
    linear static tip differs from the exact one by more than 1 % and plots are on."""
    if (
        linearity is None
        or not files.plots
        or not linearity.elastica_tip_error > ELASTICA_PLOT_THRESHOLD
    ):
        return
    from .._analysis._validity import elastica, inlet_peak
    from .._io import _plot

    plan = files.plan
    shape = elastica(
        plan.model,
        inlet_peak(plan.inlet),
        thickness_ratio=float(plan.actuator.h / plan.actuator.L),
    )
    fig = _plot.plot_elastica(shape, title=f"{plan.name}: static shape at the peak pressure")
    files.png("elastica.png", fig)
