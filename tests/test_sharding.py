"""Sharded sweeps (efn_jax._solvers._sharding) on 4 forced host devices, in a subprocess.

``XLA_FLAGS=--xla_force_host_platform_device_count=4`` must be set before jax is imported, so
the check runs in a fresh interpreter. Reference: the same function under a plain ``jax.vmap``
on one device (no sharding) — the sharded result must equal it and live on 4 devices.
"""

import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import jax
    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_numpy_rank_promotion", "raise")
    import jax.numpy as jnp
    import numpy as np
    import efn_jax as ej
    from efn_jax._solvers._frf import _frf
    from efn_jax._solvers._closed import _closed
    from efn_jax._solvers._sharding import device_mesh, sweep

    assert jax.device_count() == 4, jax.devices()
    nu = jnp.linspace(0.0, 40.0, 33)
    X = jnp.ones(1)
    T = jnp.linspace(0.0, 10.0, 9)

    def frf_tip(p):
        model = ej.Model(tau=p["tau"], zeta=p["zeta"], gain=p["gain"],
                         layout=ej.Chebyshev(p["coef"]), n_modes=6, n_pressure_modes=24)
        return _frf(model, nu, X, "modal").tip

    def step_tip(p):
        model = ej.Model(tau=p["tau"], zeta=p["zeta"], gain=p["gain"], n_modes=6,
                         n_pressure_modes=24)
        return _closed(model, ej.Step(1.0), T, X).tip

    B = 8
    batch = {
        "tau": jnp.logspace(-3, 2, B),
        "zeta": jnp.linspace(0.02, 0.5, B),
        "gain": jnp.linspace(0.5, 2.0, B),
        "coef": jnp.stack([jnp.array([1.0, 0.3 * k / B, -0.1]) for k in range(B)]),
    }
    for fn in (frf_tip, step_tip):
        out = sweep(fn, batch, device_mesh())
        ref = jax.jit(jax.vmap(fn))(batch)
        np.testing.assert_allclose(np.asarray(out), np.asarray(ref), rtol=1e-12, atol=1e-14)
        assert len(out.sharding.device_set) == 4, out.sharding
        shards = out.addressable_shards
        assert len(shards) == 4 and all(s.data.shape[0] == B // 4 for s in shards), shards
        assert not out.sharding.is_fully_replicated
    # a batch that does not divide the device count is padded and trimmed
    odd = jax.tree_util.tree_map(lambda x: x[:5], batch)
    out = sweep(frf_tip, odd)
    ref = jax.vmap(frf_tip)(odd)
    np.testing.assert_allclose(np.asarray(out), np.asarray(ref), rtol=1e-12, atol=1e-14)
    print("SHARDED-OK")
    """
)


@pytest.mark.slow
def test_sweep_sharded_over_four_host_devices():
    env = dict(os.environ)
    env["XLA_FLAGS"] = (
        env.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4"
    ).strip()
    env["JAX_PLATFORMS"] = "cpu"
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "SHARDED-OK" in proc.stdout


@pytest.mark.slow
def test_sweep_single_device_matches_vmap():
    import jax
    import jax.numpy as jnp
    import numpy as np

    import efn_jax as ej
    from efn_jax._solvers._frf import _frf
    from efn_jax._solvers._sharding import device_mesh, sweep

    nu = jnp.linspace(0.0, 20.0, 9)

    def tip(p):
        model = ej.Model(tau=p["tau"], zeta=p["zeta"], n_modes=4, n_pressure_modes=8)
        return _frf(model, nu, jnp.ones(1), "modal").tip

    batch = {"tau": jnp.array([1e-3, 1.0, 10.0]), "zeta": jnp.array([0.05, 0.1, 0.2])}
    out = sweep(tip, batch, device_mesh(jax.devices()[:1]))
    np.testing.assert_allclose(np.asarray(out), np.asarray(jax.vmap(tip)(batch)), rtol=1e-13)


# -- degenerate batches: refused with the leaves named (issue 12, session 6) -----------------
def _degenerate_batches():
    import jax.numpy as jnp
    import numpy as np

    return [
        (
            "empty",
            {"tau": jnp.zeros(0)},
            r"the batch is empty \(leading size 0 in batch\['tau'\]\)",
        ),
        (
            "empty-2d",
            {"tau": jnp.zeros((0, 3)), "zeta": jnp.zeros(0)},
            r"leading size 0 in batch\['tau'\], batch\['zeta'\]",
        ),
        (
            "mismatched",
            {"tau": jnp.zeros(3), "zeta": jnp.zeros(2)},
            r"same leading size, got batch\['tau'\] 3, batch\['zeta'\] 2",
        ),
        (
            "scalar-leaf",
            {"tau": jnp.zeros(3), "zeta": jnp.asarray(0.1)},
            r"batch\['zeta'\] is a 0-d array, without the leading batch axis",
        ),
        ("scalar-batch", np.float64(1.0), r"batch is a 0-d array"),
        ("python-numbers", {"tau": 1.0}, r"the batch has no array leaves \(got dict"),
        ("list-of-numbers", {"tau": [1.0, 2.0]}, r"no array leaves .* wrap it in jnp.asarray"),
        ("empty-dict", {}, r"the batch has no array leaves \(got dict \{\}\)"),
    ]


DEGENERATE = [
    "empty",
    "empty-2d",
    "mismatched",
    "scalar-leaf",
    "scalar-batch",
    "python-numbers",
    "list-of-numbers",
    "empty-dict",
]


@pytest.mark.parametrize("case", range(len(DEGENERATE)), ids=DEGENERATE)
def test_sweep_refuses_degenerate_batches_naming_them(case):
    """An empty batch (B = 0), leaves of different leading sizes, a 0-d array leaf and a batch
    without array leaves raise a ValueError that names the leaf and its size (an empty batch
    is refused, not answered with empty results: it is nearly always an upstream mistake, and
    fn would still be traced and compiled). fn is never called."""
    from efn_jax._solvers._sharding import sweep

    name, batch, message = _degenerate_batches()[case]
    calls = []
    with pytest.raises(ValueError, match=message):
        sweep(lambda p: calls.append(p), batch)
    assert name == DEGENERATE[case] and not calls


def test_sweep_accepts_static_leaves_and_numpy_arrays():
    """The positive control of the refusals: numpy leaves are batched, Python numbers and
    strings are static and shared; the result equals a plain loop."""
    import jax.numpy as jnp
    import numpy as np

    from efn_jax._solvers._sharding import sweep

    batch = {"x": np.array([1.0, 2.0, 3.0]), "scale": 2.0, "label": "s"}
    out = sweep(lambda p: p["x"] * p["scale"] + len(p["label"]), batch)
    np.testing.assert_allclose(np.asarray(out), [3.0, 5.0, 7.0])
    assert jnp.shape(out) == (3,)
