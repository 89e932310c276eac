"""Every file efn_jax writes: atomic writes, run folders, manifests, locks and checkpoints.

Two guarantees, for every command and every library writer:

* **A reader never sees a half-written file.** :func:`write_atomic` writes a temporary file in
  the target's folder, fsyncs it and renames it over the target (``os.replace`` is atomic on
  POSIX). The file gets the usual permissions, ``0o666 & ~umask`` (``mkstemp`` alone would
  leave it ``0o600``, unreadable by anyone else on a shared machine).
* **Nothing a user wrote is ever lost.** A run writes into a fresh temporary folder beside the
  target (:class:`RunFolder`) and moves its files into place only when it is complete; a failed
  or interrupted run leaves the previous results as they were. The target's manifest
  (:data:`MANIFEST`) lists what efn_jax wrote there; ``--force`` replaces or removes only
  those files, never an input or a file efn_jax did not write. A lock beside the target refuses
  a second concurrent run into the same folder. Temporaries left by a killed run (kill -9) are
  removed by the next run into that folder.

Files that must survive a kill, the design checkpoints, are written in place
(:meth:`RunFolder.write_live`) and recorded in the manifest at once; the manifest's ``status``
is ``"running"`` while a run is under way, ``"interrupted"`` after Ctrl-C (or a kill, as seen by
the next run) and ``"complete"`` after a run that finished.

Example:
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> with RunFolder(out, command="example") as run:
    ...     _ = run.write("hello.txt", "hello\\n")
    >>> sorted(p.name for p in out.iterdir())
    ['.efn_jax_manifest.json', 'hello.txt']
"""

from __future__ import annotations

import contextlib
import csv
import datetime
import errno
import fcntl
import io
import json
import math
import os
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Any

from ._provenance import package_version

__all__ = [
    "MANIFEST",
    "CheckpointError",
    "OutputError",
    "RunFolder",
    "check_out",
    "csv_text",
    "json_text",
    "read_manifest",
    "store",
    "write_atomic",
]

#: The file in an output folder that lists what efn_jax wrote there.
MANIFEST = ".efn_jax_manifest.json"
_TMP_SUFFIX = ".efn_jax-tmp"  # temporary files of write_atomic
_STAGE_TAG = ".efn_jax-stage-"  # temporary run folders beside the target
_LOCK_SUFFIX = ".efn_jax-lock"


class OutputError(ValueError):
    """An output folder that cannot be used as asked (exit code 2 in the CLI).

    The message is one line naming the folder and saying what to do.
    """


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed: missing, unreadable, or from another scene."""


# --------------------------------------------------------------------------------------------
# single files


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
    # Durability of the rename itself; not every file system lets a folder be opened.
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_atomic(path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` atomically with permissions ``0o666 & ~umask``.

    A temporary file in the same folder is written, flushed to disk (fsync) and renamed over
    ``path``; on any error (or Ctrl-C) the temporary file is removed and ``path`` is unchanged.

    Args:
        path: the target file; its folder must exist.
        data: bytes, or text (written as UTF-8).

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Example:
        >>> import tempfile, pathlib
        >>> p = write_atomic(pathlib.Path(tempfile.mkdtemp()) / "a.txt", "hi")
        >>> p.read_text()
        'hi'
    """
    path = Path(path)
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=_TMP_SUFFIX)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)
    return path


