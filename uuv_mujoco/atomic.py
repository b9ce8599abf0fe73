"""Atomic file writes: a temporary file in the destination folder, renamed on success.

A crash or an exception never leaves a truncated file under the final name: the temporary
file is written to disk (``fsync``) before the rename, and removed on failure, a full disk's
included (whatever stood under the final name before stays as it was). The temporary file is
created with ``O_EXCL`` (``tempfile.mkstemp``: never through a link), and a link at the final
name is replaced by the rename, its target untouched. An OS error that names
no file (a full disk's, raised by ``write``) is raised again naming the final one. The result
gets the usual permissions (0666 less the umask).
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path"]

#: fsync errors that say only that the filesystem does not sync (the data was written)
_NO_SYNC = frozenset({errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EROFS})


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _to_disk(path: str) -> None:
    """fsync ``path``: a write error the filesystem defers to here (NFS; a full thin volume) is
    raised before the rename, and a crash after the rename cannot leave an empty file."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in _NO_SYNC:
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """``with atomic_path(p) as tmp: write(tmp)`` → ``tmp`` becomes ``p`` only if the block succeeds;
    otherwise ``tmp`` is removed and the exception goes on (an OS error naming no file, or only
    ``tmp``, names ``p`` instead)."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:  # no room for even an empty file (no inode left), say
        if _names_no_target(exc, exc.filename):
            raise type(exc)(exc.errno, exc.strerror, str(path)) from exc
        raise
    os.close(fd)
    try:
        yield Path(tmp)
        _to_disk(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):  # a failure to remove it must not hide why the write failed
            os.unlink(tmp)
        if _names_no_target(exc, tmp):  # "[Errno 28] No space left on device": of which file?
            raise type(exc)(exc.errno, exc.strerror, str(path)) from exc
        raise


def _names_no_target(exc: BaseException, tmp) -> bool:
    """A built-in OSError with an errno that names no file, or only the temporary one ``tmp``."""
    return (isinstance(exc, OSError) and type(exc).__module__ == "builtins" and exc.errno is not None
            and exc.filename in (None, tmp) and exc.filename2 is None)
