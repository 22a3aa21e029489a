"""Batch manifests: the jobs a TOML file asks for.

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
    output = "out/extra/{scene}-{hsr}.png"       # the hsr axis is inherited too

A list is a product axis unless it is itself one value of its option (``size = [320, 240]``,
``eye = [3, 2, 2]``, ``background = [1, 0, 0]``). An option that the other options of a job
make do nothing (``seed`` in the z-buffer jobs of ``hsr = ["zbuffer", "bsp"]``) is left out
of that job; one that does nothing in every job that has it is refused. The top level is a set of jobs when it names
``scenes``; each ``[[jobs]]`` table starts from the top level's options (not from its scenes,
views or output). Files (scenes, and options that take a path) are relative to the manifest.

Three more keys serve builds and checks::

    depfile = "{output}.d"        # a make depfile beside each output (fields: output and
                                  # those of the output template)
    scene_dirs = ["../models"]    # folders a scene file is looked for in, after the
                                  # manifest's own (top level only)
    [check]                       # the tolerances of --check (renderer/jobs/compare.py's
    max_rms = 1.5                 # defaults otherwise; a [[jobs]] table may set its own)

What an output is made from, and which jobs are up to date: ``jobstate``.
"""
from __future__ import annotations

import difflib
import itertools
import os
import string
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

from .. import export
from ..errors import InertOption, OptionError
from .state import job_key
from ..parse import read_table
from ..options import ALIASES, BY_NAME, RENDER, RENDER_OPTIONS, RenderOptions, path, render_options
from ..stages.view import ViewModel

#: keys of a manifest that are not render options
BATCH_KEYS = ("scenes", "views", "output", "jobs", "depfile", "check", "scene_dirs")
#: keys of a set of jobs that are its own, not options inherited by [[jobs]] tables
OWN_KEYS = ("scenes", "views", "view", "output", "jobs", "scene_dirs")
#: the keys of a [check] table: the tolerances of a comparison (renderer/jobs/compare.py)
CHECK_KEYS = ("channel_tol", "max_bad_fraction", "max_rms")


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
    reports. depfile : where its make depfile goes (absolute), or None. tolerance : the
    manifest's tolerances for --check (``CHECK_KEYS``; the defaults where it gives none).
    """

    index: int
    scene: str
    source: str
    label: str
    options: RenderOptions
    output: Path
    relative: str
    fields: dict = field(default_factory=dict)
    #: the option names the manifest gave this job, and those left out of it because the
    #: others made them do nothing here ({name: why})
    given: frozenset = frozenset()
    dropped: dict = field(default_factory=dict)
    depfile: Path | None = None
    tolerance: dict = field(default_factory=dict)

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
    table = read_table(manifest, error=ManifestError, toml_only=True)
    return jobs_of(table, manifest.resolve().parent, str(manifest))


def jobs_of(table: dict, base: Path, name: str = "manifest") -> list[Job]:
    """The jobs of a manifest's table; ``base`` is the folder relative paths start from."""
    _check_keys(table, name)
    dirs = _scene_dirs(table.get("scene_dirs", []), base, name)
    sets = []
    if "scenes" in table:
        sets.append((name, table))
    defaults = {k: v for k, v in table.items() if k not in OWN_KEYS}
    extra = table.get("jobs", [])
    if not isinstance(extra, list) or not all(isinstance(t, dict) for t in extra):
        raise ManifestError(f"{name}: jobs must be an array of tables ([[jobs]])")
    for i, t in enumerate(extra):
        where = f"{name}: jobs[{i}]"
        _check_keys(t, where, nested=True)
        if "scenes" not in t:
            raise ManifestError(f"{where}: names no scenes")
        merged = {**defaults, **t}
        if "check" in defaults and "check" in t:
            merged["check"] = {**defaults["check"], **t["check"]}
        sets.append((where, merged))
    if not sets:
        raise ManifestError(f"{name}: names no scenes (scenes = [...] or [[jobs]] tables)")
    jobs = []
    for where, t in sets:
        jobs += _expand(t, base, where, len(jobs), dirs)
    _check_inert(jobs)
    _check_outputs(jobs)
    # golden counterparts are named relative to the deepest folder that every template's
    # fixed part names: unique like the outputs, and the same whatever the scenes are
    root = os.path.commonpath([j.relative for j in jobs])
    for j in jobs:
        j.relative = os.path.relpath(j.output, root)
    return jobs


