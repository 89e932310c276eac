"""Baselines in the same process, on the same scene: solve_ivp, scipy.signal, python-control, numpy.

* Step target: the closed-form tip step response (2000 times, N = 10, M = 200) against
  ``scipy.integrate.solve_ivp`` (Radau, DOP853) on the same modal system ``x' = A x + B u`` and
  against a vectorised numpy closed form (``numpy.linalg.eig`` of A, modal superposition).
* FRF target: the closed-form FRF of a general (Chebyshev) layout (1000 frequencies, N = 20,
  M = 200) against the state-space FRF ``C (iνI − A)⁻¹ B + D`` by ``scipy.signal.freqresp``,
  by ``scipy.linalg.solve`` per frequency, by python-control (if installed) and by numpy
  eigendecomposition; and against its flop-count bound at the measured matmul peak.
"""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.signal
import scipy.sparse
from _common import (
    bench,
    closed_all_fields,
    float32,
    frf_all_fields,
    max_error,
    model,
    peak_flops,
    state_space,
)

import efn_jax as ej

SIZES = {
    "full": {
        "step": {"taus": (1e-2, 100.0), "n_T": 2000, "T_end": 20.0, "N": 10, "M": 200},
        "frf": {"F": 1000, "N": 20, "M": 200},
        "repeats": 5,
        "scipy_repeats": 3,
        "peak_n": 2048,
    },
    "quick": {
        "step": {"taus": (1e-2, 100.0), "n_T": 2000, "T_end": 5.0, "N": 10, "M": 200},
        "frf": {"F": 1000, "N": 20, "M": 200},
        "repeats": 3,
        "scipy_repeats": 1,
        "peak_n": 1024,
    },
    "tiny": {
        # The step scene at bench_accuracy's tiny sizes (N = 3, M = 25, 21 times in [0, 1]):
        # ej.response on it is then the function accuracy compiled (τ is not static).
        "step": {"taus": (100.0,), "n_T": 21, "T_end": 1.0, "N": 3, "M": 25},
        "frf": {"F": 20, "N": 3, "M": 20},
        "repeats": 2,
        "scipy_repeats": 1,
        "peak_n": 256,
    },
}

# Explicit DOP853 is attempted only where its stability limit allows (steps ≈ T·rate/3).
DOP853_MAX_STEPS = 3e5
IVP_TOL = (1e-8, 1e-10)
SCIPY_BUDGET_S = 30.0  # stop repeating a slow baseline once this is spent
LAYOUT = (1.0, -0.6, 0.3, 0.15, -0.05)  # Chebyshev coefficients of the general layout


def _numpy_closed_step(A, B, C, D, T):
    """Step response from rest by eig(A) and modal superposition (vectorised numpy)."""
    w, V = np.linalg.eig(A)
    z = np.linalg.solve(V, B[:, 0])
    weights = (C @ V)[0] * z / w
    E = np.exp(np.outer(T, w)) - 1.0
    # The library's rest convention: the inlet acts for T > 0 (u(0) = 0, so D(X, 0) = 0).
    return np.real(E @ weights) + D[0, 0] * (T > 0)


def _ivp_step(A, B, C, D, T, method):
    b = B[:, 0]
    sol = scipy.integrate.solve_ivp(
        lambda t, x: A @ x + b,
        (0.0, float(T[-1])),
        np.zeros(A.shape[0]),
        method=method,
        t_eval=T,
        rtol=IVP_TOL[0],
        atol=IVP_TOL[1],
        # Sparse Jacobian (only the N×M coupling block is dense): the strongest Radau setup.
        jac=scipy.sparse.csc_matrix(A) if method in ("Radau", "BDF") else None,
    )
    if not sol.success:
        raise RuntimeError(sol.message)
    return (C @ sol.y)[0] + D[0, 0] * (T > 0), sol.nfev


