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
from vrender.renderer.errors import OptionError
from vrender.renderer.options import OPTIONS


class RenderGroup(click.Group):
    """`render SCENE ...` is the default command; `views` and `info` are subcommands."""

    default_command = "image"

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h",
                                                                      "--version"):
            self._refuse_mistyped_command(args[0])
            args = [self.default_command] + list(args)
        return super().parse_args(ctx, args)

    def _refuse_mistyped_command(self, word: str) -> None:
        """A first word that is no scene (no file, no built-in name) but close to a command's
        name is taken for a mistyped command ('render vews'), not a scene to render."""
        import difflib

        if word.startswith("-") or os.path.sep in word or "." in word:
            return
        names = [n for n in self.commands if n != self.default_command]
        close = difflib.get_close_matches(word, names, n=1, cutoff=0.7)
        if not close or os.path.exists(word):
            return
        from vrender.scenes import BUILTIN

        if word.lower() in BUILTIN:
            return
        raise click.UsageError(f"'{word}' is no command, scene file or built-in scene (did "
                               f"you mean 'render {close[0]}'?)")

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
    """Render polyhedral scenes through a PHIGS view model to pictures."""


def declared_options(f):
    """The click options of a render, one per declaration in ``renderer/options.py``.

    Values reach the command as the user typed them and are parsed by the declarations
    themselves (``RenderOptions``), so the command line, view files, manifests and the
    Python API refuse a bad value with the same message."""
    for o in reversed(OPTIONS):
        names = [f"{o.flag}/{o.negative}"] if o.negative else [o.flag]
        if o.short:
            names.insert(0, o.short)
        shown = o.default_text()
        help_text = o.help + (f"  [default: {shown}]" if shown else "")
        if o.is_flag:
            f = click.option(*names, o.name, is_flag=True, default=False, help=help_text)(f)
        elif o.negative:
            f = click.option(*names, o.name, default=None, help=help_text)(f)
        elif o.multiple:
            f = click.option(*names, o.name, metavar=o.metavar, multiple=True,
                             help=help_text)(f)
        else:
            f = click.option(*names, o.name, metavar=o.metavar,
                             required=o.name == "output", help=help_text)(f)
    return f


