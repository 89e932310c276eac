"""Design checkpoints and ``efn-jax design --resume`` (issue 12: checkpoints and resume).

References: the bytes and numbers of a completed run (a resume must reproduce them exactly),
the exit-code convention of the CLI (2 and one line naming the file for an input fault, 130
after Ctrl-C), and the file system (no folder is created by a refused resume).
One tiny design (N = 5, M = 10, a degree-4 Chebyshev layout, at most 5 L-BFGS steps) is run
once per module; the SIGINT test runs subprocesses and is marked slow.
"""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from efn_jax._io._files import MANIFEST
from efn_jax.cli import main

SCENE = """\
[model]
tau = 1e-6
zeta = 0.11
[solver]
n_modes = 5
n_pressure_modes = 10
[design]
mode = 2
band = [0.0, 91.0]
degree = 4
steps = 5
verify = false
figures = false
"""


def _design(capsys, *args):
    code = main(["design", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.err.strip().splitlines()


@pytest.fixture(scope="module")
def completed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("resume")
    scene = folder / "tiny.toml"
    scene.write_text(SCENE)
    out = folder / "done"
    assert main(["design", str(scene), "--out", str(out)]) == 0
    return scene, out


def _copy(completed, tmp_path):
    scene, out = completed
    target = tmp_path / "run"
    shutil.copytree(out, target)
    return scene, target


@pytest.mark.slow
def test_resume_of_a_completed_run_returns_it_unchanged(completed, tmp_path, capsys):
    scene, out = _copy(completed, tmp_path)
    before = json.loads((out / "summary.json").read_text())
    checkpoint = (out / "checkpoint.eqx").read_bytes()
    code, err = _design(capsys, scene, "--out", out, "--resume")
    assert code == 0, err
    after = json.loads((out / "summary.json").read_text())
    # The same steps, the same iterate, the same leakage: no extra step was taken.
    assert after["steps"] == before["steps"] and after["status"] == before["status"]
    assert after["final"] == before["final"] and after["layout"] == before["layout"]
    assert (out / "checkpoint.eqx").read_bytes() == checkpoint
    assert json.loads((out / MANIFEST).read_text())["status"] == "complete"


@pytest.mark.parametrize(
    ("name", "damage"),
    [
        ("checkpoint.eqx", lambda b: b[: len(b) // 2]),
        ("checkpoint.eqx", lambda b: b""),
        ("checkpoint.eqx", lambda b: os.urandom(len(b))),
        ("history.json", lambda b: b[: len(b) // 2]),
        ("history.json", lambda b: b""),
    ],
    ids=["truncated", "empty", "random-bytes", "history-truncated", "history-empty"],
)
@pytest.mark.slow
def test_unreadable_checkpoint_exits_2_naming_the_file(completed, tmp_path, capsys, name, damage):
    scene, out = _copy(completed, tmp_path)
    path = out / name
    path.write_bytes(damage(path.read_bytes()))
    summary = (out / "summary.json").read_bytes()
    code, err = _design(capsys, scene, "--out", out, "--resume")
    assert code == 2 and len(err) == 1, err
    assert str(path) in err[0] and "unreadable" in err[0] and "Traceback" not in err[0]
    assert (out / "summary.json").read_bytes() == summary  # the old results are untouched


@pytest.mark.slow
def test_resume_after_changing_the_scene_is_refused(completed, tmp_path, capsys):
    scene, out = _copy(completed, tmp_path)
    changed = tmp_path / "tiny.toml"
    changed.write_text(SCENE.replace("mode = 2", "mode = 3"))
    code, err = _design(capsys, changed, "--out", out, "--resume")
    assert code == 2 and len(err) == 1 and "different scene" in err[0], err
    # more steps is not a different problem: that resume goes on
    code, err = _design(capsys, scene, "--out", out, "--resume", "--set", "design.steps=6")
    assert code == 0, err


@pytest.mark.slow
def test_resume_without_a_checkpoint_creates_nothing(completed, tmp_path, capsys):
    scene, _ = completed
    out = tmp_path / "never" / "made"
    code, err = _design(capsys, scene, "--out", out, "--resume")
    assert code == 2 and len(err) == 1 and "no checkpoint" in err[0], err
    assert not (tmp_path / "never").exists()


@pytest.mark.slow
def test_sigint_stops_at_the_next_step_and_exits_130(tmp_path):
    # Three tries (issue 12 saw one SIGINT in 11 ignored): each must stop within 2 s of the
    # signal, exit 130, keep the checkpoint and mark the folder interrupted.
    scene = tmp_path / "long.toml"
    scene.write_text(
        SCENE.replace("steps = 5", "steps = 1000000\ntol = 0.0\ncheckpoint_every = 100000").replace(
            "degree = 4", "degree = 6\noptimizer = 'adam'"
        )
    )
    for attempt in range(3):
        out = tmp_path / f"out{attempt}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "efn_jax.cli", "design", str(scene), "--out", str(out)],
            stderr=subprocess.PIPE,
            text=True,
            # A run that would not end by itself: the work guard (≈ 7 min estimated for the
            # million steps) would refuse it under the default 5-minute budget.
            env={**os.environ, "EFN_JAX_WORK_BUDGET": "1h"},
        )
        # stderr is drained all along: a pipe nobody reads fills up and blocks the child's
        # progress writes, and then the signal could never be acted on.
        chunks: list[str] = []
        reader = threading.Thread(
            target=lambda: chunks.extend(iter(lambda: proc.stderr.read(1), ""))
        )
        reader.start()
        begun = time.perf_counter()
        while _last_step("".join(chunks)) < 20:  # the loop is running, 20 steps done
            assert proc.poll() is None, f"exited early: {''.join(chunks)}"
            assert time.perf_counter() - begun < 120.0, "no progress line within 120 s"
            time.sleep(0.01)
        time.sleep(0.2 * attempt)
        sent = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        manifest = out / MANIFEST
        # Stopped = the checkpoint saved and the folder marked; the interpreter's exit after
        # that (JAX teardown) is not part of the stop.
        while time.perf_counter() - sent < 30.0:
            if manifest.exists() and '"interrupted"' in manifest.read_text():
                break
            time.sleep(0.02)
        stopped = time.perf_counter() - sent
        proc.wait(timeout=60)
        reader.join(timeout=10)
        seen = "".join(chunks)
        assert proc.returncode == 130, seen
        assert stopped < 2.0, stopped
        assert (out / "checkpoint.eqx").exists() and not (out / "summary.json").exists()
        assert json.loads((out / MANIFEST).read_text())["status"] == "interrupted"
        record = json.loads((out / "history.json").read_text())
        assert record["status"] == "interrupted" and record["step"] >= 20


def _last_step(progress: str) -> int:
    """The step of the last complete progress line ``design [...] k/n objective ...``."""
    steps = re.findall(r"\] (\d+)/\d+ objective", progress)
    return int(steps[-1]) if steps else 0


def test_library_resume_without_checkpoint_raises(tmp_path):
    import efn_jax as ej
    from efn_jax._io._files import CheckpointError

    model = ej.Model(tau=1e-6, zeta=0.11, n_modes=5, n_pressure_modes=10)
    with pytest.raises(CheckpointError, match="not found"):
        ej.optimise(
            ej.Isolate(2, band=(0.0, 91.0), inviscid=True),
            model,
            ej.SmoothChebyshev(4),
            steps=2,
            out_dir=tmp_path,
            resume=True,
            progress=False,
        )
    assert not list(Path(tmp_path).iterdir())
