"""Test configuration: every test runs in float64 with strict rank promotion.

x64 is switched on here, by a session-wide autouse fixture, rather than inside test bodies;
float32 behaviour is tested explicitly with the ``float32`` fixture below.

Compilation, not computation, is what the suite spends its time on, so every run shares a
persistent JAX compilation cache: ``.pytest_cache/d/jax-compilation-cache`` under the rootdir
(or ``$JAX_COMPILATION_CACHE_DIR`` when that is set). ``pytest -m slow`` after ``pytest``, a
second run, the xdist workers, the CLI subprocess test and the notebook kernels all read the
executables the first one compiled. The cache key is a hash of the program, the compile options
and the jax/jaxlib versions, so a change in efn_jax compiles afresh; it never serves a stale
executable. ``rm -rf .pytest_cache`` clears it.
"""

import os

#: XLA's CPU compiler flag the suite runs under (before jax is imported, so that it is in force
#: when the CPU backend starts; inherited by xdist workers, subprocesses and notebook kernels).
#: XLA's default MLIR fusion emitters spend more time compiling than the elemental IR emitters
#: this selects: on the suite's many small programs, a third to two fifths less compile time
#: (``tests/README.md``, "Compile settings"), with the same numbers to the tolerances asserted.
#: ``EFN_TEST_XLA_DEFAULTS=1`` runs the suite with XLA's own defaults instead, as does an
#: ``XLA_FLAGS`` that already names the flag.
TEST_XLA_FLAG = "--xla_cpu_use_fusion_emitters=false"


def _set_test_xla_flags() -> None:
    flags = os.environ.get("XLA_FLAGS", "")
    if os.environ.get("EFN_TEST_XLA_DEFAULTS") == "1" or "xla_cpu_use_fusion_emitters" in flags:
        return
    os.environ["XLA_FLAGS"] = f"{flags} {TEST_XLA_FLAG}".strip()


_set_test_xla_flags()

import jax  # noqa: E402  (after the flags above)
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

#: Bound on the cache's size on disk; least recently used entries are evicted beyond it.
CACHE_MAX_BYTES = 2 * 1024**3


def pytest_configure(config):
    path = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    if not path:
        cache = getattr(config, "cache", None)  # None with -p no:cacheprovider
        if cache is not None:
            path = str(cache.mkdir("jax-compilation-cache"))
    if not path:
        return
    # Cache every compilation: most of the suite's are small and many, and reading one back
    # costs less than compiling it again.
    settings = {
        "JAX_COMPILATION_CACHE_DIR": path,
        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
        "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0",
        "JAX_COMPILATION_CACHE_MAX_SIZE": str(CACHE_MAX_BYTES),
    }
    os.environ.update(settings)  # inherited by subprocesses and notebook kernels
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    jax.config.update("jax_compilation_cache_max_size", CACHE_MAX_BYTES)


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_functions():
    """Drop the in-memory compiled functions after each test module.

    They are what the run's memory grows with (each module compiles its own sizes, scenes and
    solvers); a function another module needs again is read back from the persistent cache.
    """
    yield
    jax.clear_caches()


@pytest.fixture(autouse=True, scope="session")
def _float64_session():
    """Guarantee float64 and strict rank promotion for the whole session."""
    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_numpy_rank_promotion", "raise")
    yield


@pytest.fixture
def float32():
    """Run one test with x64 disabled (float32 defaults), restoring float64 afterwards."""
    jax.config.update("jax_enable_x64", False)
    try:
        yield
    finally:
        jax.config.update("jax_enable_x64", True)
