"""Safe file output: atomic replacement, special files written in place, clobber checks, a lock.

* A regular file (or a new one) is written to a temporary file beside the target, which is
  flushed to disk (``fsync``) and then renamed onto the target: a crash or an error never leaves
  a partial file, and an existing file is replaced only once the new one is complete.  The
  temporary file is removed on every failure (also on ``KeyboardInterrupt``).  It is created
  with mode 0666 filtered by the process umask (as ``open`` does).
* A symbolic link is followed: its target is replaced, the link stays.
* A special file that exists (a FIFO, a character device such as ``/dev/null`` or
  ``/dev/stdout``) is opened and written in place, never replaced by a regular file.  A
  directory, a socket or a block device is refused (:class:`OutputError`).
* :func:`output_conflict` tells whether an output would overwrite an input (same path, symbolic
  or hard link: compared by device and inode) or another output, before any work is done.
* :func:`output_lock` holds an exclusive lock (``flock`` on the outputs' folders) while a set of
  outputs is written, so that two runs writing the same pair of files cannot interleave.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path

__all__ = ["write_text_atomic", "write_bytes_atomic", "write_atomic", "OutputError", "output_conflict",
           "output_lock", "special_target"]


class OutputError(OSError):
    """An output path that cannot be written safely (a directory, socket or block device)."""


def special_target(path: str | os.PathLike) -> bool:
    """True when ``path`` exists and is a FIFO or character device (written in place).

    Raises
    ------
    OutputError
        ``path`` is a directory, a socket or a block device.
    """
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return False
    if stat.S_ISREG(mode):
        return False
    if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode):
        return True
    kind = "a directory" if stat.S_ISDIR(mode) else ("a socket" if stat.S_ISSOCK(mode) else "a block device")
    raise OutputError(f"{os.fspath(path)} is {kind}, not a file; choose a file name")


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(directory: Path) -> None:
    try:  # best effort: some file systems (and Windows) cannot open or sync a folder
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(path: Path, writer: Callable[[Path], object]) -> None:
    """Call ``writer(tmp_path)`` (its return value is ignored) then rename the temporary file onto ``path``.

    A FIFO or character device at ``path`` is passed to ``writer`` itself (written in place);
    a symbolic link is followed.  See the module docstring.
    """
    path = Path(path)
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    if special_target(path):
        writer(path)
        return
    directory = path.parent if str(path.parent) else Path(".")
    for _ in range(100):
        tmp = directory / f".tmp-{secrets.token_hex(4)}-{path.name}"  # keeps the suffix (format)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
    else:  # pragma: no cover
        raise FileExistsError(f"cannot create a temporary file beside {path}")
    os.close(fd)
    try:
        writer(tmp)
        _fsync_file(tmp)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _fsync_dir(directory)


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` with :func:`write_atomic`."""
    write_atomic(path, lambda p: p.write_text(text, encoding="utf-8"))


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` with :func:`write_atomic`."""
    write_atomic(path, lambda p: p.write_bytes(data))


def _same(a: str, b: str) -> bool:
    """Same file: same device and inode when both exist, else the same resolved path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def output_conflict(outputs: Mapping[str, str | os.PathLike | None],
                    inputs: Mapping[str, str | os.PathLike | None]) -> str | None:
    """The reason an output would destroy an input or another output, or None.

    Parameters
    ----------
    outputs : Mapping
        What the output is (e.g. ``"--json"``) -> its path (None: not written).
    inputs : Mapping
        What the input is (e.g. ``"the rig file"``) -> its path (None: none).

    Returns
    -------
    str or None
        E.g. ``"--html r.rig.toml is the rig file; choose another output file"``.  Special
        files (``/dev/null``, FIFOs) may be named by several outputs: they are written in place.
    """
    outs = [(k, os.fspath(v)) for k, v in outputs.items() if v is not None]
    ins = [(k, os.fspath(v)) for k, v in inputs.items() if v is not None]
    for label, out in outs:
        try:
            if special_target(out):
                continue
        except OutputError as e:
            return f"{label} {e}"
        for what, inp in ins:
            if os.path.exists(out) and _same(out, inp):
                return f"{label} {out} is {what}; choose another output file"
    for i, (la, a) in enumerate(outs):
        for lb, b in outs[i + 1:]:
            if not special_target(a) and _same(a, b):
                return f"{la} and {lb} name the same file {a}; choose two different files"
    return None


@contextlib.contextmanager
def output_lock(paths: Iterable[str | os.PathLike | None]) -> Iterator[None]:
    """Hold an exclusive lock on the folders of ``paths`` while the block runs.

    Two processes writing the same outputs (e.g. a JSON and an HTML report) under this lock
    write them one after the other, never interleaved.  The lock is ``flock`` on each folder
    (taken in a fixed order, so two runs cannot deadlock); where ``flock`` is not available
    (Windows, some network file systems) the block runs unlocked.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield
        return
    folders = sorted({os.path.realpath(os.path.dirname(os.path.abspath(os.fspath(p))))
                      for p in paths if p is not None and not special_target(p)})
    fds: list[int] = []
    try:
        for folder in folders:
            try:
                fd = os.open(folder, os.O_RDONLY)
            except OSError:
                continue
            fds.append(fd)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
            except OSError:
                pass
        yield
    finally:
        for fd in reversed(fds):
            os.close(fd)  # closing releases the lock
