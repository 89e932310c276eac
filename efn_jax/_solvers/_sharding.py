"""Batched design and parameter sweeps, sharded across JAX devices.

``sweep(fn, batch)`` evaluates ``fn`` on every element of a batch (a pytree whose array leaves
share a leading batch axis: stacked τ, ζ, K, layout coefficients, ...) with ``jax.vmap``, and
shards that axis over a one-dimensional device mesh with ``jax.sharding``: the batch is placed
with ``NamedSharding(mesh, PartitionSpec("batch"))`` and the vmapped function is jit-compiled,
so XLA runs each device's slice where it lives and the result stays sharded the same way. On one
device the same code is a plain ``jit(vmap(fn))``. Across GPUs and hosts nothing changes but the
mesh (docs/scaling.md): after ``jax.distributed.initialize()`` the default mesh spans
``jax.devices()``, every process's devices.

Example:
    >>> import jax.numpy as jnp, efn_jax as ej
    >>> nu = jnp.linspace(0.0, 30.0, 64)
    >>> def tip(p):
    ...     m = ej.Model(tau=p["tau"], zeta=p["zeta"], n_modes=8, n_pressure_modes=32)
    ...     return ej.frf(m, nu, fields="deflection").tip
    >>> out = ej.sweep(tip, {"tau": jnp.logspace(-3, 1, 8), "zeta": jnp.full(8, 0.1)})
    >>> out.shape
    (8, 64)

The public functions (``efn_jax.response``, ``frf``, ``modal_excitation``, ``pressure``) work
inside ``fn``: traced parameters are checked at run time (``equinox.error_if``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, TypeAlias

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

__all__ = ["batch_sharding", "device_mesh", "sweep"]

AXIS = "batch"
#: Any pytree (of arrays and static leaves).
PyTree: TypeAlias = Any


def device_mesh(devices: Iterable[jax.Device] | None = None, axis: str = AXIS) -> Mesh:
    """A one-dimensional mesh over ``devices`` (default: all devices of all processes)."""
    chosen = jax.devices() if devices is None else list(devices)
    return Mesh(np.asarray(chosen), (axis,))


def batch_sharding(mesh: Mesh, axis: str | None = None) -> NamedSharding:
    """Sharding that splits the leading (batch) axis over the mesh axis, replicating the rest."""
    axis = axis or mesh.axis_names[0]
    return NamedSharding(mesh, PartitionSpec(axis))  # type: ignore[no-untyped-call]


def _leaf_name(path: tuple[Any, ...]) -> str:
    return "batch" + jax.tree_util.keystr(path)


def _batch_size(batch: PyTree) -> int:
    """The common leading size B of the batch's array leaves, or a ValueError that names them.

    Refused: a batch with no array leaf (a list of numbers is a pytree of scalars), a 0-d
    array leaf (it has no batch axis), leaves of different leading sizes, and B = 0.
    """
    leaves = [
        (path, leaf)
        for path, leaf in jax.tree_util.tree_flatten_with_path(batch)[0]
        if eqx.is_array(leaf)
    ]
    if not leaves:
        raise ValueError(
            f"sweep: the batch has no array leaves (got {type(batch).__name__} "
            f"{_short(batch)}); give arrays with a leading batch axis, e.g. "
            "{'tau': jnp.logspace(-3, 1, 8)} (a list of numbers is a pytree of scalars: "
            "wrap it in jnp.asarray)"
        )
    scalars = [_leaf_name(path) for path, leaf in leaves if leaf.ndim == 0]
    if scalars:
        raise ValueError(
            f"sweep: {', '.join(scalars)} is a 0-d array, without the leading batch axis every "
            "array leaf needs; give it one (jnp.full(B, value)) or keep a value shared by the "
            "whole batch in fn's closure"
        )
    sizes = {_leaf_name(path): int(leaf.shape[0]) for path, leaf in leaves}
    if len(set(sizes.values())) != 1:
        listed = ", ".join(f"{name} {size}" for name, size in sizes.items())
        raise ValueError(
            f"sweep: every array leaf of the batch needs the same leading size, got {listed}"
        )
    size = next(iter(sizes.values()))
    if size == 0:
        raise ValueError(
            f"sweep: the batch is empty (leading size 0 in {', '.join(sizes)}); give at least "
            "one element (an empty sweep would still trace and compile fn, for no result)"
        )
    return size


def _short(value: object, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def sweep(
    fn: Callable[[PyTree], PyTree], batch: PyTree, mesh: Mesh | None = None, *, pad: bool = True
) -> PyTree:
    """Evaluate ``fn`` on each element of ``batch``, vmapped and sharded over ``mesh``.

    Args:
        fn: function of one batch element (a pytree like ``batch`` without its leading axis),
            returning a pytree of arrays. It is traced once (``eqx.filter_vmap`` +
            ``eqx.filter_jit``): non-array leaves of its closure are static.
        batch: pytree whose array leaves all have the same leading size B ≥ 1. Non-array
            leaves (Python numbers, strings) are static and shared by every element. Refused
            with a :class:`ValueError` that names the leaves: an empty batch (B = 0), leaves
            of different leading sizes, a 0-d array leaf and a batch without array leaves.
        mesh: a :class:`jax.sharding.Mesh`; default :func:`device_mesh` over ``jax.devices()``.
            With one device this is an ordinary ``jit(vmap(fn))``.
        pad: when B is not a multiple of the number of devices, pad the batch by repeating its
            last element and drop the padding from the result (otherwise raise).

    Raises:
        TypeError: ``fn`` is not callable.
        ValueError: the batch is empty or inconsistent (above), or B is not a multiple of
            the device count with ``pad=False``.

    Returns:
        ``fn`` vmapped over the batch: every leaf has leading size B, and (when B is a multiple
        of the device count, or after padding) is sharded over the mesh's first axis.
    """
    if not callable(fn):
        raise TypeError(f"sweep: fn must be callable (one batch element -> result), got {fn!r}")
    mesh = device_mesh() if mesh is None else mesh
    size = _batch_size(batch)
    n_dev = int(np.prod(list(mesh.shape.values())))
    padded = -size % n_dev
    if padded and not pad:
        raise ValueError(f"sweep: batch size {size} is not a multiple of {n_dev} devices")
    if padded:
        batch = jax.tree_util.tree_map(
            lambda x: (
                jnp.concatenate([x, jnp.repeat(x[-1:], padded, axis=0)])
                if eqx.is_array(x) and x.ndim
                else x
            ),
            batch,
        )
    sharding = batch_sharding(mesh)
    arrays, static = eqx.partition(batch, eqx.is_array)
    arrays = jax.device_put(arrays, sharding)
    out = _sharded(fn, static, sharding)(arrays)
    if padded:
        out = jax.tree_util.tree_map(lambda x: x[:size], out)
    return out


def _sharded(
    fn: Callable[[PyTree], PyTree], static: PyTree, sharding: NamedSharding
) -> Callable[[PyTree], PyTree]:
    def one(arrays: PyTree) -> PyTree:
        return fn(eqx.combine(arrays, static))

    @eqx.filter_jit
    def run(arrays: PyTree) -> PyTree:
        out = eqx.filter_vmap(one)(arrays)
        return jax.lax.with_sharding_constraint(out, sharding)  # type: ignore[no-untyped-call]

    return run
