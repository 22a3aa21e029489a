"""The bodies of the commands: option checking, then one call into the renderer each.

Imported only when a command runs, so that `render --help` never loads numba.
"""
from __future__ import annotations

import json
import os
import sys
import time
import warnings

import click


def _warn_to_stderr(quiet: bool):
    def show(message, category, filename, lineno, file=None, line=None):
        if not quiet:
            click.echo(f"render: warning: {message}", err=True)
    warnings.showwarning = show
    warnings.simplefilter("always")


def output_format(output: str, fmt: str | None) -> str | None:
    """The format named by --format, or else by the output's extension (the exporter
    registry's); a usage error when neither says."""
    if output != "-" and os.path.isdir(output):
        raise click.UsageError(f"-o {output}: is a folder; name a file in it, e.g. "
                               f"-o {os.path.join(output, 'picture.png')}")
    if fmt:
        return fmt
    if output == "-":
        raise click.UsageError("writing to standard output ('-o -') needs --format")
    from vrender.renderer import export
    from vrender.renderer.errors import OptionError

    try:
        exporter = export.format_for(output)
    except OptionError as e:
        raise click.UsageError(str(e)) from None
    return exporter.name


def command_options(given: dict):
    """The RenderOptions of a command line (values as typed; None where not given)."""
    from vrender.renderer.options import BY_NAME, RENDER, render_options

    # a flag left off (False) and a repeatable option not given (()) were not given
    values = {k: v for k, v in given.items() if BY_NAME[k].scope == RENDER and v is not None
              and not (BY_NAME[k].multiple and v == ()) and not (BY_NAME[k].is_flag
                                                                  and v is False)}
    values["format"] = output_format(given["output"], given.get("format"))
    return render_options(**values)


def announce_compiling(quiet: bool, options=None):
    """Say once on stderr when this command compiles kernels numba's cache does not hold
    (the figure of the options' hidden-surface backend; the z-buffer's for a scene output,
    which has none, and for commands that do not render)."""
    from vrender.renderer.runtime import firstrun

    backend = "zbuffer"
    if options is not None and options.backend is not None:
        backend = options.backend.value
    if not quiet:
        firstrun.notify(lambda _kernel: click.echo(f"render: {firstrun.message(backend)}",
                                                   err=True))


def refuse_binary_to_terminal(output: str, options, force: bool) -> None:
    """'-o -' of a binary format to a terminal is refused unless --force is given, as gzip
    does: it would fill the screen with bytes. Text formats (SVG, VRML, X3D) are written."""
    if output == "-" and not force and not options.exporter.text and sys.stdout.isatty():
        raise click.UsageError(f"refusing to write {options.exporter.name.upper()} (binary) "
                               "to a terminal; redirect standard output (> file), or give "
                               "--force")


def load_command_scene(scene: str, given: dict):
    """The scene a command names: a file, a built-in name, or '-' for standard input (with
    --input-format, and --input-dir for the files it names)."""
    from vrender.renderer.options import BY_NAME

    fmt, folder = given.get("input_format"), given.get("input_dir")
    if scene != "-":
        if fmt or folder:
            raise click.UsageError("--input-format and --input-dir describe a scene read from "
                                   "standard input (SCENE '-')")
        from vrender.renderer.load import load_scene

        return load_scene(scene)
    if not fmt:
        raise click.UsageError("a scene from standard input ('-') needs --input-format "
                               "obj|ply|stl|off|glb")
    fmt = BY_NAME["input_format"].convert(fmt)
    if folder and fmt not in ("obj", "glb", "gltf"):
        raise click.UsageError(f"--input-dir says where an OBJ's or a glTF's files are; a "
                               f"{fmt.upper()} names none")
    if sys.stdin is None or sys.stdin.isatty():
        raise click.UsageError("SCENE '-' reads the scene from standard input, which is a "
                               "terminal: pipe a file in (cat scene.obj | render - ...)")
    from vrender.renderer.load.stream import load_stream

    return load_stream(sys.stdin.buffer.read(), fmt, folder)


