"""Atomic file writes: write to a temporary file beside the target, then rename.

A crash or Ctrl-C mid-write leaves the previous file (or nothing), never a half-written one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterator


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto `path` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # mkstemp creates 0600 files; give the result the permissions a plain open() would have.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def atomic_write_with(path: str | os.PathLike, writer: Callable[[Path], None]) -> None:
    """Call `writer(tmp_path)` and move the result onto `path` atomically."""
    with atomic_path(path) as tmp:
        writer(tmp)


def save_png(fig, path: str | os.PathLike, dpi: int = 110, bbox_inches: str | None = "tight") -> Path:
    """Write a matplotlib figure as a PNG atomically (no half-written image on an error), then close it."""
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi, bbox_inches=bbox_inches)
    plt.close(fig)
    return Path(path)


def check_writable_folder(path: str | os.PathLike, what: str, hint: str = "") -> None:
    """Raise a one-line `UserError` unless `path` is a folder this process can write into, or can be created.

    Checked before long work starts, so that a file given as a folder or a read-only place fails at once
    instead of with a traceback when the first result is written.
    """
    from decentral.errors import UserError

    path = Path(path)
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        where = "" if existing == path else f" ({existing} is a file)"
        raise UserError(f"{what} {path} is not a folder{where}{hint and '; ' + hint}")
    if not os.access(existing, os.W_OK | os.X_OK):
        where = "" if existing == path else f" ({existing} is read-only, so it cannot be created)"
        raise UserError(f"{what} {path} is not writable{where}{hint and '; ' + hint}")


def prepare_output_folder(path: str | os.PathLike, what: str, hint: str = "") -> Path:
    """Create `path` and prove a file can be written there (a probe file, removed at once), or raise a one-line
    `UserError`. Called before long work starts: permission bits alone do not tell (root, read-only mounts)."""
    from decentral.errors import UserError

    path = Path(path)
    check_writable_folder(path, what, hint)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe.", suffix=".tmp", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as error:
        raise UserError(f"{what} {path} is not writable ({error.strerror}){hint and '; ' + hint}") from None
    return path


def check_output_file(path: str | os.PathLike, what: str, is_own: Callable[[Path], bool] | None = None,
                      inputs: tuple = (), hint: str = "choose another path or remove it first") -> Path:
    """Before the work starts: `path` can take this command's output file, or a one-line `UserError`.

    Refused: a folder; one of the command's own `inputs` (it would be overwritten before it is read again); an
    existing file that is not this command's kind of output (`is_own(path)` false: another run's checkpoint, a
    config); a place where no file can be written (under a file, a read-only or virtual folder: probed).
    """
    from decentral.errors import UserError

    path = Path(path)
    if path.is_dir():
        raise UserError(f"{what} {path} is a folder; expected a file path")
    for given in inputs:
        if path.exists() and Path(given).exists() and os.path.samefile(path, given):
            raise UserError(f"{what} {path} is also an input of this command; {hint}")
    if path.is_symlink() or (path.exists() and (is_own is None or not is_own(path))):
        kind = "a symbolic link" if path.is_symlink() else "a file this command did not write"
        raise UserError(f"{what} {path} exists and is {kind}; {hint}")
    prepare_output_folder(path.parent, f"the folder of {what}")
    return path
