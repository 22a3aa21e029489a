"""The bodies of `render batch`, `render orbit` and `render diff`: check what was typed, then
one call into the library each (``renderer.jobs``/``jobrun``, ``animation``, ``compare``).
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import click

from .progress import frame_progress, progress, wanted


def default_workers() -> int:
    """-j's default: the cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


# ---- render batch ------------------------------------------------------------------------

def batch(manifest: str, workers: int | None, force: bool, report_path: str | None,
          check: str | None, update: bool, check_report: str | None, junit_path: str | None,
          scheduler: str | None, tolerance: dict, quiet: bool) -> int:
    from .render import _warn_to_stderr

    _warn_to_stderr(quiet)
    if update and not check:
        raise click.UsageError("--update rewrites the goldens of --check GOLDEN_DIR; give "
                               "--check")
    if not check and (check_report or tolerance):
        raise click.UsageError("--check-report and the tolerances belong to --check "
                               "GOLDEN_DIR; give --check")
    if scheduler and workers is not None:
        raise click.UsageError("-j sets local workers; with --scheduler the cluster's "
                               "workers run the jobs")
    if workers is not None and workers < 1:
        raise click.UsageError("-j must be at least 1")
    from vrender.renderer.jobs.run import DONE, FAILED, NOT_RUN, SKIPPED, report, run_batch
    from vrender.renderer.jobs.manifest import read_manifest

    jobs = read_manifest(manifest)
    with progress(len(jobs), "render batch", wanted(quiet)) as bar:
        result = run_batch(jobs, workers=workers or default_workers(), scheduler=scheduler,
                           force=force,
                           progress=lambda r: bar.advance(1, os.path.basename(r.job.output)))
    code = 0
    lines = [f"render batch: {result.count(DONE)} done, {result.count(SKIPPED)} skipped, "
             f"{result.count(FAILED)} failed"
             + (f", {result.count(NOT_RUN)} not run (interrupted)" if result.interrupted
                else "") + f" in {result.seconds:.1f} s"]
    for r in result.failed:
        lines.append(f"  failed: {_shown(r.job.output)} ({r.job.scene}): {r.error}")
    if result.failed:
        code = 1
    from vrender.renderer.export.output import write_atomic

    if report_path:
        write_atomic(report_path, (json.dumps(report(result, str(manifest)), indent=1,
                                              default=_plain) + "\n").encode())
    checks = None
    if check and not result.interrupted:
        golden_dir = golden_folder(check, manifest)
        checks, more = _check(result, golden_dir, check_report, manifest, tolerance, update)
        lines += more
        if any(not c.passed and not c.failed_job for c in checks) and not update:
            code = 1
    if junit_path:
        _junit(junit_path, result, checks, manifest)
    click.echo("\n".join(lines), err=True)
    if result.interrupted:
        return 130
    return code


def golden_folder(check: str, manifest: str) -> Path:
    """The folder of --check: a relative one in the manifest's folder, as the outputs are,
    unless only the current folder has it (a manifest kept among its goldens:
    `render batch golden/manifest.toml --check golden`)."""
    if os.path.isabs(check):
        return Path(check)
    beside = Path(manifest).parent / check
    if beside.is_dir() or not Path(check).is_dir():
        return beside
    return Path(check)