def check_depfile(depfile: str | None, output: str) -> None:
    if depfile is None:
        return
    if output == "-":
        raise click.UsageError("--depfile names the files OUT was made from; it needs a file "
                               "output (-o FILE), not '-'")
    if os.path.abspath(depfile) == os.path.abspath(output):
        raise click.UsageError(f"--depfile {depfile} is the output itself; choose another "
                               "name, e.g. OUT.d")


def run(scene: str, given: dict):
    t0 = time.perf_counter()
    _warn_to_stderr(given["quiet"])
    options = command_options(given)
    output, depfile = given["output"], given.get("depfile")
    refuse_binary_to_terminal(output, options, given.get("force", False))
    check_depfile(depfile, output)
    announce_compiling(given["quiet"], options)
    from vrender.renderer.export.output import refuse_inputs, write_atomic

    texture = options.texture and options.texture.path
    refuse_inputs(output, [("the scene file", scene), ("the view file", options.view_file),
                           ("the texture", texture)])
    scene_obj = load_command_scene(scene, given)
    read = [("a file the scene reads", p) for p in scene_obj.sources]
    refuse_inputs(output, read)
    if depfile:
        refuse_inputs(depfile, read + [("the scene file", scene),
                                       ("the view file", options.view_file),
                                       ("the texture", texture)])
    t_load = time.perf_counter()
    from vrender.renderer.pipeline import export

    from .progress import stage_progress, wanted

    # a large scene's render shows its stages (after a moment, on a terminal only)
    with stage_progress(wanted(given["quiet"])):
        data, stats = export(scene_obj, options)
    t_encoded = time.perf_counter()
    write_atomic(output, data)
    if depfile:
        from vrender.renderer.export import depfile as deps

        # after the output, so that a depfile is never newer than what it describes
        deps.write(depfile, [output], deps.inputs(scene_obj, options))
    t_write = time.perf_counter()
    if given["stats"]:
        stats["seconds"] = {"startup+load": t_load - t0, **stats["seconds"],
                            "write": t_write - t_encoded, "process": t_write - t0}
        print_stats(stats)


def print_stats(s: dict):
    lines = ["render: stats"]
    if "stages" in s:
        lines.append("  stages " + " -> ".join(s["stages"]))
    for stage, sec in s["seconds"].items():
        lines.append(f"  {stage:<14s} {sec * 1e3:10.2f} ms")
    clip, cull = s.get("clip", {}), s.get("cull", {})
    lines.append(f"  triangles in {s['triangles_in']}, after clipping "
                 f"{_tri_after(s)}, after culling and hidden-surface removal (rasterised) "
                 f"{s.get('triangles_raster', '-')}")
    lines.append(f"  polygons in {s['polygons_in']}; parts culled {s.get('parts_culled', 0)}; "
                 f"clipping: {clip.get('outside', 0)} outside, {clip.get('clipped', 0)} cut; "
                 f"back faces culled {cull.get('culled', 0)}"
                 f" (culling {'on' if cull.get('back_face_culling') else 'off'}"
                 + (f", on for the {cull['single_sided_faces']} faces of single-sided "
                    "materials" if cull.get("single_sided_faces") else "") + ")")
    for key in ("depthsort", "bsp"):
        if key in s:
            lines.append(f"  {key}: " + ", ".join(f"{k} {_fmt(v)}" for k, v in s[key].items()))
    pixels = f", {s['pixels']} pixels" if "pixels" in s else ""
    lines.append(f"  view {s['view']}, shading {s['shading']}{pixels}")
    if "operations" in s:
        lines.append(f"  scene: {s['operations']}")
    click.echo("\n".join(lines), err=True)


def _tri_after(s):
    return s.get("clip", {}).get("triangles_out", "-")


