"""Writing results without ever leaving a half-written file.

The bytes go to a temporary file in the target's folder, are flushed to disk, and the file
is renamed over the target in one step. If anything fails or the process is interrupted
before the rename, the temporary file is removed and an existing target is untouched.
"""
from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from .errors import RenderError


def write_atomic(path, data: bytes) -> None:
    """Replace ``path`` with ``data`` atomically; '-' writes to standard output."""
    if str(path) == "-":
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()
        return
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise RenderError(f"{target}: folder {folder} does not exist")
    if target.is_dir():
        raise RenderError(f"{target}: is a folder, not a file")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".part")
    except OSError as e:
        raise RenderError(f"{target}: cannot write in {folder} ({e.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # keep the permissions an ordinary new file would get (mkstemp makes it 0600)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError):
            raise RenderError(f"{target}: cannot write ({e.strerror})") from None
        raise
