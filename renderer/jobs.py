"""Batch manifests: the jobs a TOML file asks for, and the state that makes a batch resumable.

A manifest's keys are the render options' names (the declarations of ``options.OPTIONS``),
plus four batch keys::

    scenes = ["house", "models/bunny.obj"]       # built-in names or files
    views = ["isometric", "cabinet"]              # the same as view = [...]
    hsr = ["zbuffer", "bsp"]                      # any option: a list is a product axis
    size = "320x240"
    output = "out/{scene}/{view}-{hsr}.png"       # fields: scene, ext, and option names

    [[jobs]]                                      # explicit job lists: each table a set
    scenes = ["jewel"]                            # of its own, starting from the options
    shading = "gouraud"                           # of the top level
    output = "out/extra/{scene}.png"

A list is a product axis unless it is itself one value of its option (``size = [320, 240]``,
``eye = [3, 2, 2]``, ``background = [1, 0, 0]``). The top level is a set of jobs when it names
``scenes``; each ``[[jobs]]`` table starts from the top level's options (not from its scenes,
views or output). Files (scenes, and options that take a path) are relative to the manifest.

A job is done when its output exists with the bytes the batch last wrote there and nothing it
was made from has changed: the contents of the files its scene was loaded from (found by
watching what the loader opens, so an OBJ's .mtl and textures and a glTF's buffers count), its
options, the renderer's version and code, and the versions of the libraries that shape the
bytes. ``BatchState`` keeps those facts in one small JSON file beside the outputs.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import os
import string
import sys
import threading
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

from . import __version__, export
from .errors import OptionError
from .options import BY_NAME, RENDER, RENDER_OPTIONS, RenderOptions, path, render_options
from .view import ViewModel

#: keys of a manifest that are not render options
BATCH_KEYS = ("scenes", "views", "output", "jobs")
#: the state file, in the folder that holds every output of a manifest
STATE_NAME = ".vrender-batch.json"
#: libraries whose versions can change the bytes of an output
BYTE_SHAPING = ("numpy", "numba", "PIL", "trimesh")


class ManifestError(OptionError):
    """A manifest that cannot be read or asks for something impossible (a usage error)."""


@dataclass
class Job:
    """One render of a batch: a scene, checked options, and where the file goes.

    index : position in the manifest's order. scene : the scene as the manifest names it.
    source : what to load, a built-in name or an absolute path. label : ``{scene}`` (a
    built-in's name or the file's stem). output : absolute path. relative : the output
    relative to the deepest folder that the fixed parts of all the manifest's templates
    share (the path of its golden counterpart). fields : the template's values, for
    reports.
    """

    index: int
    scene: str
    source: str
    label: str
    options: RenderOptions
    output: Path
    relative: str
    fields: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        """Digest of everything but the scene's files that shapes the output's bytes."""
        return job_key(self.source if self.is_builtin else "file", self.options)

    @property
    def is_builtin(self) -> bool:
        return not os.path.isabs(self.source)


# ---- reading a manifest ----------------------------------------------------------------

def read_manifest(manifest) -> list[Job]:
    """The jobs of a manifest file, checked: every key known, every value valid, no two jobs
    writing one file, no output over an input. Raises ManifestError with one line."""
    manifest = Path(manifest)
    try:
        raw = manifest.read_bytes()
    except OSError as e:
        raise ManifestError(f"{manifest}: cannot read ({e.strerror})") from None
    try:
        table = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ManifestError(f"{manifest}: not valid TOML ({str(e).splitlines()[0]})") from None
    return jobs_of(table, manifest.resolve().parent, str(manifest))


def jobs_of(table: dict, base: Path, name: str = "manifest") -> list[Job]:
    """The jobs of a manifest's table; ``base`` is the folder relative paths start from."""
    _check_keys(table, name)
    sets = []
    if "scenes" in table:
        sets.append((name, table))
    defaults = {k: v for k, v in table.items() if k not in BATCH_KEYS}
    extra = table.get("jobs", [])
    if not isinstance(extra, list) or not all(isinstance(t, dict) for t in extra):
        raise ManifestError(f"{name}: jobs must be an array of tables ([[jobs]])")
    for i, t in enumerate(extra):
        where = f"{name}: jobs[{i}]"
        _check_keys(t, where, nested=True)
        if "scenes" not in t:
            raise ManifestError(f"{where}: names no scenes")
        sets.append((where, {**defaults, **t}))
    if not sets:
        raise ManifestError(f"{name}: names no scenes (scenes = [...] or [[jobs]] tables)")
    jobs = []
    for where, t in sets:
        jobs += _expand(t, base, where, len(jobs))
    _check_outputs(jobs)
    # golden counterparts are named relative to the deepest folder that every template's
    # fixed part names: unique like the outputs, and the same whatever the scenes are
    root = os.path.commonpath([j.relative for j in jobs])
    for j in jobs:
        j.relative = os.path.relpath(j.output, root)
    return jobs