def _plain(value):
    """JSON-ready value: numpy and JAX scalars/arrays to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if hasattr(value, "tolist"):  # numpy / JAX arrays and scalars
        return _plain(value.tolist())
    if isinstance(value, complex):
        return [_plain(value.real), _plain(value.imag)]
    try:
        return _plain(float(value))
    except (TypeError, ValueError):
        return str(value)


def json_text(data: Any) -> str:
    """Strict JSON text of ``data`` (indent 2, UTF-8, trailing newline).

    numpy/JAX values become Python numbers and lists; NaN and ±inf become ``null`` (they are
    not JSON), so the result always parses with any JSON reader.

    Example:
        >>> json_text({"x": float("nan"), "y": 1.5})
        '{\\n  "x": null,\\n  "y": 1.5\\n}\\n'
    """
    return json.dumps(_plain(data), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def csv_text(header, columns) -> str:
    """CSV text of equal-length ``columns`` under ``header``; numbers with 12 significant digits.

    Example:
        >>> print(csv_text(["T", "D"], [[0.0, 0.5], [1.0, 1 / 3]]), end="")
        T,D
        0,1
        0.5,0.333333333333
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in zip(*columns):
        writer.writerow([f"{float(v):.12g}" for v in row])
    return buffer.getvalue()


# --------------------------------------------------------------------------------------------
# output folders