@cli.command("image", hidden=True,
             context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("scene", metavar="SCENE")
@declared_options
def image(scene, **given):
    """Render SCENE (a file: OBJ, glTF, GLB, PLY, STL, OFF; or a built-in scene name such
    as 'house') through a view model and write the picture to OUT."""
    from .render import run

    run(scene, given)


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
@click.option("--up-axis", "up_axis", metavar="[auto|+x|-x|+y|-y|+z|-z]", default=None,
              help="The up axis to report, as a render would take it.  [default: auto]")
def info(scene, as_json, debug, up_axis):
    """Counts, bounds, materials, watertightness and the up axis of SCENE."""
    from .render import show_info

    show_info(scene, as_json, debug, up_axis)


@cli.command()
@click.argument("scene", metavar="SCENE")
@click.option("--only", default=None, metavar="NAME,...",
              help="List only the parts or cells matching these glob patterns.")
@click.option("--exclude", default=None, metavar="NAME,...",
              help="Leave out the parts or cells matching these glob patterns.")
@click.option("--all", "every_cell", is_flag=True, help="List every cell, not only the parts.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
@click.option("--debug", is_flag=True, help="Show a traceback on errors.")
def cells(scene, only, exclude, every_cell, as_json, debug):
    """The parts and convex cells of SCENE (Script 10.8.4), the names --only, --exclude and
    --explode-parts cells use."""
    from .render import show_cells

    show_cells(scene, only, exclude, every_cell, as_json)


def tolerance_options(f):
    """The tolerances of a picture comparison (``renderer/jobs/compare.py``); None when not
    given, so that a command can tell."""
    from vrender.renderer.jobs import compare

    f = click.option("--max-rms", type=click.FloatRange(0), default=None,
                     help=f"Largest RMS difference, in levels.  [default: {compare.MAX_RMS:g}]"
                     )(f)
    f = click.option("--max-bad-fraction", type=click.FloatRange(0, 1), default=None,
                     help="Largest share of pixels that may differ by more than "
                          f"--channel-tol.  [default: {compare.MAX_BAD_FRACTION:g}]")(f)
    f = click.option("--channel-tol", type=click.IntRange(0, 255), default=None,
                     help="Levels (0-255) a channel may differ by in a good pixel.  "
                          f"[default: {compare.CHANNEL_TOL}]")(f)
    return f


def _tolerance(given: dict) -> dict:
    """The tolerances given (the others take their defaults in ``compare.Tolerance``)."""
    values = {k: given.pop(k) for k in ("channel_tol", "max_bad_fraction", "max_rms")}
    return {k: v for k, v in values.items() if v is not None}


@cli.command()
@click.argument("manifest", metavar="MANIFEST")
@click.option("-j", "--jobs", "workers", type=int, default=None,
              help="Worker processes  [default: the number of cores]")
@click.option("--force", is_flag=True, help="Redo every job, even those up to date.")
@click.option("--report", "report_path", metavar="FILE",
              help="Write a JSON report: per job its status, reason, timings and stats.")
@click.option("--check", metavar="GOLDEN_DIR",
              help="Compare every output with its golden counterpart in GOLDEN_DIR (a "
                   "relative one is in MANIFEST's folder, as the outputs are, unless only the "
                   "current folder has it) and write an HTML report; exit 1 when one differs "
                   "or is missing.")
@click.option("--update", is_flag=True, help="With --check: rewrite the goldens that "
                                             "differ or are missing.")
@click.option("--check-report", metavar="FILE", help="Where --check writes its HTML report "
              "[default: MANIFEST's name with -check.html, beside it].")
@click.option("--junit", "junit_path", metavar="FILE", help="Write a JUnit XML report: one "
              "testcase per output, a failure for an output that differs from its golden or "
              "has none, an error for a job that failed.")
@click.option("--scheduler", metavar="tcp://HOST:8786", help="Run the jobs on this Dask "
              "distributed cluster (pip install 'vrender[cluster]').")
@tolerance_options
@click.option("-q", "--quiet", is_flag=True, help="No warnings or progress on stderr.")
@click.option("--debug", is_flag=True, help="Show a traceback on errors.")
def batch(manifest, **given):
    """Render the jobs of a TOML MANIFEST: scenes x views x options, in parallel, skipping
    the outputs that are up to date."""
    from .jobs import batch as run_batch

    tolerance = _tolerance(given)
    given.pop("debug")
    return run_batch(manifest, tolerance=tolerance, **given)


@cli.command(context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("scene", metavar="SCENE")
@click.option("--frames", type=click.IntRange(1), default=None,
              help="Frames of the orbit  [default: 36]")
@click.option("--turns", type=float, default=None, help="Turns of the eye about the up "
              "axis over the frames  [default: 1]")
@click.option("--elevation", type=float, default=None, help="Degrees of the eye above the "
              "plane normal to the up axis  [default: the view's]")
@click.option("--views", metavar="A,B,C", help="One frame per named view instead of an "
              "orbit.")
@declared_options
def orbit(scene, frames, turns, elevation, views, **given):
    """Turn the eye about SCENE and write the frames to OUT: an animation (.apng, .gif) or
    numbered pictures (frames/{frame:04d}.png)."""
    from .jobs import orbit as run_orbit

    run_orbit(scene, given, frames, turns, elevation, views)


@cli.command()
@click.argument("expected", metavar="EXPECTED")
@click.argument("actual", metavar="ACTUAL")
@tolerance_options
@click.option("--diff-image", metavar="FILE", help="Write the difference as a PNG: "
              "|delta| x 10 over a dimmed EXPECTED, bad pixels in magenta.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing; the exit status says.")
def diff(expected, actual, diff_image, as_json, quiet, **given):
    """Compare two pictures: exit 0 when equal within tolerance, 1 when not, 2 on a usage
    error."""
    from .jobs import diff as run_diff

    return run_diff(expected, actual, _tolerance(given), diff_image, as_json, quiet)


@cli.command()
@click.option("--list", "as_list", is_flag=True,
              help="List every kernel, its kind and what numba's cache holds of it; compile "
                   "nothing.")
@click.option("--json", "as_json", is_flag=True, help="Machine-readable --list.")
@click.option("-j", "--jobs", "workers", type=click.IntRange(1), default=2,
              help="Processes compiling at once  [default: 2]")
def warmup(as_list, as_json, workers):
    """Compile (or load) every kernel ahead of time, with progress: for CI images and after
    an installation, so that no render pays the JIT."""
    from .render import warmup as run_warmup

    return run_warmup(as_list, as_json, workers)


def _terminate(signum, frame):
    # turn SIGTERM into an exception so that temporary files are cleaned up on the way out
    raise SystemExit(128 + signum)


def _help_command(ctx) -> str:
    """The command whose --help explains the mistake: 'render' for the default command."""
    if ctx is None or ctx.command.name == RenderGroup.default_command:
        return "render"
    return ctx.command_path


def main(argv=None):
    from vrender.renderer.runtime.tune import tune_process

    tune_process()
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
    except OptionError as e:
        if debug:
            raise
        click.echo(f"render: usage error: {e}; see 'render --help'", err=True)
        return 2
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


def entry() -> None:
    """The `render` command's process: ``main``, then an exit without the interpreter's
    teardown, once the exit handlers have run, other threads have ended and the output
    streams are flushed. Freeing every module and the compiled kernels' code one by one
    costs a render a noticeable time (bench/README.md, 2026-12-22), and releases nothing
    the system does not release itself."""
    import atexit
    import threading

    code = main()
    for thread in threading.enumerate():
        if thread is not threading.main_thread() and not thread.daemon:
            thread.join()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a reader that went away, a stream already closed
            pass
    os._exit(code if isinstance(code, int) else 0 if code is None else 1)


if __name__ == "__main__":
    entry()