def step_target(size, log):
    cfg = size["step"]
    T_np = np.linspace(0.0, cfg["T_end"], cfg["n_T"])
    T = jnp.asarray(T_np)
    X = jnp.ones(1)
    inlet = ej.Step(1.0)
    out = []
    for tau in cfg["taus"]:
        m = model(tau, cfg["N"], cfg["M"])
        closed, tip = bench(
            lambda m=m: closed_all_fields(m, inlet, T, X).tip, repeats=size["repeats"]
        )
        public, _ = bench(lambda m=m: ej.response(m, inlet, T).tip, repeats=size["repeats"])
        tip = np.asarray(tip)
        A, B, C, D = state_space(m)
        rows = {
            "closed (jit)": {**closed, "error": 0.0},
            "closed (ej.response)": {**public, "error": 0.0},
        }
        numpy_stats, numpy_tip = bench(
            lambda A=A, B=B, C=C, D=D: _numpy_closed_step(A, B, C, D, T_np),
            repeats=size["repeats"],
        )
        rows["numpy eig + superposition"] = {**numpy_stats, "error": max_error(numpy_tip, tip)}
        rate = max(
            float(np.max(-np.diag(A)[2 * cfg["N"] :])),
            float(np.sqrt(-A[2 * cfg["N"] - 1, cfg["N"] - 1])),
        )
        for method in ("Radau", "DOP853"):
            estimate = cfg["T_end"] * rate / 3.0
            if method == "DOP853" and estimate > DOP853_MAX_STEPS:
                rows[f"solve_ivp {method}"] = {
                    "skipped": f"explicit solver needs ≳{estimate:.2g} steps (stiff: λ_M = {rate:.3g})"
                }
                continue
            times = []
            log(f"    solve_ivp {method} (τ={tau:g}) ...")
            while len(times) < size["scipy_repeats"] and sum(times) < SCIPY_BUDGET_S:
                t0 = time.perf_counter()
                ivp_tip, nfev = _ivp_step(A, B, C, D, T_np, method)
                times.append(time.perf_counter() - t0)
            log(f"    solve_ivp {method}: {np.median(times):.3g} s, nfev {nfev}")
            rows[f"solve_ivp {method}"] = {
                "time_s": float(np.median(times)),
                "repeats": len(times),
                "nfev": int(nfev),
                "error": max_error(ivp_tip, tip),
                "rtol": IVP_TOL[0],
                "atol": IVP_TOL[1],
            }
        with float32():
            m32 = model(np.float32(tau), cfg["N"], cfg["M"])
            T32 = jnp.asarray(T_np, jnp.float32)
            X32 = jnp.ones(1, jnp.float32)
            s32, tip32 = bench(
                lambda m32=m32: closed_all_fields(m32, inlet, T32, X32).tip, repeats=size["repeats"]
            )
        rows["closed float32 (jit)"] = {**s32, "error": max_error(tip32, tip)}
        for row in rows.values():
            if "time_s" in row:
                row["ratio_to_closed"] = row["time_s"] / closed["time_s"]
        log(
            f"  step τ={tau:g}: "
            + ", ".join(f"{k} {v.get('time_s', float('nan')):.3g}s" for k, v in rows.items())
        )
        ivp = [
            rows[k]["time_s"]
            for k in ("solve_ivp Radau", "solve_ivp DOP853")
            if "time_s" in rows[k]
        ]
        out.append(
            {
                "tau": tau,
                "n_T": cfg["n_T"],
                "T_end": cfg["T_end"],
                "N": cfg["N"],
                "M": cfg["M"],
                "rows": rows,
                "speedup_vs_fastest_solve_ivp": min(ivp) / closed["time_s"] if ivp else None,
            }
        )
    return out


def frf_flops(F, N, M, P=1):
    """Real flops of the closed-form FRF kernel (per the counting in RESULTS.md)."""
    return {
        "b = λc/(λ+iν)": 7 * F * M,
        "q = K(h + b jᵀ)": 8 * F * N * M + 2 * F * N,
        "resonance": 23 * F * N,
        "Ψ projection": 8 * F * N * P,
        "D_p = −K(.. + b dᵀ)": 8 * F * M * P + 4 * F * P,
    }


@jax.jit
def frf_kernel(lam, c, h, j, omega2, zeta, K, psi, i2phi, d, nu):
    """The frequency-dependent part of ``ej.frf`` (modal pressure, eqs. (30)–(31)), tip outputs."""
    iv = 1j * nu[:, None]
    b = (lam * c)[None, :] / (lam[None, :] + iv)
    q = K * (h[None, :] + b @ j.T)
    quasi_static = -K * ((i2phi - d @ c)[None, :] + b @ d.T)
    resonance = (2j * zeta * nu[:, None] - nu[:, None] ** 2) / (
        omega2[None, :] - nu[:, None] ** 2 + 2j * zeta * nu[:, None]
    )
    return (q * resonance) @ psi.T + quasi_static


@eqx.filter_jit
def _kernel_operators(m, X):
    # One compiled function (op by op, each primitive compiled on its own, per size and dtype);
    # the kernel's arguments only, not part of what is timed.
    coupling = m.coupling()
    psi, i2phi, d, _ = m.output_operators(X)
    return (
        coupling.lam,
        coupling.c,
        coupling.h,
        coupling.j,
        coupling.omega**2,
        m.zeta,
        m.gain,
        psi,
        i2phi,
        d,
    )


def _kernel_args(m, nu, X):
    return (*_kernel_operators(m, X), nu)


def _solve_frf(A, B, C, D, nu):
    eye = np.eye(A.shape[0])
    return np.array([(C @ scipy.linalg.solve(1j * v * eye - A, B))[0, 0] + D[0, 0] for v in nu])


def _eig_frf(A, B, C, D, nu):
    w, V = np.linalg.eig(A)
    z = np.linalg.solve(V, B[:, 0])
    weights = (C @ V)[0] * z
    return (1.0 / (1j * nu[:, None] - w[None, :])) @ weights + D[0, 0]


