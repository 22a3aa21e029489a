"""The bodies of the commands: option checking, then one call into the renderer each.

Imported only when a command runs, so that `render --help` never loads numba.
"""
from __future__ import annotations

import json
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
    if fmt:
        return fmt
    if output == "-":
        raise click.UsageError("writing to standard output ('-o -') needs --format")
    from vrender.renderer import export

    exporter = export.for_path(output)
    if exporter is None:
        known = ", ".join(sorted(export.extensions()))
        raise click.UsageError(f"cannot tell the format of '{output}' from its extension "
                               f"(known: {known}); use --format")
    return exporter.name


def command_options(given: dict):
    """The RenderOptions of a command line (values as typed; None where not given)."""
    from vrender.renderer.options import BY_NAME, RENDER, render_options

    values = {k: v for k, v in given.items() if BY_NAME[k].scope == RENDER and v is not None
              and not (BY_NAME[k].multiple and v == ())}
    values["format"] = output_format(given["output"], given.get("format"))
    return render_options(**values)


def announce_compiling(quiet: bool, options=None):
    """Say once on stderr when this command compiles kernels numba's cache does not hold
    (the figure of the options' hidden-surface backend; the z-buffer's for a scene output,
    which has none, and for commands that do not render)."""
    from vrender.renderer import firstrun

    backend = "zbuffer"
    if options is not None and (options.hsr or options.exporter.default_hsr):
        backend = options.backend.value
    if not quiet:
        firstrun.notify(lambda _kernel: click.echo(f"render: {firstrun.message(backend)}",
                                                   err=True))


def run(scene: str, given: dict):
    t0 = time.perf_counter()
    _warn_to_stderr(given["quiet"])
    options = command_options(given)
    announce_compiling(given["quiet"], options)
    from vrender.renderer.load import load_scene
    from vrender.renderer.output import refuse_inputs, write_atomic

    output = given["output"]
    refuse_inputs(output, [("the scene file", scene), ("the view file", options.view_file)])
    scene_obj = load_scene(scene)
    refuse_inputs(output, [("a file the scene reads", p) for p in scene_obj.sources])
    t_load = time.perf_counter()
    from vrender.renderer.pipeline import export

    from .progress import stage_progress, wanted

    # a large scene's render shows its stages (after a moment, on a terminal only)
    with stage_progress(wanted(given["quiet"])):
        data, stats = export(scene_obj, options)
    t_encoded = time.perf_counter()
    write_atomic(output, data)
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
    from vrender.renderer.view import STANDARD_VIEWS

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
    from vrender.renderer.warmup import kernels, warm

    if not as_list:
        t = time.perf_counter()
        click.echo("render: warmup: compiling every kernel (a few minutes on a fresh "
                   "installation, seconds when the cache is already full)", err=True)
        warm(workers, progress=lambda line: click.echo(f"render: warmup: {line}", err=True))
        click.echo(f"render: warmup: done in {time.perf_counter() - t:.1f} s", err=True)
    table = kernels()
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
                   f"({sum(k.kind == 'parallel' for k in table)} parallel), "
                   f"{len(table) - len(compiled)} inlined into their callers; "
                   f"{len(compiled) - len(missing)} in the cache, {len(missing)} not")
    if not as_list and missing:
        names = ", ".join(f"{k.module}.{k.name}" for k in missing)
        count = "1 kernel is" if len(missing) == 1 else f"{len(missing)} kernels are"
        click.echo(f"render: warmup: {count} not called by any render here and not "
                   f"compiled: {names}", err=True)
    return 0
