"""What an output of a batch was made from, and the state that makes a batch resumable.

A job is done when its output exists with the bytes the batch last wrote there and nothing it
was made from has changed: the contents of the files its scene was read from (found by
watching what the loader opens, so an OBJ's .mtl and textures and a glTF's buffers count), its
options, the renderer's version and code, and the versions of the libraries that shape the
bytes. ``BatchState`` keeps those facts in one small JSON file beside the outputs, with
the files written beside an output (a VRML or X3D scene's texture folder), each with its
digest: a job whose texture files are gone or changed is not up to date.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import threading
from contextlib import contextmanager
from enum import Enum
from pathlib import Path

from .. import __version__

#: the state file, in the folder that holds every output of a manifest
STATE_NAME = ".vrender-batch.json"
#: libraries whose versions can change the bytes of an output
BYTE_SHAPING = ("numpy", "numba", "PIL", "trimesh")


def job_key(scene_identity: str, options) -> str:
    """sha256 over what shapes an output besides the scene's files."""
    # the number of threads changes how fast, never what (tests/test_threads.py)
    shaping = {k: v for k, v in options.as_dict().items() if k != "threads"}
    payload = {"renderer": __version__, "code": code_digest(), "libraries": library_versions(),
               "scene": scene_identity, "options": shaping,
               "view_model": options.view_model.describe(), "format": options.exporter.name}
    text = json.dumps(payload, sort_keys=True, default=_plain)
    return hashlib.sha256(text.encode()).hexdigest()


def _plain(v):
    if isinstance(v, Enum):
        return v.value
    if isinstance(v, tuple):
        return list(v)
    return str(v)


_CODE_DIGEST: list = []


def code_digest() -> str:
    """sha256 of the renderer's and the built-in scenes' source files: an output made by
    other code is not up to date, whatever the version says."""
    if not _CODE_DIGEST:
        import vrender.renderer as renderer
        import vrender.scenes as scenes

        h = hashlib.sha256()
        for package in (renderer, scenes):
            root = Path(package.__file__).parent
            for p in sorted(root.rglob("*")):
                if p.suffix in (".py",) or (p.is_file() and p.parent.name == "data"):
                    h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes())
        _CODE_DIGEST.append(h.hexdigest())
    return _CODE_DIGEST[0]


def library_versions() -> dict:
    out = {"python": sys.version.split()[0]}
    for name in BYTE_SHAPING:
        module = sys.modules.get(name)
        if module is None:
            try:
                module = __import__(name)
            except ImportError:
                continue
        out[name] = getattr(module, "__version__", "?")
    return out