def _check(result, golden_dir: Path, check_report, manifest, tolerance: dict, update):
    """Compare the outputs with their goldens, under the manifest's tolerances and those of
    the command line over them; the checks and the summary's lines."""
    from vrender.renderer.jobs.compare import Tolerance, check_outputs, html_report
    from vrender.renderer.export.output import write_atomic

    items = [(r.job.relative, r.job.output, r.error if r.status == "failed" else None,
              Tolerance(**{**r.job.tolerance, **tolerance})) for r in result.records]
    page = Path(check_report) if check_report else \
        Path(manifest).parent / f"{Path(manifest).stem}-check.html"
    diffs = page.with_name(f"{page.stem}-diffs")
    checks = check_outputs(items, golden_dir, Tolerance(), update=update, diff_dir=diffs)
    write_atomic(page, html_report(checks, f"render batch {manifest} --check "
                                           f"{golden_dir}", page).encode())
    bad = [c for c in checks if not c.passed]
    lines = [f"render batch: --check {_shown(golden_dir)}: {len(checks) - len(bad)} of "
             f"{len(checks)} equal to their goldens; report {page}"]
    for c in bad:
        if c.failed_job:
            continue  # already listed among the failed jobs
        what = "missing" if c.comparison is None else "differs"
        detail = c.summary() + (f"; diff {_shown(c.diff_path)}" if c.diff_path else "")
        lines.append(f"  {what}: {c.name}: {detail}"
                     + ("; golden updated" if update and "updated" not in detail else ""))
    return checks, lines


def _junit(path: str, result, checks, manifest) -> None:
    """The JUnit XML report: a testcase per output, in the manifest's order, named by its
    path relative to the manifest's folder (as its ``output`` template names it)."""
    from vrender.renderer.export.depfile import shown
    from vrender.renderer.jobs.junit import Case, junit_xml
    from vrender.renderer.export.output import write_atomic

    base = Path(manifest).resolve().parent
    by_output = {c.actual: c for c in checks or ()}
    cases = []
    for r in result.records:
        name = Path(os.path.relpath(r.job.output, base)).as_posix()
        case = Case(name, str(manifest), r.seconds)
        c = by_output.get(r.job.output)
        if r.status == "failed":
            case.error = (r.error, r.error)
        elif r.status == "not run":
            case.skipped = "not run: the batch was interrupted"
        elif c is not None:
            case.seconds += c.seconds
        if c is not None and not c.passed and not c.failed_job:
            message = (f"{name}: {c.summary()}" if c.comparison is None else
                       f"{name} differs from its golden: {c.summary()}")
            text = [message, f"expected: {shown(c.golden)}", f"actual: {shown(c.actual)}"]
            if c.diff_path:
                message += f"; diff image {shown(c.diff_path)}"
                text.append(f"diff image: {shown(c.diff_path)}")
            case.failure = (message, "\n".join(text))
        cases.append(case)
    seconds = result.seconds + sum(c.seconds for c in checks or ())
    write_atomic(path, junit_xml(f"render batch {manifest}", cases, seconds))


def _shown(p) -> str:
    """A path in a message: relative to the current folder when inside it, else as it is."""
    from vrender.renderer.export.depfile import shown

    return shown(p)


def _plain(v):
    if hasattr(v, "item"):
        return v.item()
    if hasattr(v, "tolist"):
        return v.tolist()
    return str(v)


# ---- render orbit ------------------------------------------------------------------------

