"""Output files (efn_jax._io._files): atomic writes, run folders, manifests, locks, stale temporaries.

The references are properties of the file system after each operation: which files exist,
their bytes, their permission bits against the process umask, and what the manifest lists.
CLI tests run in-process on tiny models (N = 4, M = 8, 11 time points, no FRF).
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from efn_jax._io import _files
from efn_jax._io._files import MANIFEST, OutputError, RunFolder, check_out, json_text, write_atomic
from efn_jax.cli import main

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


def _names(folder):
    return sorted(p.name for p in Path(folder).iterdir())


def _manifest(folder):
    return json.loads((Path(folder) / MANIFEST).read_text())


# -- single files ----------------------------------------------------------------------------


def test_write_atomic_respects_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "a.txt", "hello")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").read_text() == "hello"
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644  # 0o666 & ~0o022, not 0o600
    assert _names(tmp_path) == ["a.txt"]


def test_write_atomic_failure_leaves_the_old_file(tmp_path, monkeypatch):
    write_atomic(tmp_path / "a.txt", "old")

    def boom(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        write_atomic(tmp_path / "a.txt", "new")
    assert (tmp_path / "a.txt").read_text() == "old" and _names(tmp_path) == ["a.txt"]


def test_json_text_is_strict_json():
    import numpy as np

    text = json_text({"nan": float("nan"), "inf": np.inf, "a": np.arange(2), "s": np.float64(2)})
    assert json.loads(text) == {"nan": None, "inf": None, "a": [0, 1], "s": 2.0}
    assert "NaN" not in text and "Infinity" not in text


# -- run folders -------------------------------------------------------------------------------


def test_run_folder_swaps_in_a_complete_run(tmp_path):
    out = tmp_path / "out"
    with RunFolder(out, command="t") as run:
        run.write("a.csv", "1\n")
        run.write_json("summary.json", {"x": 1})
        assert not out.exists()  # nothing is visible before the run is complete
    assert _names(out) == [MANIFEST, "a.csv", "summary.json"]
    manifest = _manifest(out)
    assert manifest["status"] == "complete" and manifest["files"] == ["a.csv", "summary.json"]
    assert _names(tmp_path) == ["out"]  # no stage, no lock left beside it


def test_failed_run_leaves_the_previous_results(tmp_path):
    out = tmp_path / "out"
    with RunFolder(out, command="t") as run:
        run.write("a.csv", "first\n")
    with pytest.raises(RuntimeError), RunFolder(out, command="t", force=True) as run:
        run.write("a.csv", "second\n")
        raise RuntimeError("the computation failed")
    assert (out / "a.csv").read_text() == "first\n" and _manifest(out)["status"] == "complete"
    assert _names(tmp_path) == ["out"]


def test_force_replaces_only_manifest_files(tmp_path):
    out = tmp_path / "out"
    with RunFolder(out, command="t") as run:
        run.write("a.csv", "1\n")
        run.write("b.png", b"png")
    (out / "mine.csv").write_text("user data")
    (out / "notes.png").write_text("user figure")
    with pytest.raises(OutputError, match="not empty; use --force"):
        RunFolder(out, command="t").__enter__()
    with RunFolder(out, command="t", force=True) as run:
        run.write("a.csv", "2\n")
    # b.png was efn_jax's and is not in the new run: removed; the user's files stay.
    assert _names(out) == [MANIFEST, "a.csv", "mine.csv", "notes.png"]
    assert (out / "mine.csv").read_text() == "user data" and (out / "a.csv").read_text() == "2\n"
    assert _manifest(out)["files"] == ["a.csv"]


def test_force_never_overwrites_a_file_it_did_not_write(tmp_path):
    out = tmp_path / "data"
    out.mkdir()
    (out / "summary.json").write_text("the user's own summary")
    with pytest.raises(OutputError, match="not written by efn-jax"):
        with RunFolder(out, command="t", force=True) as run:
            run.write("summary.json", "{}")
    assert (out / "summary.json").read_text() == "the user's own summary"
    assert _names(out) == ["summary.json"]


def test_inputs_are_never_overwritten(tmp_path):
    out = tmp_path / "out"
    with RunFolder(out, command="t") as run:
        run.write("d.csv", "mine now\n")
    # a later run reads d.csv as its input: it may not replace it, though efn_jax wrote it
    with pytest.raises(OutputError, match="would overwrite the input"):
        with RunFolder(out, command="t", force=True, inputs=[out / "d.csv"]) as run:
            run.write("d.csv", "other\n")
    assert (out / "d.csv").read_text() == "mine now\n"


def test_lock_refuses_a_second_run(tmp_path):
    out = tmp_path / "out"
    with RunFolder(out, command="t") as run:
        run.write("a.csv", "1\n")
        with pytest.raises(OutputError, match="another efn-jax run .*is writing"):
            RunFolder(out, command="t", force=True).__enter__()
    assert (out / "a.csv").exists()


def test_interrupted_run_keeps_live_files_and_says_so(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt), RunFolder(out, command="t") as run:
        run.write_live("checkpoint.eqx", b"state")
        run.write("summary.json", "{}")
        raise KeyboardInterrupt
    assert _names(out) == [MANIFEST, "checkpoint.eqx"]  # no result that looks finished
    assert _manifest(out)["status"] == "interrupted"


def test_stale_temporaries_are_cleaned(tmp_path):
    out = tmp_path / "out"
    with RunFolder(out, command="t") as run:
        run.write("a.csv", "1\n")
    stale_stage = tmp_path / f".out{_files._STAGE_TAG}abc"
    stale_stage.mkdir()
    (stale_stage / "big.csv").write_text("x" * 1000)
    (out / ".a.csv.x1y2.efn_jax-tmp").write_text("partial")
    (out / ".response.csv.k9.tmp").write_text("partial, older efn_jax")
    with RunFolder(out, command="t", force=True) as run:
        run.write("a.csv", "2\n")
    assert _names(tmp_path) == ["out"] and _names(out) == [MANIFEST, "a.csv"]


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda p: (p / "README.md").write_text("x") and p / "README.md" / "sub", "is a file"),
        (lambda p: (p / "f").write_text("x") and p / "f", "not a folder"),
        (lambda p: Path("/proc/x"), "cannot write"),
    ],
    ids=["below-a-file", "a-file", "proc"],
)
def test_check_out_refuses_unusable_paths(tmp_path, make, match):
    with pytest.raises(OutputError, match=match):
        check_out(make(tmp_path))


# -- the CLI ---------------------------------------------------------------------------------


def _samples_scene(folder):
    (folder / "inlet.csv").write_text("T,P\n0,0\n1,0.01\n2,0.01\n")
    scene = folder / "s.toml"
    scene.write_text(
        '[model]\ntau = 0.01\n[inlet]\nkind = "samples"\nfile = "inlet.csv"\n'
        "[output]\nt_end = 2.0\n"
    )
    return scene


@pytest.mark.slow
def test_cli_force_into_the_input_folder_keeps_the_inputs(tmp_path, capsys):
    # The reproduction of issue 12: `--out <folder of the inputs> --force` deleted the data.
    scene = _samples_scene(tmp_path)
    (tmp_path / "notes.png").write_bytes(b"not efn_jax's")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert main(["run", str(scene), "--out", str(tmp_path), "--force", *TINY]) == 0
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert all(after[name] == data for name, data in before.items())
    assert {"response.csv", "summary.json", MANIFEST} <= set(after)
    # and again, replacing only its own files
    assert main(["run", str(scene), "--out", str(tmp_path), "--force", *TINY]) == 0
    assert all(p.read_bytes() == before[p.name] for p in tmp_path.iterdir() if p.name in before)
    capsys.readouterr()


@pytest.mark.slow
def test_cli_failed_run_keeps_previous_results(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    assert main(["run", "--out", str(out), *TINY]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def boom(plan):
        raise RuntimeError("kaboom")

    monkeypatch.setattr("efn_jax._app._execute.execute", boom)
    assert main(["run", "--out", str(out), "--force", *TINY]) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert _names(tmp_path) == ["out"]
    capsys.readouterr()


@pytest.mark.slow
def test_kill_9_leaves_nothing_that_looks_like_results(tmp_path):
    # A run killed during its computation: the next run removes its temporaries.
    out = tmp_path / "out"
    args = [sys.executable, "-m", "efn_jax.cli", "run", "--out", str(out)]
    proc = subprocess.Popen(
        [*args, "--set", "output.n_times=20001", "--set", "solver.n_modes=60"],
        stderr=subprocess.PIPE,
    )
    time.sleep(8.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists() or not [p for p in out.iterdir() if not p.name.startswith(".")]
    done = subprocess.run([*args, "--force", *TINY], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
