"""The bodies of the commands: option checking, then one call into the renderer each.

Imported only when a command runs, so that `render --help` never loads numba.
"""
from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

import click



def _warn_to_stderr(quiet: bool):
    def show(message, category, filename, lineno, file=None, line=None):
        if not quiet:
            click.echo(f"render: warning: {message}", err=True)
    warnings.showwarning = show
    warnings.simplefilter("always")


def output_format(output: str, fmt: str | None) -> str:
    if fmt:
        return fmt.lower()
    if output == "-":
        raise click.UsageError("writing to standard output ('-o -') needs --format")
    from vrender.renderer.export.png import EXTENSIONS

    ext = Path(output).suffix.lower()
    if ext not in EXTENSIONS:
        known = ", ".join(sorted(EXTENSIONS))
        raise click.UsageError(f"cannot tell the format of '{output}' from its extension "
                               f"(known: {known}); use --format")
    return EXTENSIONS[ext]


def choose_view(view, view_file, vrp, vpn, vuv, prp, window, front, back, projection,
                eye, target, up, fov):
    from vrender.renderer import view as view_mod

    custom = {k: v for k, v in dict(vrp=vrp, vpn=vpn, vuv=vuv, prp=prp, window=window,
                                    front=front, back=back, projection=projection).items()
              if v is not None}
    if eye is not None:
        if view_file or custom:
            raise click.UsageError("--eye cannot be combined with --view-file or "
                                   "--vrp/--vpn/--vuv/--prp/--window/--front/--back")
        return view_mod.look_at(eye, target, up, fov, name="eye")
    if view_file:
        base = view_mod.load_view_file(view_file)
    else:
        base = view_mod.standard_view(view)
    if not custom:
        return base
    fields = base.describe()
    fields.update(custom)
    fields.pop("kind")
    fields["name"] = "custom"
    return view_mod.ViewModel(kind=f"custom {fields['projection']}", **fields)


def run(scene, output, fmt, view, view_file, vrp, vpn, vuv, prp, window, front, back,
        projection, eye, target, up, fov, hsr, size, background, transparent, cull, clip,
        frame, margin, shading, depth_bits, ssaa, seed, hsr_budget, stats, quiet, debug):
    t0 = time.perf_counter()
    _warn_to_stderr(quiet)
    fmt = output_format(output, fmt)
    if transparent:
        background = background[:3] + (0.0,)
    transparent = background[3] < 1.0
    width, height = size
    from vrender.renderer.pipeline import RenderOptions, check_size

    check_size(width, height, ssaa)
    vm = choose_view(view, view_file, vrp, vpn, vuv, prp, window, front, back, projection,
                     eye, target, up, fov)
    from vrender.renderer.load import load_scene

    scene_obj = load_scene(scene)
    t_load = time.perf_counter()
    from vrender.renderer.export import png
    from vrender.renderer.output import write_atomic
    from vrender.renderer.pipeline import render

    options = RenderOptions(view=vm, size=(width, height), hsr=hsr, cull=cull, clip=clip,
                            frame=frame, margin=margin, depth_bits=int(depth_bits),
                            shading=shading, background=background, seed=seed, ssaa=ssaa,
                            hsr_budget=hsr_budget)
    result = render(scene_obj, options)
    t_render = time.perf_counter()
    data = png.encode(result.rgba, fmt, transparent=transparent)
    t_encode = time.perf_counter()
    write_atomic(output, data)
    t_write = time.perf_counter()
    if stats:
        s = result.stats
        s["seconds"] = {"startup+load": t_load - t0, **s["seconds"],
                        "encode": t_encode - t_render, "write": t_write - t_encode,
                        "process": t_write - t0}
        print_stats(s)


def print_stats(s: dict):
    lines = ["render: stats"]
    for stage, sec in s["seconds"].items():
        lines.append(f"  {stage:<14s} {sec * 1e3:10.2f} ms")
    clip, cull = s.get("clip", {}), s.get("cull", {})
    lines.append(f"  triangles in {s['triangles_in']}, after clipping "
                 f"{_tri_after(s)}, after culling and hidden-surface removal (rasterised) "
                 f"{s['triangles_raster']}")
    lines.append(f"  polygons in {s['polygons_in']}; parts culled {s.get('parts_culled', 0)}; "
                 f"clipping: {clip.get('outside', 0)} outside, {clip.get('clipped', 0)} cut; "
                 f"back faces culled {cull.get('culled', 0)}"
                 f" (culling {'on' if cull.get('back_face_culling') else 'off'})")
    for key in ("depthsort", "bsp"):
        if key in s:
            lines.append(f"  {key}: " + ", ".join(f"{k} {_fmt(v)}" for k, v in s[key].items()))
    lines.append(f"  view {s['view']}, shading {s['shading']}, {s['pixels']} pixels")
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


def show_info(scene: str, as_json: bool, debug: bool):
    _warn_to_stderr(False)
    from vrender.renderer.info import format_info, scene_info
    from vrender.renderer.load import load_scene

    info = scene_info(load_scene(scene))
    if as_json:
        click.echo(json.dumps(info, indent=2, default=str))
    else:
        click.echo(format_info(info))