def _check_keys(table: dict, where: str, nested: bool = False) -> None:
    allowed = set(BATCH_KEYS) - ({"jobs", "scene_dirs"} if nested else set())
    for key in table:
        if key in allowed:
            continue
        if key in ALIASES and ALIASES[key] in table:
            raise ManifestError(f"{where}: give {key} or {ALIASES[key]}, not both")
        o = BY_NAME.get(ALIASES.get(key, key))
        if o is None or o.scope != RENDER:
            known = sorted(allowed | {o.name for o in RENDER_OPTIONS})
            close = difflib.get_close_matches(key, known + sorted(ALIASES), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ManifestError(
                f"{where}: unknown key '{key}'{hint}; batch keys: "
                f"{', '.join(sorted(allowed))}; options: "
                f"{', '.join(sorted(o.name for o in RENDER_OPTIONS))}")
    if "view" in table and "views" in table:
        raise ManifestError(f"{where}: give view or views, not both")
    if "check" in table:
        _tolerance(table["check"], where)
    if "depfile" in table and (not isinstance(table["depfile"], str) or not table["depfile"]):
        raise ManifestError(f"{where}: depfile must be a path template such as "
                            "\"{output}.d\"")


def _tolerance(value, where: str) -> dict:
    """A [check] table's tolerances, checked as ``render diff`` checks its options."""
    from .compare import Tolerance

    if not isinstance(value, dict):
        raise ManifestError(f"{where}: check must be a table ([check]) of "
                            f"{', '.join(CHECK_KEYS)}")
    try:
        Tolerance.of(value)
    except ValueError as e:
        raise ManifestError(f"{where}: [check]: {e}") from None
    return dict(value)


def _scene_dirs(value, base: Path, where: str) -> list[Path]:
    """The folders of ``scene_dirs``, relative to the manifest; each must exist."""
    value = [value] if isinstance(value, str) else value
    if not isinstance(value, list) or not all(isinstance(d, str) and d for d in value):
        raise ManifestError(f"{where}: scene_dirs must be a list of folders")
    dirs = []
    for d in value:
        folder = (base / d).resolve()
        if not folder.is_dir():
            raise ManifestError(f"{where}: scene_dirs: {d} ({folder}) is not a folder")
        dirs.append(folder)
    return dirs


def _expand(t: dict, base: Path, where: str, first: int, dirs: list) -> list[Job]:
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
    values = {ALIASES.get(k, "view" if k == "views" else k): v for k, v in t.items()
              if k not in BATCH_KEYS or k == "views"}
    axes = {k: _axis(k, v, where) for k, v in values.items()}
    fields = _template_fields(template, where)
    depfile = t.get("depfile")
    dep_fields = _template_fields(depfile, where, extra=("output",)) if depfile else []
    tolerance = _tolerance(t.get("check", {}), where)
    names, choices = list(axes), list(axes.values())
    jobs = []
    for scene in scenes:
        source, label = _scene_source(scene, base, dirs)
        for combo in itertools.product(*choices):
            given = dict(zip(names, combo))
            for k, v in given.items():
                if BY_NAME[k].parse is path or getattr(BY_NAME[k].parse, "takes_path", False):
                    given[k] = str(base / v) if isinstance(v, str) else v
            job = _job(first + len(jobs), scene, source, label, given, template, fields,
                       base, where)
            if depfile:
                job.depfile = _depfile(depfile, dep_fields, job, base)
            job.tolerance = tolerance
            jobs.append(job)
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


def _template_fields(template: str, where: str, extra: tuple = ()) -> list[str]:
    known = {"scene", "ext", *extra} | {o.name for o in RENDER_OPTIONS}
    try:
        names = [f for _, f, _, _ in string.Formatter().parse(template) if f is not None]
    except ValueError as e:
        raise ManifestError(f"{where}: output template '{template}': {e}") from None
    for f in names:
        if f not in known:
            raise ManifestError(f"{where}: output template field {{{f}}} is unknown (fields: "
                                f"{', '.join(sorted(known))})")
    return names


def _scene_source(scene: str, base: Path, dirs: list = ()) -> tuple[str, str]:
    """What to load for a manifest's scene, and its ``{scene}``: a file beside the manifest
    or in one of ``dirs`` (``scene_dirs``), else a built-in scene, else the file (which will
    fail to load, alone)."""
    from vrender.scenes import BUILTIN

    candidate = base / scene
    if not candidate.is_file():  # a folder beside the manifest is no scene (golden/house)
        for d in dirs:
            if (d / scene).is_file():
                return str((d / scene).resolve()), Path(scene).stem
        if scene.lower() in BUILTIN:
            return scene.lower(), scene.lower()
    return str(candidate.resolve()), Path(scene).stem


def _job(index, scene, source, label, given, template, fields, base, where) -> Job:
    fmt = given.get("format")
    if fmt is None:
        # the format from the template's extension, whatever its fields become
        try:
            fmt = export.format_for(_fill(template, {f: "_" for f in fields}),
                                    hint="give format", shown=template).name
        except OptionError as e:
            raise ManifestError(f"{where}: {e}") from None
    given = dict(given, format=fmt)
    dropped = {}
    while True:
        try:
            options = render_options(source=where, **given)
            break
        except InertOption as e:
            if e.option not in given or e.option in dropped:
                raise ManifestError(str(e)) from None
            # what the other axes make this job leave without effect: left out of it, and
            # refused only when it does nothing in every job (``_check_inert``)
            dropped[e.option] = (given.pop(e.option), str(e))
        except OptionError as e:
            raise ManifestError(str(e)) from None
    values = {k: field_text(options, k) if k not in dropped else
              value_text(k, BY_NAME[k].convert(dropped[k][0]))
              for k in fields if k not in ("scene", "ext")}
    values.update(scene=label, ext=options.exporter.extensions[0].lstrip("."))
    output = (base / _fill(template, values)).resolve()
    fixed = template.split("{", 1)[0]
    fixed_dir = base / fixed if fixed.endswith("/") or not fixed else (base / fixed).parent
    # the template's fixed folder for now: jobs_of makes the golden names from them
    return Job(index, scene, source, label, options, output, str(fixed_dir.resolve()),
               {k: values[k] for k in fields} | {"scene": label},
               given=frozenset(given) | frozenset(dropped),
               dropped={k: why for k, (_, why) in dropped.items()})


def _depfile(template: str, fields: list, job: Job, base: Path) -> Path:
    """Where a job's depfile goes: ``depfile``'s template filled with the job's output
    (relative to the manifest, as its template gives it) and option values."""
    values = {k: field_text(job.options, k) for k in fields
              if k not in ("scene", "ext", "output")}
    values.update(scene=job.label, ext=job.options.exporter.extensions[0].lstrip("."),
                  output=os.path.relpath(job.output, base))
    path = (base / _fill(template, values)).resolve()
    if path == job.output:
        raise ManifestError(f"{path}: the depfile of a job is its output; use a template "
                            "such as \"{output}.d\"")
    return path


def _fill(template: str, values: dict) -> str:
    return template.format(**values)


def _check_inert(jobs: list[Job]) -> None:
    """A key of the manifest that does nothing in every job that has it (``seed`` with
    ``hsr = "zbuffer"`` alone) is refused; one that acts in some jobs of its axes only
    (``seed`` with ``hsr = ["zbuffer", "bsp"]``) was left out of the others."""
    dropped = [k for j in jobs for k in j.dropped]
    for key in dict.fromkeys(dropped):
        having = [j for j in jobs if key in j.given]
        if all(key in j.dropped for j in having):
            raise ManifestError(having[0].dropped[key])


def field_text(options: RenderOptions, name: str) -> str:
    """An option's value as a template field shows it: names, WxH, numbers joined by
    commas; the backend actually used for ``hsr`` ("none" for a 3D file, which has none)."""
    if name == "hsr":
        return options.backend.value if options.backend is not None else "none"
    return value_text(name, getattr(options, name))


def value_text(name: str, v) -> str:
    """A typed value of option ``name`` as a template field shows it."""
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
    if getattr(BY_NAME[name].parse, "takes_path", False):
        return Path(v.path).stem  # a texture by its file's name
    return str(v)


def _check_outputs(jobs: list[Job]) -> None:
    seen: dict[Path, Job] = {}
    inputs = {Path(j.source) for j in jobs if not j.is_builtin}
    outputs = {j.output for j in jobs}
    depfiles: dict[Path, Job] = {}
    for j in jobs:
        if j.output in inputs:
            raise ManifestError(f"{j.output}: an output of the batch is one of its scenes")
        if j.depfile is not None:
            if j.depfile in outputs or j.depfile in inputs:
                raise ManifestError(f"{j.depfile}: a depfile of the batch is one of its "
                                    "outputs or scenes")
            if j.depfile in depfiles:
                raise ManifestError(f"{j.depfile}: the depfile of two jobs; put {{output}} "
                                    "in the depfile template")
            depfiles[j.depfile] = j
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
