"""Bad inputs, as a hostile user gives them: the shared part of ``tests/test_bad_inputs_*.py``.

The cases are split by layer: ``_scene`` (scene files, tables, keys, values of ``efn-jax run``),
``_cli`` (overrides, output folders, paths, run-time checks mapped to exit 2), ``_core``
(parameters, inlets, layouts, Model), ``_solvers`` (response, frf, pressure, method options,
resource guards, run-time checks under jax.jit), ``_analysis`` (plan, sweep), ``_design`` and
``_fit`` (their scenes and their API arguments). A new case goes to the file of the layer that
refuses it.

Each CLI case (a ``case`` of a file's ``CASES``) runs the CLI in-process
(``efn_jax.cli.main``) in a fresh folder and must give exit code 2, exactly one line on
stderr, no traceback, and the stated text (the table, the key or file, and what is allowed).
Each API case (a row of a file's ``API_CASES``) must raise the stated type, its first line
naming the parameter, its value and the allowed range. The table of CLI cases with their
messages is in tests/README.md ("Bad inputs"); ``python tests/_bad_inputs.py`` prints it, with
the verdict of each case (clean / wrong code / silent) for the efn_jax on ``sys.path``.

The reference is the CLI contract of the project (exit 2 + one line for an input fault,
exit 1 only for internal errors, never a file from a failed run), not a computed value.
Cases that need a computation use tiny sizes (N ≤ 4, M ≤ 8, ≤ 41 time points).
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
#: --set options for tiny, fast computations.
TINY = [
    "--set",
    "solver.n_modes=4",
    "--set",
    "solver.n_pressure_modes=8",
    "--set",
    "output.n_times=11",
    "--set",
    "output.frf=false",
    "--set",
    "output.plots=false",
    "--set",
    "solver.error_estimate=false",
]
MODEL = "[model]\ntau = 0.01\n"
DESIGN = (
    "[model]\ntau = 1e-6\nzeta = 0.11\n[solver]\nn_modes = 5\nn_pressure_modes = 10\n"
    "[design]\nmode = 2\nband = [0.0, 91.0]\ndegree = 4\nsteps = 2\nverify = false\n"
    "figures = false\n"
)
FIT = (
    "[model]\ntau = 0.5\nzeta = 0.2\n[inlet]\nkind = 'step'\n"
    "[fit]\nn_modes = 4\nn_pressure_modes = 8\n"
)
SI_FIT = (
    "[actuator]\npreset = 'gamus2018'\n[fluid]\nname = 'water'\n[inlet]\nkind = 'step'\n"
    "pressure_pa = 1e5\n[solver]\nn_modes = 4\nn_pressure_modes = 8\n"
    "[fit]\nparams = ['zeta', 'gain']\nn_modes = 4\nn_pressure_modes = 8\n"
)


def _mm_data(folder):
    """A step response of the Table I actuator in millimetres, labelled ``# units: si``."""
    import numpy as np

    import efn_jax as ej

    act = ej.Actuator.gamus2018()
    model = ej.Model.from_actuator(act, ej.fluid("water"), n_modes=4, n_pressure_modes=8)
    T = np.linspace(0.0, 40.0, 41)
    D = np.asarray(ej.response(model, ej.Step(1e5 / float(act.E)), T).tip)
    t_s, d_mm = T / float(act.omega), D * float(act.h) * 1e3  # D·h metres, ×1e3 millimetres
    text = "# units: si\nt,d\n" + "".join(f"{t:.10g},{d:.10g}\n" for t, d in zip(t_s, d_mm))
    (folder / "mm.csv").write_text(text)
    return folder / "mm.csv"


def _file(name, content):
    def make(folder):
        path = folder / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
        return path

    return make


def case_registry():
    """A fresh list of CLI cases and the decorator that adds to it.

    Each case: id, a function folder -> argv (list), and the text the one stderr line must
    hold; ``slow`` for the few that must compute a whole scene to fail.
    """
    cases = []

    def case(ident, expected, slow=False):
        def register(make):
            marks = (pytest.mark.slow,) if slow else ()
            cases.append(pytest.param(make, expected, id=ident, marks=marks))
            return make

        return register

    return cases, case


