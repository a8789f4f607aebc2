"""One writer per run folder: an OS file lock on `<run folder>/.lock`, held for the life of the writer.

`train` (fresh or `--resume`), `ablate` (per run) and `evaluate`/`inspect` (when they write into the run folder)
take it before they check or write anything; a second writer fails at once with one line naming the folder and
the holder's pid, and touches nothing. The lock is `fcntl.flock` on an open file, so it dies with the process
that holds it: a killed writer (kill -9, a crash) never leaves the folder blocked. The file's text (the holder's
pid and command) is only there to be named in the error. The file stays beside a run's outputs; but a writer that
wrote nothing (a config error found once the lock was taken) leaves the folder as it found it: the lock file it
created is removed, and so is the folder if it created that too (`release`). A writer that locks a path whose
file was removed while it waited finds a new inode there and locks again (`acquire`), so two never both hold it.

Within one process the lock is re-entrant (the `train` command takes it, then the runner takes it again). A child
process that should write under its parent's lock (an ablation's `decentral train`) inherits the locked file
descriptor (`child_environment`) and adopts it instead of locking again.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import socket
import stat
import sys
from pathlib import Path
from typing import Iterator

from decentral.errors import UserError

LOCK_NAME = ".lock"
INHERITED_FD_VARIABLE = "DECENTRAL_RUN_LOCK_FD"  # "<fd>:<lock path>" handed to a child process

_held: dict[Path, list] = {}  # lock path -> [file descriptor, holders in this process, what acquire created]


def lock_path(run_dir: str | os.PathLike) -> Path:
    return Path(run_dir).resolve() / LOCK_NAME


def _holder(path: Path) -> str:
    try:
        text = path.read_text(errors="replace").split() if path.is_file() and not path.is_symlink() else []
    except OSError:
        text = []
    if not text:  # a holder that has not written its line yet (or `flock RUN/.lock CMD`, which writes none)
        return "another process"
    return f"process {text[0]}" + (f" on {text[1]}" if len(text) > 1 and text[1] != socket.gethostname() else "")


def _inherited_fd(path: Path) -> int | None:
    """The descriptor a parent passed for this very lock file (same inode), or None."""
    value = os.environ.get(INHERITED_FD_VARIABLE, "")
    fd_text, _, named = value.partition(":")
    if not fd_text.isdigit() or Path(named) != path:
        return None
    fd = int(fd_text)
    try:
        same = os.path.samestat(os.fstat(fd), os.stat(path))
    except OSError:
        return None
    return fd if same else None


def _note_holder(fd: int) -> None:
    text = f"{os.getpid()} {socket.gethostname()} {' '.join(sys.argv[:4])}\n".encode()
    os.ftruncate(fd, 0)
    os.pwrite(fd, text, 0)


def _open_lock_file(path: Path, run_dir, create: bool) -> int:
    """The lock file, opened for writing its holder line; only a plain file of its own is used. O_NOFOLLOW: a
    symlink planted at `.lock` would have its target overwritten with a pid line; O_NONBLOCK: a FIFO there would
    hang the open. Anything but a regular file is a one-line error naming it."""
    flags = os.O_RDWR | os.O_CLOEXEC | os.O_NOFOLLOW | os.O_NONBLOCK | (os.O_CREAT if create else 0)
    refuse = f"run folder {Path(run_dir)} cannot be locked: {path} is not a plain lock file"
    try:
        fd = os.open(path, flags, 0o666)
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise UserError(f"{refuse} (it is a symbolic link); remove it (the lock is re-created)") from None
        raise UserError(f"run folder {Path(run_dir)} cannot be locked ({path}: {error.strerror})") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise UserError(f"{refuse} (not a regular file); remove it (the lock is re-created)")
    os.set_blocking(fd, True)
    return fd


DEFAULT_HINT = "wait for it to finish (or stop it), then try again"


def acquire(run_dir: str | os.PathLike, hint: str = DEFAULT_HINT) -> Path:
    """Lock `run_dir` (created if missing) for this process, or raise a one-line `UserError` naming the holder."""
    path = lock_path(run_dir)
    if path in _held:
        _held[path][1] += 1
        return path
    created = [folder for folder in (path.parent, *path.parent.parents) if not folder.exists()]
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"run folder {Path(run_dir)} cannot be created: {error.strerror}") from None
    fd = _inherited_fd(path)
    if fd is not None:
        os.set_inheritable(fd, False)  # this process's own children (env workers) need not keep the lock alive
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # already the parent's: never blocks
        created_file = False
    else:
        fd, created_file = _lock_fresh_file(path, run_dir, hint)
    _note_holder(fd)
    _held[path] = [fd, 1, (created_file, created)]
    return path


def _lock_fresh_file(path: Path, run_dir, hint: str) -> tuple[int, bool]:
    """Open and lock the lock file; (descriptor, whether this call created the file). If the path no longer names
    the locked inode (a writer that wrote nothing removed its file meanwhile), lock the new file instead."""
    for _ in range(100):
        existed = path.exists() or path.is_symlink()
        fd = _open_lock_file(path, run_dir, create=True)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(path)
            os.close(fd)
            raise UserError(f"run folder {Path(run_dir)} is in use by {holder} (lock {path}); {hint}") from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path, follow_symlinks=False))
        except OSError:
            same = False
        if same:
            return fd, not existed
        os.close(fd)
    raise UserError(f"run folder {Path(run_dir)} cannot be locked: its lock file {path} keeps being replaced")


def release(run_dir: str | os.PathLike) -> None:
    path = lock_path(run_dir)
    entry = _held.get(path)
    if entry is None:
        return
    entry[1] -= 1
    if entry[1] == 0:
        del _held[path]
        created_file, created_folders = entry[2]
        if created_file:
            _remove_if_nothing_written(path, created_folders)
        # Close only, no LOCK_UN: a descriptor adopted from a parent shares the parent's lock, which must stay.
        os.close(entry[0])


def _remove_if_nothing_written(path: Path, created_folders: list[Path]) -> None:
    """The lock file this process created, and the folders it created for it, when nothing else was written
    there (a command that failed on its input): removed while still locked, so a waiting writer relocks anew."""
    try:
        if any(p.name != LOCK_NAME for p in path.parent.iterdir()):
            return
        path.unlink()
        for folder in created_folders:  # innermost first; stops at the first that holds something
            folder.rmdir()
    except OSError:
        pass


def check_free(run_dir: str | os.PathLike, hint: str = DEFAULT_HINT) -> None:
    """Raise the one-line error `acquire` would, without taking the lock or creating anything."""
    path = lock_path(run_dir)
    if path in _held:
        return
    if not path.exists() and not path.is_symlink():
        return  # no lock file: nobody has locked the folder
    fd = _open_lock_file(path, run_dir, create=False)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise UserError(f"run folder {Path(run_dir)} is in use by {_holder(path)} (lock {path}); {hint}") from None
    finally:
        os.close(fd)


def holds(run_dir: str | os.PathLike) -> bool:
    return lock_path(run_dir) in _held


@contextlib.contextmanager
def locked(run_dir: str | os.PathLike, hint: str = DEFAULT_HINT) -> Iterator[Path]:
    """Hold the run folder's lock for the block."""
    path = acquire(run_dir, hint)
    try:
        yield path
    finally:
        release(run_dir)


def child_environment(run_dir: str | os.PathLike) -> tuple[dict[str, str], tuple[int, ...]]:
    """(environment, pass_fds) for a child process that writes into `run_dir` under this process's lock."""
    path = lock_path(run_dir)
    fd = _held[path][0]
    return {**os.environ, INHERITED_FD_VARIABLE: f"{fd}:{path}"}, (fd,)


def renote_holder(run_dir: str | os.PathLike) -> None:
    """Name this process as the holder again (after a child that adopted the lock has ended)."""
    entry = _held.get(lock_path(run_dir))
    if entry is not None:
        _note_holder(entry[0])
