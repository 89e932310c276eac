"""The README's Python quick start runs as written and prints what it says."""

import pathlib
import re

import numpy as np
import pytest

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.slow
def test_quick_start_runs():
    text = README.read_text()
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    namespace = {}
    exec(compile(block, str(README), "exec"), namespace)
    assert abs(float(namespace["step"].tip[-1]) + 0.48) < 0.01
    assert abs(abs(complex(namespace["H"].tip[0])) - 0.5) < 1e-3  # ν = 0.1, not 0
    q = np.abs(np.asarray(namespace["iso"].coupling().g))
    assert np.all(np.delete(q, 1) < 1e-12 * q[1])
    assert np.isfinite(float(namespace["dtip_dtau"]))


def test_readme_test_command_is_what_ci_runs():
    ci = (README.parent / ".ci" / "run").read_text()
    command = 'pip install -e ".[test]" && pytest -n 2'
    # whole lines, so that neither can add an option the other lacks
    assert command in README.read_text().splitlines()
    assert command in ci.splitlines()
    # ... and CI runs the slow tests and the documentation build as the README says.
    for step in ("pytest -m slow", "mkdocs build --strict"):
        assert step in ci and step in README.read_text(), step
