"""Cost of one gradient over one objective evaluation for the design objectives (target ≤ 5).

Run: ``python benchmarks/bench_design.py``. Each case is jit-compiled once (compile time
reported separately), warmed up, then timed over repeats with ``block_until_ready``; the ratio
is median(value_and_grad) / median(value). Records device, jax version and dtype.
"""

import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import efn_jax as ej  # noqa: E402

BAND = (0.0, 91.0)


def case(name, objective, base, parametrisation, theta, budget="fixed", weight=0.0):
    objective.check(base)

    def f(t):
        model = ej.constrained_model(base, parametrisation, t, budget)
        return objective(model) + parametrisation.penalty(t, weight)

    value = jax.jit(f)
    grad = jax.jit(jax.value_and_grad(f))
    t0 = time.perf_counter()
    jax.block_until_ready(value(theta))
    c_value = time.perf_counter() - t0
    t0 = time.perf_counter()
    jax.block_until_ready(grad(theta))
    c_grad = time.perf_counter() - t0

    def timed(fn, repeats=20):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(fn(theta))
            times.append(time.perf_counter() - t0)
        return float(np.median(times))

    tv, tg = timed(value), timed(grad)
    print(
        f"{name:38s} value {tv * 1e3:8.3f} ms  value+grad {tg * 1e3:8.3f} ms  "
        f"ratio {tg / tv:5.2f}  (compile {c_value:.1f} s / {c_grad:.1f} s)"
    )
    return tg / tv


def main():
    print(f"jax {jax.__version__}, device {jax.devices()[0]}, dtype {jnp.result_type(float)}")
    cheb = ej.SmoothChebyshev(11)
    theta = cheb.init("mode:2") + 0.01
    inviscid = ej.Model(tau=1e-6, zeta=0.11, n_modes=10, n_pressure_modes=20)
    viscous = ej.Model(tau=0.1, zeta=0.11, n_modes=10, n_pressure_modes=40)
    water = ej.Model(tau=1e-2, zeta=0.11, n_modes=10, n_pressure_modes=40)
    counts = ej.ChannelCounts(25, 3)
    ratios = [
        case(
            "isolate inviscid (chebyshev 11)",
            ej.Isolate(2, band=BAND, inviscid=True),
            inviscid,
            cheb,
            theta,
        ),
        case(
            "eliminate inviscid (chebyshev 11)", ej.Eliminate(1, band=BAND), inviscid, cheb, theta
        ),
        case(
            "isolate viscous tau=0.1 (chebyshev 11)", ej.Isolate(2, band=BAND), viscous, cheb, theta
        ),
        case(
            "isolate water segments 25x3 + rounding",
            ej.Isolate(2, band=BAND),
            water,
            counts,
            counts.init("mode:2"),
            weight=1.0,
        ),
    ]
    print(f"worst gradient/objective cost ratio: {max(ratios):.2f} (target <= 5)")


if __name__ == "__main__":
    main()