def read_manifest(out) -> dict | None:
    """The manifest of an output folder, or ``None`` when there is none (or it is unreadable)."""
    try:
        data = json.loads((Path(out) / MANIFEST).read_text("utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("files"), list):
        return None
    data["files"] = [f for f in data["files"] if isinstance(f, str) and "/" not in f]
    return data


def _nearest_existing(path: Path) -> Path:
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def check_out(out, *, force: bool = False, resume: bool = False, flag: str = "--out") -> Path:
    """Check an output folder before any work is done; creates nothing.

    Args:
        out: the folder a run will write.
        force: a non-empty folder may be reused (only efn_jax's files in it are replaced).
        resume: the folder holds a run to continue (it must exist).
        flag: the option named in messages.

    Returns:
        ``out`` as an absolute :class:`~pathlib.Path`.

    Raises:
        OutputError: ``out`` is a file, sits below a file, cannot be created or written, or is
            not empty (without ``force``/``resume``).
    """
    given = Path(out)
    path = Path(os.path.abspath(given))
    if path.exists() and not path.is_dir():
        raise OutputError(f"{flag} {given}: exists and is not a folder")
    anchor = _nearest_existing(path if path.exists() else path.parent)
    if not anchor.is_dir():
        raise OutputError(f"{flag} {given}: {anchor} is a file, not a folder")
    _probe(anchor, flag, given)
    if path.is_dir():
        _probe(path, flag, given)
        _probe(path.parent, flag, given)
        entries = [p for p in path.iterdir() if not _is_temporary(p.name)]
        if entries and not (force or resume):
            raise OutputError(
                f"{flag} {given}: folder exists and is not empty; use --force to replace the "
                "files efn-jax wrote there, or choose another folder"
            )
    return path


def _probe(folder: Path, flag, given) -> None:
    # os.access says yes to root everywhere (also in /proc): try the real operation instead.
    try:
        os.rmdir(tempfile.mkdtemp(dir=folder, prefix=".efn_jax-probe-"))
    except OSError as err:
        reason = err.strerror or type(err).__name__
        raise OutputError(f"{flag} {given}: cannot write in {folder} ({reason})") from None


def _is_temporary(name: str) -> bool:
    return name.endswith(_TMP_SUFFIX) or (name.startswith(".") and name.endswith(".tmp"))


class RunFolder:
    """A transaction that writes one run's files into an output folder (module docstring).

    Use it as a context manager. Files given to :meth:`write` go into a temporary folder beside
    the target and are moved into place when the block ends without an error; files given to
    :meth:`write_live` (checkpoints) go straight into the target. On an error nothing of the
    run's results reaches the target; on Ctrl-C (``KeyboardInterrupt``) the live files stay and
    the manifest says ``"interrupted"``.

    Args:
        out: the target folder (created when the run commits or writes a live file).
        command: recorded in the manifest (e.g. ``"run"``, ``"design"``).
        force: reuse a non-empty folder, replacing only the files its manifest lists.
        resume: continue the run in the folder (its manifest files may be replaced).
        inputs: files this run reads; they are never overwritten or removed.

    Raises:
        OutputError: the folder is busy (another run holds its lock), is not usable (see
            :func:`check_out`), or a result would overwrite a file efn_jax did not write.
    """

    def __init__(self, out, *, command: str, force=False, resume=False, inputs=()):
        self.given = Path(out)
        self.out = Path(os.path.abspath(out))
        self.folder = self.out
        self.command = command
        self.force = force
        self.resume = resume
        self.inputs = {Path(os.path.abspath(p)).resolve() for p in inputs if p is not None}
        self.stage: Path | None = None
        self.staged: list[str] = []
        self.live: set[str] = set()
        self.previous: set[str] = set()
        self._lock_fd: int | None = None
        self._lock_path = self.out.parent / f".{self.out.name}{_LOCK_SUFFIX}"
        self.committed = False

    # -- lock ---------------------------------------------------------------------------------

    def _acquire(self):
        self.out.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self._lock_path, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as err:
                os.close(fd)
                if err.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                holder = ""
                with contextlib.suppress(OSError, ValueError):
                    holder = f" (pid {int(self._lock_path.read_text().split()[0])})"
                raise OutputError(
                    f"--out {self.given}: another efn-jax run{holder} is writing this folder; "
                    "wait for it to finish or choose another --out"
                ) from None
            # The lock file may have been unlinked by the holder we waited for; lock the file
            # that is at the path now.
            try:
                same = os.fstat(fd).st_ino == os.stat(self._lock_path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                self._lock_fd = fd
                return
            os.close(fd)

    def _release(self):
        if self._lock_fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self._lock_path)
        os.close(self._lock_fd)
        self._lock_fd = None

    # -- life cycle ---------------------------------------------------------------------------

    def __enter__(self) -> RunFolder:
        check_out(self.out, force=self.force, resume=self.resume)
        self._acquire()
        try:
            self._clean_stale()
            manifest = read_manifest(self.out) if self.out.is_dir() else None
            if manifest is not None:
                self.previous = set(manifest["files"]) - {MANIFEST}
                if manifest.get("status") in ("running", "updating"):
                    # We hold the lock, so that run is dead (killed without a chance to say
                    # so): record it before anything else.
                    self._write_manifest(manifest["files"], "interrupted", manifest)
            self.stage = Path(
                tempfile.mkdtemp(dir=self.out.parent, prefix=f".{self.out.name}{_STAGE_TAG}")
            )
            os.chmod(self.stage, 0o777 & ~_umask())
        except BaseException:
            self._release()
            raise
        return self

    def __exit__(self, kind, error, tb):
        try:
            if kind is None:
                self.commit()
            elif self.live:
                status = "interrupted" if issubclass(kind, KeyboardInterrupt) else "failed"
                self._write_manifest(sorted(self.previous | self.live), status)
        finally:
            if self.stage is not None:
                shutil.rmtree(self.stage, ignore_errors=True)
                self.stage = None
            self._release()
        return False

    def _clean_stale(self):
        """Remove the temporaries of earlier runs into this folder (we hold its lock)."""
        for p in self.out.parent.glob(f".{self.out.name}{_STAGE_TAG}*"):
            shutil.rmtree(p, ignore_errors=True)
        if self.out.is_dir():
            for p in self.out.iterdir():
                if p.is_file() and _is_temporary(p.name):
                    with contextlib.suppress(OSError):
                        p.unlink()

    # -- writing ------------------------------------------------------------------------------

    def _check_name(self, name: str):
        if not name or "/" in name or name.startswith(".") or name == MANIFEST:
            raise ValueError(f"output file name must be a plain file name, got {name!r}")

    def write(self, name: str, data: bytes | str) -> Path:
        """Stage a result file (moved into the target when the run completes)."""
        self._check_name(name)
        assert self.stage is not None, "RunFolder.write outside its with-block"
        write_atomic(self.stage / name, data)
        if name not in self.staged:
            self.staged.append(name)
        return self.out / name

    def write_json(self, name: str, data) -> Path:
        """Stage strict JSON (:func:`json_text`)."""
        return self.write(name, json_text(data))

    def write_csv(self, name: str, header, columns) -> Path:
        """Stage a CSV table (:func:`csv_text`): ``columns`` of equal length under ``header``."""
        return self.write(name, csv_text(header, columns))

    def write_live(self, name: str, data: bytes | str) -> Path:
        """Write a file straight into the target (a checkpoint that must survive a kill)."""
        self._check_name(name)
        self._guard(name)
        self.out.mkdir(parents=True, exist_ok=True)
        if name not in self.live:
            self.live.add(name)
            self._write_manifest(sorted(self.previous | self.live), "running")
        return write_atomic(self.out / name, data)

    def _guard(self, name: str):
        target = self.out / name
        if target.resolve() in self.inputs:
            raise OutputError(
                f"--out {self.given}: the result {name} would overwrite the input {target}; "
                "choose another --out"
            )
        if target.exists() and name not in self.previous | self.live:
            raise OutputError(
                f"--out {self.given}: {name} exists and was not written by efn-jax (it is not "
                f"in {MANIFEST}); efn-jax never overwrites it: move it or choose another --out"
            )
        if target.is_dir():
            raise OutputError(f"--out {self.given}: {name} is a folder; choose another --out")

    def _write_manifest(self, files, status: str, base: dict | None = None):
        manifest = dict(base or {})
        manifest.update(
            tool="efn_jax",
            efn_jax_version=package_version(),
            command=self.command,
            status=status,
            pid=os.getpid(),
            updated=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            files=sorted(set(files)),
        )
        self.out.mkdir(parents=True, exist_ok=True)
        write_atomic(self.out / MANIFEST, json_text(manifest))

    def commit(self):
        """Move the staged files into the target and record them (called by ``__exit__``)."""
        if self.committed:
            return
        assert self.stage is not None
        new = set(self.staged)
        for name in sorted(new):
            self._guard(name)
        files = sorted(new | self.live)
        empty = not self.out.exists() or not any(self.out.iterdir())
        if empty and not self.live and Path.cwd() != self.out:
            # One rename puts the complete run in place (not onto the working folder, which
            # would leave this process in a deleted folder).
            manifest = {
                "tool": "efn_jax",
                "efn_jax_version": package_version(),
                "command": self.command,
                "status": "complete",
                "pid": os.getpid(),
                "updated": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                "files": files,
            }
            write_atomic(self.stage / MANIFEST, json_text(manifest))
            with contextlib.suppress(FileNotFoundError):
                self.out.rmdir()
            os.rename(self.stage, self.out)
            self.stage = None
        else:
            # Merge into a folder that holds other files: the manifest first lists both runs'
            # files, so that an interruption in between leaves nothing unaccounted for.
            self._write_manifest(sorted(self.previous | new | self.live), "updating")
            for name in sorted(new):
                os.replace(self.stage / name, self.out / name)
            for name in sorted(self.previous - new - self.live):
                target = self.out / name
                if target.resolve() in self.inputs:
                    continue
                with contextlib.suppress(FileNotFoundError):
                    if stat.S_ISREG(target.lstat().st_mode):
                        target.unlink()
            self._write_manifest(files, "complete")
        _fsync_dir(self.out)
        self.committed = True


class _FolderStore:
    """Live writes into a plain folder (library use of checkpoints without a run folder)."""

    def __init__(self, folder):
        self.folder = Path(folder)

    def write_live(self, name: str, data: bytes | str) -> Path:
        self.folder.mkdir(parents=True, exist_ok=True)
        return write_atomic(self.folder / name, data)


def store(target):
    """Where checkpoints go: a :class:`RunFolder` (its live files) or a plain folder.

    Returns an object with ``folder`` (the path read on resume) and ``write_live(name, data)``.
    """
    if isinstance(target, RunFolder):
        return target
    return _FolderStore(target)
