"""Bad command lines: every one is exit 2 and one line naming the fault.

``--set`` overrides, output folders and paths (checked before the scene is built), and the
mapping of run-time checks to exit 2 with one line.

Shared helpers, the case runner and the contract the cases check (exit 2, one line, no
traceback, no file written) are in ``tests/_bad_inputs.py``; ``python
tests/_bad_inputs.py`` prints the table of tests/README.md for every file.
"""

from __future__ import annotations

import pytest
from _bad_inputs import (
    MODEL,
    ROOT,
    TAU_LINE,
    TINY,
    _no_build,
    _run_time_error,
    _scene,
    case_registry,
    check_exit_2_one_line,
    register_table,
    run_case,
)

CASES, case = case_registry()


# -- overrides -----------------------------------------------------------------------------


@case("set-without-equals", "expected KEY=VALUE")
def _(f):
    return ["run", "--set", "fluid.name"]


@case("set-into-a-value", "'name' is not a table")
def _(f):
    return ["run", "--set", "fluid.name.x=1"]


# -- output folders --------------------------------------------------------------------------


@case("out-below-a-file", "is a file, not a folder")
def _(f):
    (f / "README.md").write_text("x")
    return ["run", "--out", str(f / "README.md" / "sub"), *TINY]


@case("out-in-proc", "cannot write in /proc")
def _(f):
    return ["run", "--out", "/proc/x", *TINY]


@case("out-is-a-file", "exists and is not a folder")
def _(f):
    (f / "o").write_text("x")
    return ["run", "--out", str(f / "o"), *TINY]


@case("out-not-empty", "use --force")
def _(f):
    (f / "o").mkdir()
    (f / "o" / "mine.txt").write_text("x")
    return ["run", "--out", str(f / "o"), *TINY]


# -- every table and key (issue 12, second round): wrong types, ranges, typos, conflicts -----
# Each row: id, the text the one line must hold, the subcommand, the scene text (None: the
# default scene) and extra argv. All are refused while the scene is read or checked, before
# anything is compiled; a refused ``run`` never reaches its (tiny) computation.
TABLE_CASES = [
    # --set
    (
        "set-unknown-table",
        "[modle]: unknown table (did you mean [model]?)",
        "run",
        None,
        ["--set", "modle.tau=1"],
    ),
    ("set-empty-key", "--set '=1': bad key ''", "run", None, ["--set", "=1"]),
    (
        "set-bad-value",
        "[output] X: expected a number, got the string '[1,'",
        "run",
        None,
        ["--set", "output.X=[1,"],
    ),
    (
        "set-key-typo",
        "[solver] n_mode: unknown key (did you mean 'n_modes'?)",
        "run",
        None,
        ["--set", "solver.n_mode=4"],
    ),
    (
        "set-n-times-word",
        "[output] n_times: expected an integer, got the string 'abc'",
        "run",
        None,
        ["--set", "output.n_times=abc"],
    ),
    # paths
    ("out-empty-string", "--out '': empty folder name", "run", None, ["--out", ""]),
    ("scene-is-dev-null-dir", "is a folder", "run", "/", []),
]
register_table(case, TABLE_CASES)


@pytest.mark.parametrize(("make", "expected"), CASES)
def test_bad_input_exits_2_with_one_line(make, expected, tmp_path):
    check_exit_2_one_line(make, expected, tmp_path)


def test_bad_out_is_refused_before_the_scene_is_built(tmp_path, monkeypatch):
    """``run --out FILE/sub`` is exit 2 without building (it took 44–53 s before issue 12)."""
    _no_build(monkeypatch)
    (tmp_path / "README.md").write_text("x")
    make = lambda f: ["run", _scene(f, MODEL), "--out", str(f / "README.md" / "sub")]
    code, lines, _ = run_case(make, tmp_path)
    assert code == 2 and len(lines) == 1 and "is a file, not a folder" in lines[0], lines


@pytest.mark.parametrize("command", ["run", "design"])
def test_cli_maps_a_jit_check_to_exit_2_with_its_line(command, tmp_path, monkeypatch, capsys):
    """A run-time check that fires in a command (here: the JaxRuntimeError of a real
    ``jax.jit`` call with τ = −1, raised where the command would compute) is exit 2 and the
    one line, not exit 1 "internal error" with jaxlib's traceback text."""
    import efn_jax._app._runs as app
    from efn_jax import cli

    error = _run_time_error("jit", -1.0, 0.1)

    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(app, "run_scene" if command == "run" else "run_design_scene", fail)
    scene = ROOT / "efn_jax" / "scenes" / "default.toml"
    argv = [command, str(scene), "--out", str(tmp_path / "out")]
    code = cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert err == [f"efn-jax: {TAU_LINE}"]
    # an unrelated runtime error stays an internal error (exit 1)
    monkeypatch.setattr(
        app,
        "run_scene" if command == "run" else "run_design_scene",
        lambda *a, **k: (_ for _ in ()).throw(RuntimeError("INTERNAL: boom")),
    )
    assert cli.main(argv) == 1
    assert "internal error" in capsys.readouterr().err