def _check_keys(table: dict, where: str, nested: bool = False) -> None:
    allowed = set(BATCH_KEYS) - ({"jobs"} if nested else set())
    for key in table:
        if key in allowed:
            continue
        o = BY_NAME.get(key)
        if o is None or o.scope != RENDER:
            raise ManifestError(
                f"{where}: unknown key '{key}' (batch keys: "
                f"{', '.join(sorted(allowed))}; options: "
                f"{', '.join(sorted(o.name for o in RENDER_OPTIONS))})")
    if "view" in table and "views" in table:
        raise ManifestError(f"{where}: give view or views, not both")


def _expand(t: dict, base: Path, where: str, first: int) -> list[Job]:
    """The product of a set's axes: scenes x every option given as a list of values."""
    scenes = t["scenes"]
    scenes = [scenes] if isinstance(scenes, str) else scenes
    if not isinstance(scenes, list) or not scenes or \
            not all(isinstance(s, str) and s for s in scenes):
        raise ManifestError(f"{where}: scenes must be a scene name or file, or a list of them")
    template = t.get("output")
    if not isinstance(template, str) or not template:
        raise ManifestError(f"{where}: needs output, a path template such as "
                            "\"out/{scene}/{view}-{hsr}.png\"")
    values = {("view" if k == "views" else k): v for k, v in t.items()
              if k not in ("scenes", "output", "jobs")}
    axes = {k: _axis(k, v, where) for k, v in values.items()}
    fields = _template_fields(template, where)
    names, choices = list(axes), list(axes.values())
    jobs = []
    for scene in scenes:
        source, label = _scene_source(scene, base)
        for combo in itertools.product(*choices):
            given = dict(zip(names, combo))
            for k, v in given.items():
                if BY_NAME[k].parse is path:
                    given[k] = str(base / v) if isinstance(v, str) else v
            jobs.append(_job(first + len(jobs), scene, source, label, given, template,
                             fields, base, where))
    return jobs


def _axis(key: str, value, where: str) -> list:
    """The values of one option in a set: a list of values is an axis, one value (which may
    be a list, such as a vector) is an axis of one."""
    if key == "view" and isinstance(value, list):
        return value
    if not isinstance(value, list):
        return [value]
    option = BY_NAME[key]
    try:
        option.parse(value)
        return [value]
    except (ValueError, TypeError):
        pass
    if not value:
        raise ManifestError(f"{where}: {key} is an empty list")
    return value


def _template_fields(template: str, where: str) -> list[str]:
    known = {"scene", "ext"} | {o.name for o in RENDER_OPTIONS}
    try:
        names = [f for _, f, _, _ in string.Formatter().parse(template) if f is not None]
    except ValueError as e:
        raise ManifestError(f"{where}: output template '{template}': {e}") from None
    for f in names:
        if f not in known:
            raise ManifestError(f"{where}: output template field {{{f}}} is unknown (fields: "
                                f"{', '.join(sorted(known))})")
    return names


def _scene_source(scene: str, base: Path) -> tuple[str, str]:
    """What to load for a manifest's scene, and its ``{scene}``: a file beside the manifest,
    else a built-in scene, else the file (which will fail to load, alone)."""
    from vrender.scenes import BUILTIN

    candidate = base / scene
    if not candidate.exists() and scene.lower() in BUILTIN:
        return scene.lower(), scene.lower()
    return str(candidate.resolve()), Path(scene).stem


