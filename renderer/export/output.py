"""Writing results without ever leaving a half-written file.

The bytes go to an unnamed file in the target's folder (Linux ``O_TMPFILE``), are flushed to
disk, and only then get a name, a hidden temporary one that is renamed over the target at
once. Until that moment there is nothing to see or clean up: even a SIGKILL while writing
leaves the folder as it was. Where unnamed files are not supported, a named temporary file
takes their place and is removed if anything fails or the process is interrupted. An
existing target is untouched until the rename.

A file that names files in a folder beside it (a 3D scene and its texture images,
:class:`WithFolder`: ``truck.wrl`` and ``truck_textures/``) is written folder first: the
folder is made whole under a hidden temporary name and renamed into place, then the file is
written as above; a folder already there is replaced only when this renderer wrote it and
nothing in it changed since (its ``FOLDER_LIST`` says what it holds), else the write is
refused. To standard output such a file goes self-contained.
"""
from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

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


#: the name a file's companion folder takes after the file's stem
FOLDER_SUFFIX = "_textures"
#: the list of what a companion folder holds ({file name: sha256}), written in it
FOLDER_LIST = ".vrender-files.json"


@dataclass(frozen=True)
class WithFolder:
    """A file that names files in a folder beside it. ``encode(name)``: the file's bytes
    naming the folder by ``name`` (relative to the file), or with None a self-contained
    file holding everything; ``files``: {file name: bytes} of the folder."""

    encode: Callable
    files: dict

    def standalone(self) -> bytes:
        return self.encode(None)


def folder_beside(path) -> Path:
    """The companion folder of a file: truck.wrl -> truck_textures."""
    p = Path(path)
    return p.with_name(p.stem + FOLDER_SUFFIX)


def file_bytes(data) -> bytes:
    """The bytes of a result as a single file (self-contained for a WithFolder)."""
    return data.standalone() if isinstance(data, WithFolder) else data


def write_atomic(path, data) -> bytes:
    """Replace ``path`` with ``data`` atomically; '-' writes to standard output. Returns
    the bytes written to ``path`` (``data``, or for a WithFolder the file naming its folder).

    A symbolic link is written through: the file it points to is replaced, the link stays.
    A target that is not a regular file (a device such as /dev/null or /dev/stdout, a named
    pipe) cannot be replaced by one and is written as it is."""
    if isinstance(data, WithFolder):
        return _write_with_folder(path, data)
    if str(path) == "-":
        _write_stream(sys.stdout.buffer, data, "standard output")
        return data
    shown = Path(path)
    target = Path(os.path.realpath(shown)) if shown.is_symlink() else shown
    if target.exists() and not target.is_file() and not target.is_dir():
        try:
            with open(target, "wb") as fh:
                _write_stream(fh, data, str(shown))
        except OSError as e:
            raise RenderError(f"{shown}: cannot write ({e.strerror})") from None
        return data
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise RenderError(f"{shown}: folder {folder} does not exist")
    if target.is_dir():
        raise RenderError(f"{shown}: is a folder, not a file")
    umask = os.umask(0)
    os.umask(umask)
    try:
        if _write_unnamed(target, folder, data, 0o666 & ~umask):
            return data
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
    return data


def _write_with_folder(path, data: WithFolder) -> bytes:
    """The folder of ``data`` beside ``path``, then the file naming it (module docstring)."""
    shown = Path(str(path))
    if str(path) == "-" or (shown.exists() and not shown.is_file()):
        return write_atomic(path, data.standalone())
    folder = folder_beside(shown)
    parent = folder.parent if str(folder.parent) else Path(".")
    if not parent.is_dir():
        raise RenderError(f"{shown}: folder {parent} does not exist")
    _refuse_foreign(folder, shown)
    main = data.encode(folder.name)
    umask = os.umask(0)
    os.umask(umask)
    try:
        tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{folder.name}.", suffix=".part"))
    except OSError as e:
        raise RenderError(f"{folder}: cannot write in {parent} ({e.strerror})") from None
    old = None
    try:
        listing = {}
        for name, content in data.files.items():
            _write_synced(tmp / name, content)
            listing[name] = hashlib.sha256(content).hexdigest()
        _write_synced(tmp / FOLDER_LIST, (json.dumps(listing, indent=1, sort_keys=True)
                                          + "\n").encode())
        for p in tmp.iterdir():
            os.chmod(p, 0o666 & ~umask)
        os.chmod(tmp, 0o777 & ~umask)
        if folder.exists():
            old = parent / f".{folder.name}.{secrets.token_hex(6)}.old"
            os.rename(folder, old)
        os.rename(tmp, folder)
        tmp = None
        try:
            write_atomic(shown, main)
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            if old is not None:
                os.rename(old, folder)
                old = None
            raise
    except OSError as e:
        raise RenderError(f"{folder}: cannot write ({e.strerror})") from None
    finally:
        for leftover in (tmp, old):
            if leftover is not None:
                shutil.rmtree(leftover, ignore_errors=True)
    return main


def _write_synced(path: Path, content: bytes) -> None:
    with open(path, "wb") as fh:
        fh.write(content)
        fh.flush()
        os.fsync(fh.fileno())


def _refuse_foreign(folder: Path, output: Path) -> None:
    """RenderError unless ``folder`` is absent or holds exactly what this renderer last
    wrote there (its FOLDER_LIST, with those bytes)."""
    if not os.path.lexists(folder):
        return
    why = None
    if folder.is_symlink() or not folder.is_dir():
        why = "is not a folder this renderer wrote"
    else:
        try:
            listing = json.loads((folder / FOLDER_LIST).read_text())
            if not isinstance(listing, dict):
                raise ValueError
        except (OSError, ValueError):
            listing, why = {}, f"has no {FOLDER_LIST}: this renderer did not write it"
        if why is None:
            for p in sorted(folder.iterdir()):
                if p.name == FOLDER_LIST:
                    continue
                if p.name not in listing or not p.is_file() or p.is_symlink() \
                        or _sha256(p) != listing[p.name]:
                    why = f"holds {p.name}, which this renderer did not write"
                    break
    if why is not None:
        raise RenderError(f"{output}: its texture folder {folder} {why}; refusing to "
                          "overwrite it (move it away, choose another output, or give "
                          "--embed-textures)")


def _sha256(p: Path) -> str:
    h = hashlib.sha256()
    with open(p, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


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