def file_digest(p) -> str:
    h = hashlib.sha256()
    with open(p, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# the files a loader opens, seen through the interpreter's audit events (PEP 578): the only
# way to know an OBJ's .mtl and textures or a glTF's buffers without parsing them twice
_RECORDING = threading.local()
_HOOKED: list = []


def _on_audit(event, args):
    if event != "open":
        return
    files = getattr(_RECORDING, "files", None)
    if files is None:
        return
    target, mode = args[0], args[1]
    if not isinstance(target, (str, os.PathLike)):
        return
    if isinstance(mode, str) and any(c in mode for c in "wax+"):
        return
    files.append(os.fspath(target))


def _kernel_folders() -> set:
    """The folders compiled kernels are read from (``runtime/cache.py``): what the renderer
    is made of, not files the scene was made from."""
    from ..runtime import cache

    folders = {cache.PACKAGE_FOLDER, cache.user_folder()} | (
        {cache.override()} if cache.override() else set())
    return {os.path.realpath(f) + os.sep for f in folders}


@contextmanager
def opened_files():
    """Collect the data files opened inside the block (the list it yields is filled as the
    block runs, and cleaned of the interpreter's own files at the end)."""
    if not _HOOKED:
        sys.addaudithook(_on_audit)
        _HOOKED.append(True)
    files: list = []
    _RECORDING.files = files
    try:
        yield files
    finally:
        _RECORDING.files = None
        kept = []
        # the interpreter's own files, and the system's (numba reads /proc/cpuinfo at its
        # first kernel: not a file the scene was made from)
        system = tuple({os.path.realpath(p) + os.sep for p in
                        (sys.prefix, sys.base_prefix, sys.exec_prefix)}
                       | {"/proc/", "/sys/", "/dev/"} | _kernel_folders())
        for f in files:
            real = os.path.realpath(f)
            if real.endswith((".py", ".pyc", ".so", ".pth")) or "__pycache__" in real \
                    or real.startswith(system) or not os.path.isfile(real):
                continue
            if real not in kept:
                kept.append(real)
        files[:] = kept


def load_recorded(source: str):
    """Load a job's scene; returns the scene and {file: sha256} of the files it was read
    from (empty for a built-in scene)."""
    from ..load import load_scene

    if not os.path.isabs(source):
        return load_scene(source), {}
    with opened_files() as files:
        scene = load_scene(source)
    # the scene file first, then what it names, in the order they were read
    files[:] = [source] + [f for f in files if f != source]
    return scene, {f: file_digest(f) for f in files}


class BatchState:
    """What the batch last wrote, per output: the job's key, the digests of its scene's
    files and of the output itself. Kept in ``STATE_NAME`` in the folder that holds all the
    outputs, written atomically."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.path = self.folder / STATE_NAME
        self.entries: dict = {}
        self._digests: dict = {}
        try:
            data = json.loads(self.path.read_text())
            if isinstance(data, dict) and data.get("format") == 1:
                self.entries = data.get("outputs", {})
        except (OSError, ValueError):
            pass  # no state, or a damaged one: every job is redone

    @classmethod
    def for_jobs(cls, jobs: list) -> "BatchState":
        folders = [str(j.output.parent) for j in jobs]
        return cls(Path(os.path.commonpath(folders)) if folders else Path("."))

    def _name(self, job) -> str:
        return os.path.relpath(job.output, self.folder)

    def _digest(self, p: str) -> str | None:
        if p not in self._digests:
            try:
                self._digests[p] = file_digest(p)
            except OSError:
                self._digests[p] = None
        return self._digests[p]

    def up_to_date(self, job) -> bool:
        """True when the job's output is there with the bytes last written and nothing it
        was made from has changed."""
        entry = self.entries.get(self._name(job))
        if not entry or entry.get("key") != job.key or not job.output.is_file():
            return False
        inputs = entry.get("inputs", {})
        if not job.is_builtin and job.source not in inputs:
            return False
        if any(self._digest(p) != d for p, d in inputs.items()):
            return False
        folder = Path(job.output).parent
        for rel, d in entry.get("beside", {}).items():
            try:
                if file_digest(folder / rel) != d:
                    return False
            except OSError:
                return False
        return file_digest(job.output) == entry.get("output")

    def inputs(self, job) -> list:
        """The files the job's output was last made from, its scene file first (the state
        keeps them in name order)."""
        files = list(self.entries.get(self._name(job), {}).get("inputs", {}))
        return sorted(files, key=lambda f: f != job.source)

    def record(self, job, inputs: dict, data: bytes, beside: dict | None = None) -> None:
        """The job's output as written: its bytes, and ``beside`` {path relative to the
        output's folder: sha256} of the files written with it (a 3D scene's textures)."""
        entry = {"key": job.key, "scene": job.scene, "inputs": inputs,
                 "output": hashlib.sha256(data).hexdigest()}
        if beside:
            entry["beside"] = dict(beside)
        self.entries[self._name(job)] = entry

    def save(self) -> None:
        from ..export.output import write_atomic

        if not self.folder.is_dir():
            return
        text = json.dumps({"format": 1, "renderer": __version__, "outputs": self.entries},
                          indent=1, sort_keys=True)
        write_atomic(self.path, text.encode())