def _scene(folder, text, name="s.toml"):
    (folder / name).write_text(text)
    return str(folder / name)


D_CSV = "# units: nondimensional\nT,D\n0,0\n1,0.5\n2,1\n"


def _table_case(command, text, extra):
    """The argv of a :data:`TABLE_CASES` row.

    In ``extra``, ``+name=content`` writes a file beside the scene and ``@name=content`` also
    passes its path.
    """

    def make(folder):
        argv = [command]
        if text == "/":
            argv.append(str(folder))
        elif text is not None:
            argv.append(_scene(folder, text))
        for item in extra:
            if item[:1] in "@+" and "=" in item:
                name, content = item[1:].split("=", 1)
                (folder / name).write_text(content)
                if item[0] == "+":
                    continue
                item = str(folder / name)
            argv.append(item)
        if "--out" not in argv:
            argv += ["--out", str(folder / "o")]
        return argv

    return make


def register_table(case, rows):
    """Add the rows of a ``TABLE_CASES`` table (id, line, subcommand, scene text, extra argv)."""
    for ident, expected, command, text, extra in rows:
        case(ident, expected)(_table_case(command, text, extra))


def run_case(make, folder):
    """Run one case in ``folder``; returns ``(exit code, stderr lines, files left in o/)``."""
    import contextlib
    import io

    from efn_jax.cli import main

    argv = make(folder)
    err = io.StringIO()
    cwd = os.getcwd()
    os.chdir(folder)  # default output folders land here, not in the repository
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exit_:
                code = exit_.code
    finally:
        os.chdir(cwd)
    out = folder / "o"
    left = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    return code, [line for line in err.getvalue().splitlines() if line.strip()], left


def check_exit_2_one_line(make, expected, folder):
    """The CLI contract: exit 2, one stderr line holding ``expected``, no file written."""
    code, lines, left = run_case(make, folder)
    assert code == 2, (code, lines)
    assert len(lines) == 1, lines
    assert expected in lines[0], lines[0]
    assert "Traceback" not in lines[0] and "np.float64" not in lines[0]
    assert lines[0].count("s.toml:") <= 1, lines[0]  # no double file prefix
    assert left in ([], ["mine.txt"]), left  # no result of a refused run was written


def _no_build(monkeypatch):
    """Make building or running a scene fail loudly: a path check must come first."""
    from efn_jax._app import _execute, _scene

    def refuse(*args, **kwargs):
        raise AssertionError("the scene was built before the paths were checked")

    monkeypatch.setattr(_scene, "build", refuse)
    monkeypatch.setattr(_execute, "execute", refuse)


def _api_model(**kw):
    import efn_jax as ej

    return ej.Model(tau=0.1, zeta=0.1, n_modes=4, n_pressure_modes=8, **kw)


def _api_actuator(**kw):
    import dataclasses

    import efn_jax as ej

    return dataclasses.replace(ej.Actuator.gamus2018(), **kw)


def _api_series(D=None, n=9):
    from efn_jax._fit._data import TimeSeries

    return TimeSeries(np.linspace(0.0, 2.0, n), np.zeros(n) if D is None else D)


def _api_design(**kw):
    import efn_jax as ej

    objective = kw.pop("objective", lambda m: 0.0)
    start = kw.pop("start", "uniform")
    return ej.design(objective, _api_model(), start=start, verify=False, figures=False, **kw)


def _jit(fn, value):
    import jax

    return jax.jit(fn)(value)


class ResourceError(Exception):
    """Placeholder replaced by :class:`efn_jax._core._resources.ResourceError` at test time."""


BIG = {"tau": 0.1, "zeta": 0.1, "n_pressure_modes": 100_000}
NAN, INF = float("nan"), float("inf")
T5 = np.linspace(0.0, 2.0, 5)


