"""Throughput: batched designs under vmap, gradient/forward ratio, scaling exponents.

* Batched designs: the tip FRF of a Chebyshev layout (F frequencies, N = 20, M = 200) for B
  stacked coefficient vectors, ``eqx.filter_jit(eqx.filter_vmap(...))``, designs per second,
  against a Python loop of the single jitted design (same process).
* Gradient/forward: a design objective — the leakage of mode 2,
  ``Σ_{n≠2} |q_n|² / |q_2|²`` summed over a few frequencies, from
  ``efn_jax.modal_excitation`` — its ``jax.value_and_grad`` cost over its forward cost.
* Scaling: cost of the closed tip step response against N, M and the number of times; of the
  FRF against the number of frequencies, N and M; of the batched FRF against B; the exponent
  is the least-squares slope of log cost against log size.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from _common import bench, closed_all_fields, fit_exponent, frf_all_fields, model

import efn_jax as ej

SIZES = {
    "full": {
        "batch": [1, 4, 16, 64, 256],
        "batch_F": 200,
        "NM": (20, 200),
        "loop_B": 32,
        "scale_N": [5, 10, 20, 40, 80],
        "scale_M": [100, 200, 400, 800, 1600],
        "scale_T": [500, 1000, 2000, 4000, 8000],
        "scale_F": [250, 500, 1000, 2000, 4000],
        "repeats": 5,
    },
    "quick": {
        "batch": [1, 8, 64],
        "batch_F": 200,
        "NM": (20, 200),
        "loop_B": 8,
        "scale_N": [5, 10, 20, 40],
        "scale_M": [100, 200, 400, 800],
        "scale_T": [500, 1000, 2000, 4000],
        "scale_F": [250, 1000, 4000],
        "repeats": 3,
    },
    "tiny": {
        "batch": [1, 4],
        "batch_F": 10,
        "NM": (3, 20),
        "loop_B": 2,
        "scale_N": [3, 5],
        "scale_M": [20, 40],
        "scale_T": [20, 40],
        "scale_F": [10, 20],
        "sweeps": ("closed: N", "frf: frequencies"),
        "repeats": 2,
    },
}

COEFFICIENTS = (1.0, -0.6, 0.3, 0.15, -0.05)
TAU = 1e-2


def _base(N, M):
    return model(TAU, N, M, layout=ej.Chebyshev(jnp.asarray(COEFFICIENTS)))


def _with(base, coefficients):
    return eqx.tree_at(lambda mdl: mdl.layout.coefficients, base, coefficients)


def batched(size, log):
    N, M = size["NM"]
    base = _base(N, M)
    nu = jnp.linspace(0.0, 1.2 * float(ej.cantilever_eigenvalues(N)[-1]) ** 2, size["batch_F"])
    X = jnp.ones(1)

    def tip(coefficients):
        return ej.frf(_with(base, coefficients), nu, X).tip

    batched_tip = eqx.filter_jit(eqx.filter_vmap(tip))
    single_tip = eqx.filter_jit(tip)
    key = jax.random.PRNGKey(0)
    rows = []
    for B in size["batch"]:
        coefficients = jnp.asarray(COEFFICIENTS) + 0.1 * jax.random.normal(
            key, (B, len(COEFFICIENTS))
        )
        stats, _ = bench(lambda c=coefficients: batched_tip(c), repeats=size["repeats"])
        rows.append({"B": B, **stats, "designs_per_s": B / stats["time_s"]})
        log(f"  vmap B={B}: {stats['time_s']:.3g}s → {B / stats['time_s']:.3g} designs/s")
    B = size["loop_B"]
    coefficients = jnp.asarray(COEFFICIENTS) + 0.1 * jax.random.normal(key, (B, len(COEFFICIENTS)))
    loop, _ = bench(
        lambda: [single_tip(coefficients[i]) for i in range(B)], repeats=size["repeats"]
    )
    vm, _ = bench(lambda: batched_tip(coefficients), repeats=size["repeats"])
    return {
        "F": size["batch_F"],
        "N": N,
        "M": M,
        "rows": rows,
        "exponent_B": fit_exponent([r["B"] for r in rows], [r["time_s"] for r in rows]),
        "loop": {
            "B": B,
            "loop_s": loop["time_s"],
            "vmap_s": vm["time_s"],
            "speedup": loop["time_s"] / vm["time_s"],
        },
    }


def gradient(size, log):
    N, M = size["NM"]
    base = _base(N, M)
    nu = jnp.linspace(0.0, 30.0, 16)

    def leakage(coefficients):
        q = ej.modal_excitation(_with(base, coefficients), nu)
        power = jnp.abs(q) ** 2
        target = power[:, 1]
        return jnp.sum((jnp.sum(power, axis=1) - target) / target)

    forward = eqx.filter_jit(leakage)
    value_and_grad = eqx.filter_jit(jax.value_and_grad(leakage))
    grad_only = eqx.filter_jit(jax.grad(leakage))
    c = jnp.asarray(COEFFICIENTS)
    f, value = bench(lambda: forward(c), repeats=size["repeats"])
    vg, (v2, g) = bench(lambda: value_and_grad(c), repeats=size["repeats"])
    go, _ = bench(lambda: grad_only(c), repeats=size["repeats"])
    result = {
        "objective": "leakage of mode 2: Σ_ν Σ_{n≠2} |q_n|²/|q_2|², 16 frequencies",
        "N": N,
        "M": M,
        "n_params": len(COEFFICIENTS),
        "forward": f,
        "value_and_grad": vg,
        "grad": go,
        "ratio_value_and_grad": vg["time_s"] / f["time_s"],
        "ratio_grad": go["time_s"] / f["time_s"],
        "finite": bool(np.all(np.isfinite(np.asarray(g)))),
        "value_match": float(abs(float(value) - float(v2))),
    }
    log(
        f"  grad/forward {result['ratio_value_and_grad']:.3g} (value_and_grad), {result['ratio_grad']:.3g} (grad)"
    )
    return result


def scaling(size, log):
    inlet = ej.Step(1.0)
    X = jnp.ones(1)
    repeats = size["repeats"]
    out = {}

    def sweep(name, sizes, make):
        if "sweeps" in size and not any(name.startswith(k) for k in size["sweeps"]):
            return
        times = []
        for s in sizes:
            fn = make(s)
            stats, _ = bench(fn, repeats=repeats)
            times.append(stats["time_s"])
        out[name] = {"sizes": list(sizes), "time_s": times, "exponent": fit_exponent(sizes, times)}
        log(f"  scaling {name}: exponent {out[name]['exponent']:.2f} over {list(sizes)}")

    T2000 = jnp.linspace(0.0, 20.0, 2000)

    def closed_fn(N, M, T):
        mdl = model(TAU, N, M)
        return lambda: closed_all_fields(mdl, inlet, T, X).tip

    sweep("closed: N (M=200, 2000 times)", size["scale_N"], lambda n: closed_fn(n, 200, T2000))
    sweep("closed: M (N=10, 2000 times)", size["scale_M"], lambda m: closed_fn(10, m, T2000))
    sweep(
        "closed: times (N=10, M=200)",
        size["scale_T"],
        lambda t: closed_fn(10, 200, jnp.linspace(0.0, 20.0, t)),
    )

    def frf_fn(N, M, F):
        mdl = _base(N, M)
        nu = jnp.linspace(0.0, 1000.0, F)
        return lambda: frf_all_fields(mdl, nu, X).tip

    sweep("frf: frequencies (N=20, M=200)", size["scale_F"], lambda f: frf_fn(20, 200, f))
    sweep("frf: N (M=200, 1000 freq.)", size["scale_N"], lambda n: frf_fn(n, 200, 1000))
    sweep("frf: M (N=20, 1000 freq.)", size["scale_M"], lambda m: frf_fn(20, m, 1000))
    return out


def run(mode="quick", log=print):
    size = SIZES[mode]
    return {
        "batched": batched(size, log),
        "gradient": gradient(size, log),
        "scaling": scaling(size, log),
    }
