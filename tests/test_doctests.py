"""Every docstring example in efn_jax runs and prints what it says (float64, as every test).

The examples are collected from every module of the package (so new modules are included
without editing this file) and run with the standard library's doctest, under the x64 and
rank-promotion settings of conftest.py. ``pytest --doctest-modules efn_jax`` would run them
too, but outside tests/ and therefore without that configuration.
"""

import doctest
import importlib
import io
import pkgutil

import pytest

import efn_jax

MODULES = sorted(
    name
    for _, name, _ in pkgutil.walk_packages(efn_jax.__path__, prefix="efn_jax.")
    if not name.endswith("__main__")
)
#: Modules whose examples compile whole models or solvers (10–40 s each on a 2-core CPU):
#: run with the slow tests (CI runs both), so that the default run stays within 5 minutes.
HEAVY = {
    "efn_jax._solvers._frf",
    "efn_jax._solvers._ode",
    "efn_jax._solvers._pde",
    "efn_jax._solvers._closed",
    "efn_jax._solvers._lti",
    "efn_jax._core._pressure",
    "efn_jax._solvers._response",
    "efn_jax._solvers._sharding",
    "efn_jax._core._timoshenko",
    "efn_jax._analysis._validity",
    "efn_jax._solvers._fd",
    "efn_jax._design._optimise",
    "efn_jax._fit._fit",
    "efn_jax._design._stroke",
    "efn_jax._design._shaping",
    "efn_jax._design._networks",
    "efn_jax._design._fabrication",
    "efn_jax._design._objectives",
    "efn_jax._app._studies",
}


@pytest.mark.parametrize(
    "name",
    [pytest.param(m, marks=(pytest.mark.slow,) if m in HEAVY else ()) for m in MODULES],
)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report = io.StringIO()
    for test in finder.find(module, name):
        runner.run(test, out=report.write)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, report.getvalue()