def frf_target(size, log):
    cfg = size["frf"]
    F, N, M = cfg["F"], cfg["N"], cfg["M"]
    tau = 1e-2
    nu_np = np.linspace(0.0, 1.2 * float(ej.cantilever_eigenvalues(N)[-1]) ** 2, F)
    nu = jnp.asarray(nu_np)
    X = jnp.ones(1)
    m = model(tau, N, M, layout=ej.Chebyshev(jnp.asarray(LAYOUT)))
    full, tip = bench(lambda: frf_all_fields(m, nu, X).tip, repeats=size["repeats"])
    tip = np.asarray(tip)
    args = _kernel_args(m, nu, X)
    kernel, ktip = bench(lambda: frf_kernel(*args)[:, -1], repeats=size["repeats"])
    rows = {
        "closed FRF (jit, incl. coupling)": {**full, "error": 0.0},
        "closed FRF kernel (jit)": {
            **kernel,
            "error": float(np.max(np.abs(np.asarray(ktip) - tip))),
        },
    }
    A, B, C, D = state_space(m)
    scale = float(np.max(np.abs(tip)))

    def add(name, fn, repeats):
        log(f"    {name} ...")
        try:
            times = []
            while len(times) < repeats and sum(times) < SCIPY_BUDGET_S:
                t0 = time.perf_counter()
                value = fn()
                times.append(time.perf_counter() - t0)
            rows[name] = {
                "time_s": float(np.median(times)),
                "repeats": repeats,
                "error": float(np.max(np.abs(np.asarray(value) - tip))),
            }
        except Exception as error:
            rows[name] = {"skipped": f"{type(error).__name__}: {error}"[:200]}

    def signal_frf():
        with np.errstate(all="ignore"):
            return scipy.signal.freqresp(scipy.signal.StateSpace(A, B, C, D), w=nu_np)[1]

    add("scipy.signal.freqresp(StateSpace)", signal_frf, size["scipy_repeats"])
    add(
        "scipy.linalg.solve per frequency",
        lambda: _solve_frf(A, B, C, D, nu_np),
        size["scipy_repeats"],
    )
    try:
        import control

        system = control.ss(A, B, C, D)
        add(
            f"python-control {control.__version__} frequency_response",
            lambda: np.asarray(control.frequency_response(system, nu_np).complex).reshape(-1),
            size["scipy_repeats"],
        )
    except ImportError:
        rows["python-control"] = {"skipped": "not installed"}
    add("numpy eig + superposition", lambda: _eig_frf(A, B, C, D, nu_np), size["repeats"])

    with float32():
        m32 = model(np.float32(tau), N, M, layout=ej.Chebyshev(jnp.asarray(LAYOUT, jnp.float32)))
        nu32 = jnp.asarray(nu_np, jnp.float32)
        X32 = jnp.ones(1, jnp.float32)
        s32, tip32 = bench(lambda: frf_all_fields(m32, nu32, X32).tip, repeats=size["repeats"])
        args32 = _kernel_args(m32, nu32, X32)
        k32, _ = bench(lambda: frf_kernel(*args32)[:, -1], repeats=size["repeats"])
        peak32, _ = peak_flops(size["peak_n"], jnp.float32)
    rows["closed FRF float32 (jit, incl. coupling)"] = {
        **s32,
        "error": float(np.max(np.abs(np.asarray(tip32) - tip))),
    }
    rows["closed FRF kernel float32 (jit)"] = k32
    for row in rows.values():
        if "time_s" in row:
            row["ratio_to_closed"] = row["time_s"] / full["time_s"]
            row["ratio_to_kernel"] = row["time_s"] / kernel["time_s"]
    peak64, peak_stats = peak_flops(size["peak_n"], jnp.float64)
    flops = frf_flops(F, N, M)
    total = sum(flops.values())
    baselines = [
        rows[k]["time_s"]
        for k in rows
        if "time_s" in rows[k] and not k.startswith("closed") and "numpy" not in k
    ]
    result = {
        "tau": tau,
        "F": F,
        "N": N,
        "M": M,
        "layout": f"Chebyshev{LAYOUT}",
        "max_abs_tip": scale,
        "rows": rows,
        "flops": flops,
        "flops_total": total,
        "peak_flops_f64": peak64,
        "peak_flops_f32": peak32,
        "peak_matmul_n": size["peak_n"],
        "bound_s_f64": total / peak64,
        "kernel_over_bound": kernel["time_s"] / (total / peak64),
        "full_over_bound": full["time_s"] / (total / peak64),
        "kernel_over_bound_f32": k32["time_s"] / (total / peak32),
        "speedup_vs_slowest_state_space": max(baselines) / full["time_s"] if baselines else None,
        "speedup_vs_fastest_state_space": min(baselines) / full["time_s"] if baselines else None,
        "throughput_freq_modes_per_s": F * N / full["time_s"],
        "throughput_kernel_freq_modes_per_s": F * N / kernel["time_s"],
    }
    log(
        f"  frf: full {full['time_s']:.3g}s kernel {kernel['time_s']:.3g}s bound "
        f"{total / peak64:.3g}s (peak {peak64 / 1e9:.3g} GF/s); "
        + ", ".join(f"{k} {v.get('time_s', float('nan')):.3g}s" for k, v in rows.items())
    )
    return result


def run(mode="quick", log=print):
    size = SIZES[mode]
    return {"step": step_target(size, log), "frf": frf_target(size, log)}
