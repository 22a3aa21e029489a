"""Progress bars on standard error (click's), only when it is a terminal and not --quiet:
a log, a pipe or a CI job sees nothing of them.
"""
from __future__ import annotations

import sys
import time
from contextlib import contextmanager

import click

#: a bar appears only once the work has run this long (quick work shows none); batches and
#: orbits are long by nature and show theirs at once
SINGLE_RENDER_DELAY = 0.5


def wanted(quiet: bool) -> bool:
    """Whether a bar may be drawn: standard error is a terminal and --quiet is not given."""
    stream = sys.stderr
    return not quiet and hasattr(stream, "isatty") and stream.isatty()


class Progress:
    """A bar of ``total`` steps drawn once ``delay`` seconds have passed (never when not
    ``enabled``); ``advance`` moves it, ``label`` names the current step."""

    def __init__(self, total: int, label: str, enabled: bool, delay: float = 0.0):
        self.total, self.label, self.enabled, self.delay = total, label, enabled, delay
        self.done = 0
        self.start = time.perf_counter()
        self.bar = None
        self.current = ""

    def advance(self, steps: int = 1, item: str | None = None) -> None:
        self.done += steps
        if item is not None:
            self.current = item
        if not self.enabled:
            return
        if self.bar is None:
            if time.perf_counter() - self.start < self.delay:
                return
            self.bar = click.progressbar(length=self.total, label=self.label,
                                         file=sys.stderr, show_pos=True,
                                         item_show_func=lambda _: self.current or None)
            self.bar.__enter__()
            self.bar.update(self.done, self.current)
            return
        self.bar.update(steps, self.current)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None


@contextmanager
def progress(total: int, label: str, enabled: bool, delay: float = 0.0):
    bar = Progress(total, label, enabled, delay)
    try:
        yield bar
    finally:
        bar.close()


@contextmanager
def stage_progress(enabled: bool, frames: int = 1, label: str = "rendering",
                   delay: float = SINGLE_RENDER_DELAY):
    """A bar over the pipeline's stages of ``frames`` renders, fed by the pipeline's stage
    hook; it appears only when the work lasts longer than ``delay``."""
    bar = Progress(0, label, enabled, delay)

    def on_stage(work, stage):
        names = work.stats.get("stages", [])
        if not bar.total:
            bar.total = len(names) * frames
        bar.advance(1, stage.name)

    with _fed_by_stages(bar, enabled, on_stage):
        yield bar


@contextmanager
def frame_progress(enabled: bool, frames: int, label: str):
    """A bar of ``frames`` steps, one per frame the pipeline finishes (its last stage),
    however many stages each frame runs."""
    bar = Progress(frames, label, enabled)
    done = [0]

    def on_stage(work, stage):
        names = work.stats.get("stages", [])
        if names and stage.name == names[-1]:
            done[0] += 1
            bar.advance(1, f"frame {done[0]}")

    with _fed_by_stages(bar, enabled, on_stage):
        yield bar


@contextmanager
def _fed_by_stages(bar: Progress, enabled: bool, on_stage):
    """``bar`` fed by ``on_stage(work, stage)`` from the pipeline's stage hook while the
    block runs (when ``enabled``), and closed at its end."""
    from vrender.renderer import pipeline

    if enabled:
        pipeline.STAGE_HOOKS.append(on_stage)
    try:
        yield
    finally:
        if enabled:
            pipeline.STAGE_HOOKS.remove(on_stage)
        bar.close()
