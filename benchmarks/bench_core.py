"""The fast core (issue 10): pole–residue evaluation against plain numpy of the same formulas.

    python benchmarks/bench_core.py                 # full sizes; writes benchmarks/out/core.json
    python benchmarks/bench_core.py --quick         # smaller repeats (validation only)
    python benchmarks/bench_core.py --memory-only   # the T = 1e4, 1e5 times, M = 5000 check

Every ratio compares two runs in the same process on the same model. Baselines are the
strongest honest numpy versions of the same truncated model:

* **step** — numpy projects the modal solution to the tip first (residues of the M real
  pressure poles and N complex beam poles at X = 1, computed once and not timed), then
  evaluates ``Σ_z Q_z e^{μ_z T}`` with real exponentials for the real rates
  (``np.exp(np.outer(T, −λ)) @ Q``). efn_jax: ``response(prepared, Step, T)`` on a
  :class:`~efn_jax.PreparedModel` (the public, eager call, input checks included).
* **frf** — numpy evaluates the paper's (30)–(31) from precomputed projections
  (``b = λc/(λ + iν)``, ``q = K(h + b jᵀ)``, ``A = q (2iζν − ν²)/(ω² − ν² + 2iζν)``,
  ``D = A ψ(1) + D_p(1)``); efn_jax: ``frf(prepared, ν)``.
* **bounds** — the multiply–add count ``n·(M + 2N)·P`` at the measured float64 matmul peak.
* **sweep** — FRF of 256 Chebyshev layouts (coupling included): ``jax.vmap`` vs a Python loop
  of the jitted single-layout call.
* **gradient** — ``value_and_grad`` / forward of a mode-2 leakage objective.
* **memory** — peak RSS of a subprocess evaluating a T = 1e4 horizon at 1e5 times with M = 5000.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from _common import ZETA, bench, environment, peak_flops  # noqa: E402

import efn_jax as ej  # noqa: E402

STEP = {"taus": (1e-2, 1.0), "n_T": 2000, "T_end": 20.0, "N": 10, "M": 200}
FRF = {"F": 1000, "N": 20, "M": 200, "nu_max": 100.0}
SWEEP = {"B": 256, "F": 200, "N": 10, "M": 100}
LAYOUT = (1.0, -0.6, 0.3, 0.15, -0.05)
# --legacy: only the v0.1.0 API (no prepare, no fields), to measure the old core the same way.
LEGACY = False


def _numpy_projections(model):
    """Coupling and tip operators of a model as numpy float64 (computed once, not timed)."""
    # Compiled (eager, every operation would dispatch and compile on its own).
    coupling, (psi, i2phi, d, sines) = jax.jit(lambda m: m.coupling_and_outputs(jnp.ones(1)))(model)
    as_np = lambda a: np.asarray(a, np.float64)
    return {
        "omega": as_np(coupling.omega),
        "lam": as_np(coupling.lam),
        "c": as_np(coupling.c),
        "g": as_np(coupling.g),
        "h": as_np(coupling.h),
        "j": as_np(coupling.j),
        "psi": as_np(psi)[0],
        "i2phi": float(as_np(i2phi)[0]),
        "d": as_np(d)[0],
        "K": float(model.gain),
        "zeta": float(model.zeta),
    }


class NumpyStep:
    """Tip step response of the diagonalised modal system, projected to the tip first."""

    def __init__(self, p):
        omega2, lam, c, j, h, K, zeta = (p[k] for k in ("omega", "lam", "c", "j", "h", "K", "zeta"))
        omega2 = omega2**2
        damped = np.sqrt(omega2 - zeta**2)
        pole = -zeta + 1j * damped
        den = lam[None, :] * (lam[None, :] - 2 * zeta) + omega2[:, None]
        v = -omega2[:, None] * K * j / den
        r_in = -v @ (lam * c)
        s_in = -omega2 * K * h + v @ (lam * lam * c)
        beta_x = (s_in - np.conj(pole) * r_in) / (2j * damped)
        beta_b = lam * c
        # Outputs at the tip: D = Σ_n ψ_n (2 Re ξ_n + Σ_m (v + K j)_nm b_m) + D_p.
        C_b = p["psi"] @ (v + K * j) - K * p["d"]
        C_x = p["psi"]
        direct = K * (p["psi"] @ h) - K * (p["i2phi"] - p["d"] @ c)
        # Step from rest: z(T) = β (e^{μT} − 1)/μ → constant −Σ Cβ/μ + Σ (Cβ/μ) e^{μT}.
        self.rates = lam
        self.poles = pole
        self.q_b = -C_b * beta_b / lam  # e^{−λT} coefficient β/μ with μ = −λ
        self.q_x = C_x * beta_x / pole
        self.constant = (
            direct + np.sum(-C_b * beta_b / -lam) + 2 * np.real(np.sum(C_x * beta_x / -pole))
        )

    def __call__(self, T):
        decay = np.exp(-np.outer(T, self.rates)) @ self.q_b
        ring = np.exp(np.outer(T, self.poles)) @ self.q_x
        return self.constant + decay + 2.0 * ring.real


class NumpyFRF:
    """Tip FRF by (30)–(31) from precomputed projections."""

    def __init__(self, p):
        self.p = p

    def __call__(self, nu):
        p = self.p
        lam, c, K, zeta = p["lam"], p["c"], p["K"], p["zeta"]
        iv = 1j * nu[:, None]
        b = (lam * c)[None, :] / (lam[None, :] + iv)
        q = K * (p["h"][None, :] + b @ p["j"].T)
        omega2 = p["omega"] ** 2
        resonance = (2j * zeta * nu[:, None] - nu[:, None] ** 2) / (
            omega2[None, :] - nu[:, None] ** 2 + 2j * zeta * nu[:, None]
        )
        quasi_static = -K * ((p["i2phi"] - p["d"] @ c) + b @ p["d"])
        return (q * resonance) @ p["psi"] + quasi_static


def _np_bench(fn, repeats):
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run_step(repeats, peak):
    rows = []
    T_np = np.linspace(0.0, STEP["T_end"], STEP["n_T"])
    T = jnp.asarray(T_np)
    for tau in STEP["taus"]:
        model = ej.Model(tau=tau, zeta=ZETA, n_modes=STEP["N"], n_pressure_modes=STEP["M"])
        step = ej.Step(1.0)
        if LEGACY:
            stats, tip = bench(lambda: ej.response(model, step, T).tip, repeats=repeats)
            kernel = stats
        else:
            prepared = ej.prepare(model, 1.0, fields="deflection")
            stats, tip = bench(
                lambda: ej.response(prepared, step, T, fields="deflection").tip, repeats=repeats
            )
            # The same evaluation inside the user's jax.jit (T a concrete constant, so still
            # recognised as uniform): the compiled kernel without the eager call's checks.
            jitted = jax.jit(lambda p: ej.response(p, step, T, fields="deflection").tip)
            kernel, _ = bench(lambda: jitted(prepared), repeats=repeats)
        full, _ = bench(lambda: ej.response(model, step, T).tip, repeats=repeats)
        baseline = NumpyStep(_numpy_projections(model))
        numpy_s = _np_bench(lambda: baseline(T_np), repeats)
        # From T[1] on: at T = 0 efn_jax returns the rest state (u = 0), the baseline u = 1.
        error = float(np.max(np.abs(np.asarray(tip) - baseline(T_np))[1:]))
        macs = STEP["n_T"] * (STEP["M"] + 2 * STEP["N"])
        bound_s = 2.0 * macs / peak
        rows.append(
            {
                "tau": tau,
                "efn_jax_s": stats["time_s"],
                "kernel_s": kernel["time_s"],
                "compile_s": stats["compile_s"],
                "efn_jax_unprepared_all_fields_s": full["time_s"],
                "numpy_s": numpy_s,
                "speedup_vs_numpy": numpy_s / stats["time_s"],
                "kernel_speedup_vs_numpy": numpy_s / kernel["time_s"],
                "bound_s": bound_s,
                "over_bound": stats["time_s"] / bound_s,
                "kernel_over_bound": kernel["time_s"] / bound_s,
                "max_abs_difference_vs_numpy": error,
            }
        )
    return rows


def run_frf(repeats, peak):
    rows = []
    nu_np = np.linspace(0.0, FRF["nu_max"], FRF["F"])
    nu = jnp.asarray(nu_np)
    layouts = {"uniform": ej.Uniform(1.0), "chebyshev": ej.Chebyshev(jnp.asarray(LAYOUT))}
    for name, layout in layouts.items():
        model = ej.Model(
            tau=1e-2, zeta=ZETA, layout=layout, n_modes=FRF["N"], n_pressure_modes=FRF["M"]
        )
        if LEGACY:
            stats, tip = bench(lambda: ej.frf(model, nu).tip, repeats=repeats)
            kernel = stats
        else:
            prepared = ej.prepare(model, 1.0, fields="deflection")
            stats, tip = bench(
                lambda: ej.frf(prepared, nu, fields="deflection").tip, repeats=repeats
            )
            jitted = jax.jit(lambda p, nu: ej.frf(p, nu, fields="deflection").tip)
            kernel, _ = bench(lambda: jitted(prepared, nu), repeats=repeats)
        full, _ = bench(lambda: ej.frf(model, nu).tip, repeats=repeats)
        baseline = NumpyFRF(_numpy_projections(model))
        numpy_s = _np_bench(lambda: baseline(nu_np), repeats)
        error = float(np.max(np.abs(np.asarray(tip) - baseline(nu_np))))
        macs = FRF["F"] * (FRF["M"] + 2 * FRF["N"])
        bound_s = 2.0 * macs / peak
        rows.append(
            {
                "layout": name,
                "efn_jax_s": stats["time_s"],
                "kernel_s": kernel["time_s"],
                "compile_s": stats["compile_s"],
                "efn_jax_unprepared_all_fields_s": full["time_s"],
                "numpy_s": numpy_s,
                "speedup_vs_numpy": numpy_s / stats["time_s"],
                "kernel_speedup_vs_numpy": numpy_s / kernel["time_s"],
                "bound_s": bound_s,
                "over_bound": stats["time_s"] / bound_s,
                "kernel_over_bound": kernel["time_s"] / bound_s,
                "max_abs_difference_vs_numpy": error,
            }
        )
    return rows


def _sweep_fn():
    nu = jnp.linspace(0.0, 60.0, SWEEP["F"])

    def tip(coefficients):
        model = ej.Model(
            tau=1e-2,
            zeta=ZETA,
            layout=ej.Chebyshev(coefficients),
            n_modes=SWEEP["N"],
            n_pressure_modes=SWEEP["M"],
        )
        if LEGACY:
            return ej.frf(model, nu).tip
        return ej.frf(model, nu, fields="deflection").tip

    return tip


def run_sweep(repeats):
    tip = _sweep_fn()
    rng = np.random.default_rng(0)
    rows = []
    single = jax.jit(tip)
    batched = jax.jit(jax.vmap(tip))
    for size in (64, SWEEP["B"]):
        coefficients = jnp.asarray(
            np.asarray(LAYOUT)[None, :] + 0.2 * rng.standard_normal((size, len(LAYOUT)))
        )
        loop, looped = bench(
            lambda c=coefficients: [single(row) for row in c], repeats=max(2, repeats // 2)
        )
        vmapped, out = bench(lambda c=coefficients: batched(c), repeats=repeats)
        error = float(jnp.max(jnp.abs(jnp.stack(looped) - out)))
        rows.append(
            {
                "batch": size,
                "loop_per_layout_s": loop["time_s"] / size,
                "vmap_per_layout_s": vmapped["time_s"] / size,
                "vmap_compile_s": vmapped["compile_s"],
                "speedup": loop["time_s"] / vmapped["time_s"],
                "max_abs_difference": error,
            }
        )
    return rows


def run_gradient(repeats):
    nu = jnp.zeros(1)

    def leakage(coefficients):
        model = ej.Model(
            tau=1e-2, zeta=ZETA, layout=ej.Chebyshev(coefficients), n_modes=10, n_pressure_modes=100
        )
        q = jnp.abs(ej.modal_excitation(model, nu)[0]) ** 2
        return (jnp.sum(q) - q[1]) / q[1]

    theta = jnp.asarray(LAYOUT)
    forward = jax.jit(leakage)
    both = jax.jit(jax.value_and_grad(leakage))
    f, _ = bench(lambda: forward(theta), repeats=repeats)
    g, _ = bench(lambda: both(theta), repeats=repeats)
    return {
        "forward_s": f["time_s"],
        "value_and_grad_s": g["time_s"],
        "ratio": g["time_s"] / f["time_s"],
    }


MEMORY_SCRIPT = """
import sys, time, jax
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp, efn_jax as ej
model = ej.Model(tau=1e-2, zeta=0.11, n_modes=10, n_pressure_modes=5000)
T = jnp.linspace(0.0, 1e4, 100_000)
t0 = time.perf_counter()
tip = ej.response(model, ej.Step(1.0), T, fields="deflection").tip.block_until_ready()
# VmHWM is this process's own peak: ru_maxrss would carry over the parent's peak across exec.
peak_kb = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
print(time.perf_counter() - t0, float(tip[-1]), peak_kb)
"""


def run_memory():
    out = subprocess.run(
        [sys.executable, "-c", MEMORY_SCRIPT], capture_output=True, text=True, check=True
    )
    wall, final, rss_kb = out.stdout.split()
    return {"wall_s": float(wall), "final_tip": float(final), "peak_rss_mb": int(rss_kb) / 1024}


def _f(x, digits=3):
    if x is None:
        return "–"
    if abs(x) >= 1e4 or (x != 0 and abs(x) < 1e-2):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def markdown(results, before=None) -> str:
    """The core section of benchmarks/RESULTS.md (``before``: the same table from the old core)."""
    env = results["environment"]
    lines = [
        "## Fast core (issue 10): `python benchmarks/bench_core.py`",
        "",
        f"- mode: **{env['mode']}**; date: {env['date']}; device: {env['device']}; "
        f"CPU count: {env['cpu_count']}; 1-min load at start/end: "
        f"{_f(env['load_avg_1min_at_start'])}/{_f(env['load_avg_1min_at_end'])}",
        f"- jax {env['jax']}, numpy {env['numpy']}, Python {env['python']}; float64; "
        f"matmul peak {results.get('peak_flops', 0) / 1e9:.3g} GF/s",
        "",
    ]
    if "step" in results:
        lines += [
            "| tip step response (2000 times, N=10, M=200) | efn_jax prepared, eager (ms) |"
            " in jax.jit (ms) | numpy (ms) | × numpy (eager / jit) | × bound (eager / jit) |"
            " unprepared, all fields (ms) | compile (s) | max |Δ| vs numpy |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in results["step"]:
            lines.append(
                f"| τ = {r['tau']:g} | {_f(r['efn_jax_s'] * 1e3)} | {_f(r['kernel_s'] * 1e3)} | "
                f"{_f(r['numpy_s'] * 1e3)} | **{_f(r['speedup_vs_numpy'])}** / "
                f"**{_f(r['kernel_speedup_vs_numpy'])}** | {_f(r['over_bound'])} / "
                f"{_f(r['kernel_over_bound'])} | "
                f"{_f(r['efn_jax_unprepared_all_fields_s'] * 1e3)} | {_f(r['compile_s'])} | "
                f"{_f(r['max_abs_difference_vs_numpy'])} |"
            )
        lines += [
            "",
            "| tip FRF (1000 ν, N=20, M=200) | efn_jax prepared, eager (ms) | in jax.jit (ms) |"
            " numpy (30)–(31) (ms) | × numpy (eager / jit) | × bound (eager / jit) |"
            " unprepared, all fields (ms) | compile (s) | max |Δ| vs numpy |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for r in results["frf"]:
            lines.append(
                f"| {r['layout']} | {_f(r['efn_jax_s'] * 1e3)} | {_f(r['kernel_s'] * 1e3)} | "
                f"{_f(r['numpy_s'] * 1e3)} | **{_f(r['speedup_vs_numpy'])}** / "
                f"**{_f(r['kernel_speedup_vs_numpy'])}** | {_f(r['over_bound'])} / "
                f"{_f(r['kernel_over_bound'])} | "
                f"{_f(r['efn_jax_unprepared_all_fields_s'] * 1e3)} | {_f(r['compile_s'])} | "
                f"{_f(r['max_abs_difference_vs_numpy'])} |"
            )
        lines += [
            "",
            "| FRF sweep over Chebyshev layouts (200 ν, N=10, M=100, coupling included) |"
            " loop per layout (ms) | vmap per layout (ms) | × loop | vmap compile (s) | max |Δ| |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for r in results["sweep"]:
            lines.append(
                f"| batch {r['batch']} | {_f(r['loop_per_layout_s'] * 1e3)} | "
                f"{_f(r['vmap_per_layout_s'] * 1e3)} | **{_f(r['speedup'])}** | "
                f"{_f(r['vmap_compile_s'])} | {_f(r['max_abs_difference'])} |"
            )
        g = results["gradient"]
        lines += [
            "",
            f"- design objective (mode-2 leakage of a Chebyshev layout, N=10, M=100): forward "
            f"{_f(g['forward_s'] * 1e3)} ms, value_and_grad {_f(g['value_and_grad_s'] * 1e3)} ms:"
            f" ratio **{_f(g['ratio'])}**",
        ]
    m = results.get("memory", {"peak_rss_mb": None, "wall_s": None})
    lines += [
        f"- memory: T = 1e4 horizon, 1e5 output times, M = 5000, N = 10, closed tip: peak RSS "
        f"**{_f(m['peak_rss_mb'])} MB**, {_f(m['wall_s'])} s (incl. compile)",
        "",
    ]
    if before:
        lines += ["Before (the full-state core of v0.1.0, same script where it applies):", ""]
        lines += [f"- {line}" for line in before]
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--memory-only", action="store_true")
    parser.add_argument("--legacy", action="store_true", help="v0.1.0 API only; no memory run")
    parser.add_argument("--json", type=Path, default=HERE / "out" / "core.json")
    parser.add_argument("--markdown", type=Path, default=HERE / "out" / "core.md")
    args = parser.parse_args(argv)
    global LEGACY
    LEGACY = args.legacy
    jax.config.update("jax_enable_x64", True)
    repeats = 5 if args.quick else 21
    results = {"environment": environment("quick" if args.quick else "full")}
    if not args.memory_only:
        peak, _ = peak_flops(n=1024 if args.quick else 2048)
        results["peak_flops"] = peak
        results["step"] = run_step(repeats, peak)
        results["frf"] = run_frf(repeats, peak)
        results["sweep"] = run_sweep(repeats)
        results["gradient"] = run_gradient(repeats)
    if not args.legacy:
        results["memory"] = run_memory()
    results["environment"]["load_avg_1min_at_end"] = os.getloadavg()[0]
    results["environment"]["self_peak_rss_mb"] = (
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    )
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=2))
    args.markdown.parent.mkdir(parents=True, exist_ok=True)
    args.markdown.write_text(markdown(results))
    print(markdown(results))
    return results


if __name__ == "__main__":
    main()
