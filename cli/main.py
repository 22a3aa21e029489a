"""The `render` command: `render [OPTIONS] SCENE -o OUT`, plus `render views` and `render info`.

Exit status: 0 on success, 2 for a usage error, 1 for a problem with the input or while
processing; one line on stderr, never a traceback unless --debug is given.
"""
from __future__ import annotations

import os
import signal
import sys

import click

from vrender.renderer import __version__
from vrender.renderer.view import STANDARD_VIEWS

from .options import Colour, Size, Vector

RASTER_FORMATS = ("png", "jpeg", "webp", "tiff", "bmp")


class RenderGroup(click.Group):
    """`render SCENE ...` is the default command; `views` and `info` are subcommands."""

    default_command = "image"

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h",
                                                                      "--version"):
            args = [self.default_command] + list(args)
        return super().parse_args(ctx, args)

    def format_help(self, ctx, formatter):
        image = self.commands[self.default_command]
        with click.Context(image, info_name=ctx.info_name, parent=None) as sub:
            image.format_help(sub, formatter)
        formatter.write_paragraph()
        with formatter.section("Other commands"):
            formatter.write_dl([(name, self.commands[name].get_short_help_str(60))
                                for name in self.list_commands(ctx)
                                if name != self.default_command])


@click.group(cls=RenderGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="render")
def cli():
    """Render polyhedral scenes through a PHIGS view model to PNG."""


VIEW_NAMES = list(STANDARD_VIEWS)


