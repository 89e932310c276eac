"""Where a result came from: the installed efn_jax version (from the package metadata)."""

from __future__ import annotations

import functools
import importlib.metadata

__all__ = ["package_version"]


@functools.cache
def package_version() -> str:
    """The installed efn_jax version, from its package metadata (``"unknown"`` when the
    package runs from a source tree that was never installed)."""
    try:
        return importlib.metadata.version("efn_jax")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - uninstalled tree
        return "unknown"
