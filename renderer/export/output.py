"""Writing results without ever leaving a half-written file.

The bytes go to an unnamed file in the target's folder (Linux ``O_TMPFILE``), are flushed to
disk, and only then get a name, a hidden temporary one that is renamed over the target at
once. Until that moment there is nothing to see or clean up: even a SIGKILL while writing
leaves the folder as it was. Where unnamed files are not supported, a named temporary file
takes their place and is removed if anything fails or the process is interrupted. An
existing target is untouched until the rename.
"""
from __future__ import annotations

import os
import secrets
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..errors import OptionError, RenderError


def refuse_inputs(output, inputs) -> None:
    """OptionError (a usage error) when ``output`` is one of the files ``inputs`` names, by
    any path or link: a render never replaces what it reads."""
    if str(output) == "-":
        return
    target = Path(output)
    try:
        if not target.exists():
            return
        for kind, path in inputs:
            if path is not None and os.path.exists(path) and os.path.samefile(target, path):
                same = "" if Path(path) == target else f" ({path})"
                raise OptionError(f"-o {output} is {kind}{same}: refusing to overwrite an "
                                  "input; choose another output")
    except OSError:
        return


def write_atomic(path, data: bytes) -> None:
    """Replace ``path`` with ``data`` atomically; '-' writes to standard output.

    A symbolic link is written through: the file it points to is replaced, the link stays.
    A target that is not a regular file (a device such as /dev/null or /dev/stdout, a named
    pipe) cannot be replaced by one and is written as it is."""
    if str(path) == "-":
        _write_stream(sys.stdout.buffer, data, "standard output")
        return
    shown = Path(path)
    target = Path(os.path.realpath(shown)) if shown.is_symlink() else shown
    if target.exists() and not target.is_file() and not target.is_dir():
        try:
            with open(target, "wb") as fh:
                _write_stream(fh, data, str(shown))
        except OSError as e:
            raise RenderError(f"{shown}: cannot write ({e.strerror})") from None
        return
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise RenderError(f"{shown}: folder {folder} does not exist")
    if target.is_dir():
        raise RenderError(f"{shown}: is a folder, not a file")
    umask = os.umask(0)
    os.umask(umask)
    try:
        if _write_unnamed(target, folder, data, 0o666 & ~umask):
            return
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".part")
    except OSError as e:
        raise RenderError(f"{shown}: cannot write in {folder} ({e.strerror})") from None
    with _removed_on_failure(tmp, target):
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # keep the permissions an ordinary new file would get (mkstemp makes it 0600)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)


def _write_stream(stream, data: bytes, name: str) -> None:
    """Write and flush ``data`` to an open binary stream; a full disk (ENOSPC) or another
    failure of the stream is a one-line RenderError naming ``name``. A reader that went away
    (EPIPE) stays a BrokenPipeError, which the command ends on quietly."""
    try:
        stream.write(data)
        stream.flush()
    except BrokenPipeError:
        raise
    except OSError as e:
        raise RenderError(f"{name}: cannot write ({e.strerror or e})") from None


def _write_unnamed(target: Path, folder: Path, data: bytes, mode: int) -> bool:
    """Write ``data`` to an unnamed file in ``folder``, name it and rename it over
    ``target``; False (nothing written) where the system or file system cannot make
    unnamed files or name them (no ``/proc``)."""
    try:
        fd = os.open(folder, os.O_TMPFILE | os.O_WRONLY | os.O_CLOEXEC, mode)
    except (AttributeError, OSError):
        return False
    tmp = None
    try:
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        except OSError as e:
            raise RenderError(f"{target}: cannot write ({e.strerror})") from None
        name = folder / f".{target.name}.{secrets.token_hex(6)}.part"
        try:
            os.link(f"/proc/self/fd/{fd}", name, follow_symlinks=True)
        except OSError:
            return False
        tmp = name
    finally:
        os.close(fd)
    with _removed_on_failure(tmp, target):
        os.replace(tmp, target)
    return True


@contextmanager
def _removed_on_failure(tmp, target: Path):
    """Remove the named temporary file ``tmp`` if the block fails or is interrupted; an
    OSError becomes a one-line RenderError about ``target``."""
    try:
        yield
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError):
            raise RenderError(f"{target}: cannot write ({e.strerror})") from None
        raise
