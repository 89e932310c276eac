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