@cli.command("image", hidden=True,
             context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("scene", metavar="SCENE")
@click.option("-o", "--output", required=True, metavar="OUT",
              help="Output file (format from its extension), or '-' for standard output.")
@click.option("--format", "fmt", type=click.Choice(RASTER_FORMATS, case_sensitive=False),
              help="Output format, overriding the extension (needed with '-o -').")
@click.option("--view", "view", type=click.Choice(VIEW_NAMES, case_sensitive=False),
              default="isometric", show_default=True,
              help="Standard view model of Script 10.2.1 (see 'render views').")
@click.option("--view-file", type=click.Path(dir_okay=False),
              help="TOML or JSON file with a view model (vrp, vpn, vuv, prp, window, "
                   "front, back, projection) or eye/target/up/fov.")
@click.option("--vrp", type=Vector(3), help="View reference point (WC3).")
@click.option("--vpn", type=Vector(3), help="View plane normal (WC3).")
@click.option("--vuv", type=Vector(3), help="View up vector (WC3).")
@click.option("--prp", type=Vector(3), help="Projection reference point (VRC).")
@click.option("--window", type=Vector(4), help="Window umin,vmin,umax,vmax (VRC).")
@click.option("--front", type=float, help="Front plane n = FRONT (VRC).")
@click.option("--back", type=float, help="Back plane n = BACK (VRC).")
@click.option("--projection", type=click.Choice(["parallel", "perspective"]),
              help="Projection type of a custom view model.")
@click.option("--eye", type=Vector(3), help="Perspective from this eye point (WC3) ...")
@click.option("--target", type=Vector(3), default="0,0,0", show_default=True,
              help="... looking at this point ...")
@click.option("--up", type=Vector(3), default="0,0,1", show_default=True,
              help="... with this up vector ...")
@click.option("--fov", type=click.FloatRange(0, 180, min_open=True, max_open=True),
              default=40.0, show_default=True, help="... and vertical field of view (deg).")
@click.option("--hsr", type=click.Choice(["zbuffer", "depthsort", "bsp"]),
              default="zbuffer", show_default=True, help="Hidden-surface removal backend.")
@click.option("--size", type=Size(), default="800x600", show_default=True,
              help="Image size in pixels.")
@click.option("--background", type=Colour(), default="white", show_default=True,
              help="Background colour: a name, #rrggbb, r,g,b, cmy(...), hsv(...) "
                   "or 'transparent'.")
@click.option("--transparent", is_flag=True, help="Transparent background (PNG alpha).")
@click.option("--cull/--no-cull", default=None,
              help="Back-face culling [default: on for closed, consistently oriented meshes].")
@click.option("--clip", type=click.Choice(["none", "front", "back", "both"]),
              default="none", show_default=True,
              help="Clip at the view model's front and/or back planes.")
@click.option("--frame", type=click.Choice(["fit", "window"]), default="fit",
              show_default=True,
              help="fit: the whole scene fills the image; window: map the view model's "
                   "window to the viewport literally.")
@click.option("--margin", type=click.FloatRange(0, 0.45), default=0.05, show_default=True,
              help="Margin around a fitted picture, as a fraction of the image.")
@click.option("--shading", type=click.Choice(["auto", "flat", "gouraud"]), default="auto",
              show_default=True, help="auto: flat, or Gouraud where colours come per vertex.")
@click.option("--depth-bits", type=click.Choice(["24", "32"]), default="32",
              show_default=True, help="z-buffer: 32 = float32, 24 = 24-bit integers.")
@click.option("--ssaa", type=click.IntRange(1, 8), default=1, show_default=True,
              help="Supersampling factor per axis (antialiasing).")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the BSP root choice (reproducible).")
@click.option("--hsr-budget", type=click.FloatRange(0, None, min_open=True), default=1.0,
              show_default=True,
              help="Scale the work the depthsort and bsp backends may do before they give "
                   "up on a scene (2 allows twice as much).")
@click.option("--stats", is_flag=True, help="Print timings per stage and counts on stderr.")
@click.option("-q", "--quiet", is_flag=True, help="No warnings or progress on stderr.")
@click.option("--debug", is_flag=True, help="Show a traceback on errors.")
def image(scene, output, fmt, view, view_file, vrp, vpn, vuv, prp, window, front, back,
          projection, eye, target, up, fov, hsr, size, background, transparent, cull, clip,
          frame, margin, shading, depth_bits, ssaa, seed, hsr_budget, stats, quiet, debug):
    """Render SCENE (a file: OBJ, glTF, GLB, PLY, STL, OFF; or a built-in scene name such
    as 'house') through a view model and write the picture to OUT."""
    params = dict(locals())
    from .render import run

    run(**params)


@cli.command()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def views(as_json):
    """List the standard view models with their parameters and kind."""
    from .render import list_views

    list_views(as_json)


@cli.command()
@click.argument("scene", metavar="SCENE")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
@click.option("--debug", is_flag=True, help="Show a traceback on errors.")
def info(scene, as_json, debug):
    """Counts, bounds, materials and watertightness of SCENE."""
    from .render import show_info

    show_info(scene, as_json, debug)


def _terminate(signum, frame):
    # turn SIGTERM into an exception so that temporary files are cleaned up on the way out
    raise SystemExit(128 + signum)


def _help_command(ctx) -> str:
    """The command whose --help explains the mistake: 'render' for the default command."""
    if ctx is None or ctx.command.name == RenderGroup.default_command:
        return "render"
    return ctx.command_path


def main(argv=None):
    signal.signal(signal.SIGTERM, _terminate)
    debug = "--debug" in (argv if argv is not None else sys.argv[1:])
    try:
        code = cli.main(args=argv, prog_name="render", standalone_mode=False)
        return code if isinstance(code, int) else 0
    except click.exceptions.Exit as e:
        return e.exit_code
    except click.UsageError as e:
        # one line, like every other error, so that a log of many renders stays readable
        message = e.format_message().strip().removesuffix(".")
        click.echo(f"render: usage error: {message}; see '{_help_command(e.ctx)} --help'",
                   err=True)
        return e.exit_code
    except click.ClickException as e:
        click.echo(f"render: error: {e.format_message()}", err=True)
        return e.exit_code
    except click.exceptions.Abort:
        click.echo("render: interrupted", err=True)
        return 130
    except KeyboardInterrupt:
        click.echo("render: interrupted", err=True)
        return 130
    except SystemExit as e:
        if e.code == 128 + signal.SIGTERM:
            click.echo("render: terminated", err=True)
        raise
    except BrokenPipeError:
        # the reader of '-o -' went away: nothing more to say
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 1
    except Exception as e:  # noqa: BLE001 - the last line of defence against tracebacks
        from vrender.renderer.errors import RenderError

        if debug:
            raise
        if isinstance(e, MemoryError):
            click.echo("render: error: out of memory; try a smaller --size or --ssaa, or a "
                       "smaller scene", err=True)
        elif isinstance(e, RenderError):
            click.echo(f"render: error: {e}", err=True)
        else:
            first = str(e).splitlines()[0] if str(e) else ""
            click.echo(f"render: internal error: {type(e).__name__}: {first} "
                       "(run with --debug for details)", err=True)
        return 1


if __name__ == "__main__":
    sys.exit(main())
