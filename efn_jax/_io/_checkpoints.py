"""Design checkpoints and the design loop's progress line (what a run writes while it runs).

A design checkpoint is two files written in place (:meth:`efn_jax._io._files.RunFolder.write_live`,
so that they survive a kill): ``<prefix>checkpoint.eqx``, the serialised ``(θ, optimizer state,
step)`` (:func:`equinox.tree_serialise_leaves`), and ``<prefix>history.json``,
``{"step", "history", "status", "scene_hash"}``. :func:`load_checkpoint` refuses (one line, a
:class:`~efn_jax._io._files.CheckpointError`) a missing, truncated or corrupt file, a checkpoint
of another scene (``scene_hash``) and one whose two files disagree (a kill while saving).

A front's checkpoint is one JSON file of the finished points (:func:`load_front_checkpoint`).

The optimisation loop writes none of this itself: the design layer hands it callbacks that
call these functions.
"""

from __future__ import annotations

import io
import json
import math
import sys
import time

import equinox as eqx
import jax.numpy as jnp

from . import _files

__all__ = ["ProgressLine", "load_checkpoint", "load_front_checkpoint", "save_checkpoint"]

_REDO = "delete it, or start again without --resume (with --force)"


def save_checkpoint(out_dir, theta, state, step, history, status, fingerprint=None, prefix=""):
    """Write ``<prefix>checkpoint.eqx`` and ``<prefix>history.json`` into ``out_dir`` (in place).

    Args:
        out_dir: a folder or a :class:`~efn_jax._io._files.RunFolder`.
        theta, state, step: the iterate, the optimizer state and the steps done.
        history: the objective per step; status: the run's status.
        fingerprint: the scene hash a resume must match (``None``: not checked).
        prefix: prepended to both names (several designs in one folder).
    """
    target = _files.store(out_dir)
    buffer = io.BytesIO()
    eqx.tree_serialise_leaves(buffer, (theta, state, jnp.asarray(step)))
    target.write_live(f"{prefix}checkpoint.eqx", buffer.getvalue())
    record = {"step": step, "history": history, "status": status, "scene_hash": fingerprint}
    target.write_live(f"{prefix}history.json", _files.json_text(record))


def load_checkpoint(out_dir, theta, state, fingerprint=None, prefix=""):
    """``(theta, state, step, history, status)`` from a checkpoint folder.

    ``theta`` and ``state`` give the structure to read into (a fresh iterate and state).

    Raises:
        CheckpointError: a missing or unreadable file (one line naming it), or a checkpoint
            written for another scene (``fingerprint`` differs from the stored one).
    """
    folder = _files.store(out_dir).folder
    checkpoint = folder / f"{prefix}checkpoint.eqx"
    record_file = folder / f"{prefix}history.json"
    for path in (checkpoint, record_file):
        if not path.is_file():
            raise _files.CheckpointError(f"{path}: not found, cannot resume; {_REDO}")
    try:
        record = json.loads(record_file.read_text("utf-8"))
        history = [float(v) for v in record["history"]]
        recorded_step = int(record["step"])
        status = str(record.get("status", "running"))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise _files.CheckpointError(
            f"{record_file}: unreadable (truncated, empty or not written by efn-jax); {_REDO}"
        ) from None
    stored = record.get("scene_hash")
    if fingerprint is not None and stored is not None and stored != fingerprint:
        raise _files.CheckpointError(
            f"{checkpoint}: written for a different scene (scene hash {str(stored)[:12]}, "
            f"now {fingerprint[:12]}); a changed [design] or model cannot continue this run: "
            "start again without --resume (with --force), or restore the scene"
        )
    like = (theta, state, jnp.asarray(0))
    try:
        theta, state, step = eqx.tree_deserialise_leaves(checkpoint, like)
    except Exception:
        raise _files.CheckpointError(
            f"{checkpoint}: unreadable (truncated, empty, corrupt or from another design); {_REDO}"
        ) from None
    if int(step) != recorded_step or len(history) != recorded_step:
        raise _files.CheckpointError(
            f"{checkpoint}: step {int(step)} disagrees with {record_file.name} (step "
            f"{recorded_step}, {len(history)} values): the run was killed while saving; {_REDO}"
        )
    return theta, state, int(step), history, status


def load_front_checkpoint(path, fingerprint) -> dict:
    """The finished points ``{label: [record, ...]}`` of a front's checkpoint file.

    Raises:
        CheckpointError: missing, unreadable, or written for another scene.
    """
    if not path.is_file():
        raise _files.CheckpointError(f"{path}: not found, cannot resume; {_REDO}")
    try:
        record = json.loads(path.read_text("utf-8"))
        fronts = record["fronts"]
        if not isinstance(fronts, dict):
            raise TypeError
        for points in fronts.values():
            for p in points:
                [float(p[k]) for k in ("floor", "stroke", "leakage", "multiplier")]
                [float(v) for v in p["params"]]
    except (OSError, ValueError, KeyError, TypeError):
        raise _files.CheckpointError(
            f"{path}: unreadable (truncated, empty or not written by efn-jax); {_REDO}"
        ) from None
    stored = record.get("scene_hash")
    if stored is not None and stored != fingerprint:
        raise _files.CheckpointError(
            f"{path}: written for a different scene (scene hash {str(stored)[:12]}, now "
            f"{fingerprint[:12]}); a changed [design], [front] or model cannot continue this "
            "run: start again without --resume (with --force), or restore the scene"
        )
    return fronts


class ProgressLine:
    """The design loop's one-line progress on stderr, redrawn at most every ``interval`` s.

    Steps of a small design take microseconds: a line per step would write megabytes per
    minute to the terminal (or fill a pipe that nobody reads, which blocks the run, Ctrl-C
    included).
    """

    def __init__(self, steps, start, enabled, interval=0.1):
        self.steps, self.start, self.enabled, self.interval = steps, start, enabled, interval
        self._shown_at = -math.inf

    def update(self, step, value, end=False):
        if not self.enabled:
            return
        now = time.perf_counter()
        if not end and step != 1 and now - self._shown_at < self.interval:
            return
        self._shown_at = now
        width = 24
        done = int(width * step / max(self.steps, 1))
        rate = step / max(now - self.start, 1e-9)
        sys.stderr.write(
            f"\r  design [{'#' * done}{'.' * (width - done)}] {step}/{self.steps} "
            f"objective {value: .6e}  {rate:.1f} it/s"
        )
        if end:
            sys.stderr.write("\n")
        sys.stderr.flush()
