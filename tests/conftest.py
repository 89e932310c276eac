"""Test configuration: every test runs in float64 with strict rank promotion.

x64 is switched on here, by a session-wide autouse fixture, rather than inside test bodies;
float32 behaviour is tested explicitly with the ``float32`` fixture below.
"""

import jax
import pytest

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")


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