def api_params(rows):
    """The rows of an ``API_CASES`` table as pytest parameters (id, call, type, text)."""
    return [pytest.param(c, k, e, id=i) for i, c, k, e in rows]


def check_raises_naming_it(call, kind, expected):
    """``call(ej)`` raises ``kind``; its first line (its whole text for ``Exception``, the
    traced checks) holds ``expected``."""
    import efn_jax as ej
    from efn_jax._core._resources import ResourceError as Real

    kind = Real if kind is ResourceError else kind
    with pytest.raises(kind) as info:
        call(ej)
    first = str(info.value).strip().splitlines()
    text = str(info.value) if kind is Exception else (first[0] if first else "")
    assert expected in text, text[:500]
    assert "np.float64" not in text


def _response_tip(tau, zeta):
    import efn_jax as ej

    model = ej.Model(tau=tau, zeta=zeta, n_modes=4, n_pressure_modes=8)
    return ej.response(model, ej.Step(1.0), T5).tip


def _frf_tip(zeta):
    import efn_jax as ej

    model = ej.Model(tau=0.1, zeta=zeta, n_modes=4, n_pressure_modes=8)
    return ej.frf(model, T5).tip


@functools.cache
def _wrapped(wrapper):
    """One compiled function per wrapper, shared by the cases (a compilation with run-time
    checks is never read from the persistent cache: ~6 s each on the 2-core CI machine)."""
    import equinox as eqx
    import jax

    return {
        "jit": jax.jit(_response_tip),
        "jit-vmap": jax.jit(jax.vmap(_frf_tip)),
        "filter_jit": eqx.filter_jit(_response_tip),
    }[wrapper]


def _run_time_error(wrapper, *values):
    import jax
    import jax.numpy as jnp

    with pytest.raises(RuntimeError) as info:
        jax.block_until_ready(_wrapped(wrapper)(*(jnp.asarray(v) for v in values)))
    return info.value


TAU_LINE = "Model.tau must be finite and in (0.0, inf), got a value <= 0.0 (traced)"


def _all_cases():
    """The CLI cases of every ``tests/test_bad_inputs_*.py``, and the ids of their tables."""
    import importlib

    cases, table_ids = [], set()
    for path in sorted(Path(__file__).parent.glob("test_bad_inputs_*.py")):
        module = importlib.import_module(path.stem)
        cases += getattr(module, "CASES", [])
        table_ids |= {row[0] for row in getattr(module, "TABLE_CASES", [])}
    return cases, table_ids


if __name__ == "__main__":  # pragma: no cover - the table of tests/README.md
    import tempfile

    import jax

    jax.config.update("jax_enable_x64", True)
    counts = {"clean": 0, "wrong code": 0, "silent": 0, "wrong message": 0}
    print("| case | exit | verdict | stderr (first line) |\n| --- | --- | --- | --- |")
    only = set(sys.argv[1:])  # case ids, or "table" for the rows of the TABLE_CASES
    all_cases, table_ids = _all_cases()
    if "table" in only:
        only |= table_ids
    for param in all_cases:
        if only and param.id not in only:
            continue
        make, expected = param.values
        with tempfile.TemporaryDirectory() as tmp:
            try:
                code, lines, _ = run_case(make, Path(tmp))
            except BaseException as error:  # an escaping exception is a wrong code too
                code, lines = "raised", [f"{type(error).__name__}: {error}"]
        if code == 0:
            verdict = "silent"
        elif code != 2:
            verdict = "wrong code"
        elif len(lines) == 1 and expected in lines[0]:
            verdict = "clean"
        else:
            verdict = "wrong message"
        counts[verdict] += 1
        first = (lines[0] if lines else "").replace("|", "\\|")
        first = first.replace(tmp, "…")[:150]
        print(f"| {param.id} | {code} | {verdict} | `{first}` |", flush=True)
    print(f"\n{counts}", file=sys.stderr)