def _job(index, scene, source, label, given, template, fields, base, where) -> Job:
    fmt = given.get("format")
    if fmt is None:
        # the format from the template's extension, whatever its fields become
        exporter = export.for_path(_fill(template, {f: "_" for f in fields}))
        if exporter is None:
            known = ", ".join(sorted(export.extensions()))
            raise ManifestError(f"{where}: cannot tell the format of '{template}' from its "
                                f"extension (known: {known}); give format")
        fmt = exporter.name
    try:
        options = render_options(source=where, **dict(given, format=fmt))
    except OptionError as e:
        raise ManifestError(str(e)) from None
    values = {k: field_text(options, k) for k in fields if k not in ("scene", "ext")}
    values.update(scene=label, ext=options.exporter.extensions[0].lstrip("."))
    output = (base / _fill(template, values)).resolve()
    fixed = template.split("{", 1)[0]
    fixed_dir = base / fixed if fixed.endswith("/") or not fixed else (base / fixed).parent
    # the template's fixed folder for now: jobs_of makes the golden names from them
    return Job(index, scene, source, label, options, output, str(fixed_dir.resolve()),
               {k: values[k] for k in fields} | {"scene": label})


def _fill(template: str, values: dict) -> str:
    return template.format(**values)


def field_text(options: RenderOptions, name: str) -> str:
    """An option's value as a template field shows it: names, WxH, numbers joined by
    commas; the backend actually used for ``hsr``."""
    if name == "hsr":
        return options.backend.value
    v = getattr(options, name)
    if isinstance(v, ViewModel):
        return v.name
    if isinstance(v, Enum):
        return str(v.value)
    if name == "size":
        return f"{v[0]}x{v[1]}"
    if isinstance(v, tuple):
        return ",".join(f"{x:g}" for x in v)
    if isinstance(v, float):
        return f"{v:g}"
    if v is None:
        return "default"
    if BY_NAME[name].parse is path:
        return Path(v).stem  # a view file by its name, not its folders
    return str(v)


def _check_outputs(jobs: list[Job]) -> None:
    seen: dict[Path, Job] = {}
    inputs = {Path(j.source) for j in jobs if not j.is_builtin}
    for j in jobs:
        if j.output in inputs:
            raise ManifestError(f"{j.output}: an output of the batch is one of its scenes")
        if j.output in seen:
            other = seen[j.output]
            mine, theirs = j.options.as_dict(), other.options.as_dict()
            differ = [k for k in mine if mine[k] != theirs[k]]
            a, b = describe(other), describe(j)
            raise ManifestError(f"{j.output}: the output of two jobs ({a} and {b}); put "
                                f"{{...}} fields in output that tell them apart"
                                + (f" (they differ in {', '.join(sorted(differ))})"
                                   if differ else ""))
        seen[j.output] = j


def describe(job: Job) -> str:
    """A job in a few words: its scene and the options that are not defaults."""
    d = job.options.as_dict()
    given = [f"{k}={field_text(job.options, k)}" for k in ("view", "hsr", "shading", "size")
             if d.get(k) is not None]
    return f"{job.scene} " + " ".join(given)


# ---- what an output was made from --------------------------------------------------------

def job_key(scene_identity: str, options: RenderOptions) -> str:
    """sha256 over what shapes an output besides the scene's files."""
    payload = {"renderer": __version__, "code": code_digest(), "libraries": library_versions(),
               "scene": scene_identity, "options": options.as_dict(),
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
        system = tuple({os.path.realpath(p) + os.sep for p in
                        (sys.prefix, sys.base_prefix, sys.exec_prefix)})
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
    from .load import load_scene

    if not os.path.isabs(source):
        return load_scene(source), {}
    with opened_files() as files:
        scene = load_scene(source)
    if source not in files:
        files.insert(0, source)
    return scene, {f: file_digest(f) for f in files}


# ---- the state of a batch ----------------------------------------------------------------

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
    def for_jobs(cls, jobs: list[Job]) -> "BatchState":
        folders = [str(j.output.parent) for j in jobs]
        return cls(Path(os.path.commonpath(folders)) if folders else Path("."))

    def _name(self, job: Job) -> str:
        return os.path.relpath(job.output, self.folder)

    def _digest(self, p: str) -> str | None:
        if p not in self._digests:
            try:
                self._digests[p] = file_digest(p)
            except OSError:
                self._digests[p] = None
        return self._digests[p]

    def up_to_date(self, job: Job) -> bool:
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
        return file_digest(job.output) == entry.get("output")

    def record(self, job: Job, inputs: dict, data: bytes) -> None:
        self.entries[self._name(job)] = {"key": job.key, "scene": job.scene,
                                         "inputs": inputs,
                                         "output": hashlib.sha256(data).hexdigest()}

    def save(self) -> None:
        from .output import write_atomic

        if not self.folder.is_dir():
            return
        text = json.dumps({"format": 1, "renderer": __version__, "outputs": self.entries},
                          indent=1, sort_keys=True)
        write_atomic(self.path, text.encode())