def _fmt(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def list_views(as_json: bool):
    from vrender.renderer.stages.view import STANDARD_VIEWS

    if as_json:
        click.echo(json.dumps([vm.describe() for vm in STANDARD_VIEWS.values()], indent=2))
        return

    def vec(v):
        return "(" + ", ".join(f"{x:.4g}" for x in v) + ")"

    rows = [("name", "kind", "vrp", "vpn", "vuv", "prp", "window", "front", "back")]
    for vm in STANDARD_VIEWS.values():
        rows.append((vm.name, vm.kind, vec(vm.vrp), vec(vm.vpn), vec(vm.vuv), vec(vm.prp),
                     vec(vm.window), f"{vm.front:g}", f"{vm.back:g}"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        click.echo("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())


def show_info(scene: str, as_json: bool, debug: bool, up_axis: str | None = None):
    _warn_to_stderr(False)
    from vrender.renderer.info import format_info, scene_info
    from vrender.renderer.load import load_scene
    from vrender.renderer.options import BY_NAME

    asked = BY_NAME["up_axis"].convert(up_axis)
    announce_compiling(False)
    info = scene_info(load_scene(scene), up_axis=asked)
    if as_json:
        click.echo(json.dumps(info, indent=2, default=str))
    else:
        click.echo(format_info(info))



def show_cells(scene: str, only, exclude, every_cell: bool, as_json: bool):
    _warn_to_stderr(False)
    from vrender.renderer.info import cells_info, format_cells
    from vrender.renderer.load import load_scene
    from vrender.renderer.options import BY_NAME

    announce_compiling(False)
    info = cells_info(load_scene(scene), BY_NAME["only"].convert(only),
                      BY_NAME["exclude"].convert(exclude))
    if as_json:
        click.echo(json.dumps(info, indent=2))
    else:
        click.echo(format_cells(info, every_cell))


def warmup(as_list: bool, as_json: bool, workers: int) -> int:
    """`render warmup`: the kernels' list, or the exercises that compile them all."""
    from vrender.renderer.jobs.warmup import kernels, unreached, warm

    if not as_list:
        t = time.perf_counter()
        click.echo("render: warmup: compiling every kernel (a few minutes on a fresh "
                   "installation, seconds when the cache is already full)", err=True)
        _, called = warm(workers, progress=lambda line: click.echo(f"render: warmup: {line}",
                                                                  err=True))
        click.echo(f"render: warmup: done in {time.perf_counter() - t:.1f} s", err=True)
    table = kernels()
    if not as_list:
        from vrender.renderer.runtime import cache

        read, written = cache.roots()
        removed = cache.prune()
        click.echo(f"render: warmup: kernels for {cache.target()} in {written or read[0]}"
                   + (f" ({removed} folders of older sources removed)" if removed else ""),
                   err=True)
    missing = [k for k in table if k.kind != "inline" and not k.cached]
    if as_json:
        click.echo(json.dumps([k.__dict__ for k in table], indent=1))
    elif as_list:
        width = max(len(f"{k.module}.{k.name}") for k in table)
        for k in table:
            cached = "-" if k.cached is None else str(k.cached)
            click.echo(f"{k.module + '.' + k.name:<{width}}  {k.kind:<8}  cached {cached}")
        compiled = [k for k in table if k.kind != "inline"]
        click.echo(f"{len(table)} kernels: {len(compiled)} compiled on their own "
                   f"({sum(k.kind == 'items' for k in table)} without reference counts), "
                   f"{len(table) - len(compiled)} inlined into their callers; "
                   f"{len(compiled) - len(missing)} in the cache, {len(missing)} not")
    if not as_list:
        # what the warm-up's renders do not reach: a count of this program, not of what the
        # cache happens to hold (other commands may have compiled some of them)
        left = unreached(called)
        if left:
            names = ", ".join(f"{k.module}.{k.name}" for k in left)
            count = "1 kernel is" if len(left) == 1 else f"{len(left)} kernels are"
            cached = sum(bool(k.cached) for k in left)
            click.echo(f"render: warmup: {count} not called by any render here and not "
                       f"compiled by it ({cached} of them in the cache from other commands): "
                       f"{names}", err=True)
    return 0