def orbit(scene: str, given: dict, frames: int | None, turns: float | None,
          elevation: float | None, views: str | None) -> None:
    from .render import (
        _warn_to_stderr,
        announce_compiling,
        check_depfile,
        command_options,
        load_command_scene,
        print_stats,
        refuse_binary_to_terminal,
    )

    t0 = time.perf_counter()
    _warn_to_stderr(given["quiet"])
    output, depfile = given["output"], given.get("depfile")
    numbered = "{frame" in output
    if views and (frames is not None or turns is not None or elevation is not None):
        raise click.UsageError("--views makes one frame per view: drop --frames, --turns "
                               "and --elevation, or drop --views")
    if numbered:
        try:
            sample = output.format(frame=0)
        except (KeyError, IndexError, ValueError):
            raise click.UsageError(f"'{output}': the only field of a frame template is "
                                   "{frame}, e.g. frames/{frame:04d}.png") from None
        given = dict(given, output=sample)
    steady = given.get("frame") is None
    if steady:
        # the frames share a window that holds the scene's bounding sphere, with the margin
        # (or, with the eye inside that sphere, each is fitted): --frame fit's meaning
        given = dict(given, frame="fit")
    options = command_options(given)
    refuse_binary_to_terminal(given["output"], options, given.get("force", False))
    check_depfile(depfile, given["output"])
    announce_compiling(given["quiet"], options)
    if not numbered and not options.exporter.multi_frame:
        raise click.UsageError(f"{options.exporter.name.upper()} holds one picture: write "
                               "an animation (.apng, .gif) or numbered pictures "
                               "(-o frames/{frame:04d}.png)")
    from vrender.renderer import pipeline
    from vrender.renderer.jobs import animation
    from vrender.renderer.export.output import write_atomic

    scene_obj = load_command_scene(scene, given)
    if views:
        frame_options = animation.view_frames(options, views)
    else:
        frame_options = animation.orbit_frames(
            scene_obj, options, 36 if frames is None else frames,
            1.0 if turns is None else turns, elevation, steady=steady)
    before = dict(pipeline.STAGE_RUNS)
    t_load = time.perf_counter()
    enabled = wanted(given["quiet"])
    if numbered:
        folder = Path(output.format(frame=0)).parent
        if str(folder) and not folder.is_dir():
            folder.mkdir(parents=True, exist_ok=True)
        stats = None
        targets = []
        with progress(len(frame_options), "render orbit", enabled) as bar:
            for k, f in enumerate(frame_options):
                data, s = pipeline.export(scene_obj, f)
                targets.append(output.format(frame=k))
                write_atomic(targets[-1], data)
                stats = stats or s
                bar.advance(1, f"frame {k + 1}")
    else:
        with frame_progress(enabled, len(frame_options), "render orbit"):
            data, stats = pipeline.export_frames(scene_obj, frame_options)
        write_atomic(output, data)
        targets = [output]
    if depfile:
        from vrender.renderer.export import depfile as deps

        deps.write(depfile, targets, deps.inputs(scene_obj, options))
    t_end = time.perf_counter()
    if given["stats"]:
        runs = {k: v - before.get(k, 0) for k, v in pipeline.STAGE_RUNS.items()
                if v - before.get(k, 0)}
        stats["seconds"] = {"startup+load": t_load - t0, **stats["seconds"],
                            "all frames": t_end - t_load, "process": t_end - t0}
        print_stats(stats)
        click.echo(f"  frames {len(frame_options)}; stage runs "
                   + ", ".join(f"{k} {v}" for k, v in runs.items()), err=True)


# ---- render diff -------------------------------------------------------------------------

def diff(expected: str, actual: str, tolerance: dict, diff_image: str | None,
         as_json: bool, quiet: bool) -> int:
    from vrender.renderer.jobs.compare import Tolerance, compare_bytes, png_bytes
    from vrender.renderer.export.output import write_atomic

    data = []
    for p in (expected, actual):
        try:
            data.append(Path(p).read_bytes())
        except OSError as e:
            raise click.UsageError(f"{p}: cannot read ({e.strerror})") from None
    c = compare_bytes(data[0], data[1], Tolerance(**tolerance), want_diff=bool(diff_image))
    if diff_image and c.diff is not None:
        write_atomic(diff_image, png_bytes(c.diff))
    if as_json:
        click.echo(json.dumps({"equal": c.equal, "bad_pixels": c.bad, "pixels": c.pixels,
                               "bad_fraction": c.fraction, "rms": c.rms, "largest": c.worst,
                               "at": list(c.where), "frame": c.frame, "problem": c.problem}))
    elif not quiet:
        verdict = "equal within tolerance" if c.equal else "differ"
        detail = "identical" if c.equal and c.pixels == 0 and not c.problem else c.summary()
        click.echo(f"{expected} {actual}: {verdict}: {detail}")
    if diff_image and c.diff is None and not quiet:
        click.echo(f"render diff: no diff image written: {c.problem}", err=True)
    return 0 if c.equal else 1
