"""float32 gradients of ``lti`` against float64 (issue 12: ∂/∂ζ was NaN at N = 500, T = 1e5).

float32 needs ``jax_enable_x64`` off for the whole process, so the float32 side runs in a
subprocess; the reference is the same gradient in float64 in this process. Tolerances: 1e-4
relative (float32 sums of 500 modes), and 1e-6 absolute at T = 1e5 where the response has
settled and the exact derivative is ~0 (float64: 2e-17).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

SCRIPT = r"""
import json, sys
import jax
jax.config.update("jax_enable_x64", sys.argv[1] == "64")
import jax.numpy as jnp
import efn_jax as ej

def tip(z, N, T):
    m = ej.Model(tau=0.1, zeta=z, n_modes=N, n_pressure_modes=8)
    return ej.response(m, ej.Step(1.0), jnp.asarray(T), method="lti").tip[-1]

T20 = [float(t) for t in jnp.linspace(0.0, 20.0, 21)]
out = {
    "N500": float(jax.grad(tip)(jnp.asarray(0.2), 500, T20)),
    "T1e5": float(jax.grad(tip)(jnp.asarray(0.2), 20, [0.0, 5e4, 1e5])),
}
print(json.dumps(out))
"""


def _run(bits):
    env = dict(os.environ, JAX_ENABLE_X64="1" if bits == "64" else "0")
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, bits], capture_output=True, text=True, env=env, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_lti_float32_zeta_gradient_matches_float64_at_N500_and_T1e5():
    f32, f64 = _run("32"), _run("64")
    assert abs(f32["N500"] - f64["N500"]) <= 1e-4 * abs(f64["N500"]), (f32, f64)
    assert abs(f32["T1e5"] - f64["T1e5"]) <= 1e-6, (f32, f64)


# -- closed at M = 5000 (issue 12: "33 % off at M = 5000") -----------------------------------
#: (τ, ζ) at M = 5000 pressure modes. τ = 1e-12 puts λ_M = β_M²/τ at 2.5e20, beyond
#: √(float32 max) = 1.8e19: before session 6 ``1/(λ²u)`` overflowed there and the cotangent
#: ``λ²·0 = inf·0`` made every float32 gradient NaN (forward values were fine).
M5000_CASES = [(1e-2, 0.11), (1e-8, 0.11), (1e-12, 0.11), (1e-8, 0.999), (1e-12, 0.999)]


def _closed_gradients(cases):
    """``(∂tip/∂τ, ∂tip/∂ζ)`` at T = 10 of the step response, N = 5, M = 5000, in the
    current default dtype (one compilation for all cases)."""
    import jax
    import jax.numpy as jnp

    import efn_jax as ej

    T = jnp.array([0.0, 5.0, 10.0])

    def tip(tau, zeta):
        model = ej.Model(tau=tau, zeta=zeta, n_modes=5, n_pressure_modes=5000)
        return ej.response(model, ej.Step(1.0), T, fields="deflection").tip[2]

    grad = jax.jit(jax.grad(tip, argnums=(0, 1)))
    dtype = jnp.result_type(float)
    return [
        tuple(float(g) for g in grad(jnp.asarray(tau, dtype), jnp.asarray(zeta, dtype)))
        for tau, zeta in cases
    ]


@pytest.mark.slow
def test_closed_float32_gradients_at_M5000_match_float64(float32):
    """float32 ∂tip/∂τ and ∂tip/∂ζ of ``closed`` at M = 5000 within 1e-3 relative of float64.

    Measured after the fix (float32 vs float64, relative): ∂/∂τ 1.1e-4 (τ = 1e-2), 4e-5
    (τ = 1e-8, 1e-12, ζ = 0.11 and 0.999); ∂/∂ζ ≤ 1.2e-4. The same errors at M = 20, 200,
    1000 and 5000: no pressure-mode sum loses digits as M grows, and in ``log τ`` the error is
    ≤ 1 ε₃₂·S (S = K/2, the output's scale), float32's own rounding of the output. 1e-3 leaves
    a factor 4–10; the issue's 33 % (M = 5000), 2.7e7 (τ = 1e-8) and NaN fail it by far.
    """
    import jax

    f32 = _closed_gradients(M5000_CASES)
    with jax.enable_x64(True):
        f64 = _closed_gradients(M5000_CASES)
    for case, g32, g64 in zip(M5000_CASES, f32, f64, strict=True):
        for name, a, b in zip(("d/dtau", "d/dzeta"), g32, g64, strict=True):
            assert abs(a - b) <= 1e-3 * abs(b), (case, name, a, b)
