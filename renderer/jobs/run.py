"""A batch from its jobs to its files: skip what is up to date, run the rest (here, on local
workers or on a Dask cluster), write each output as it comes, record what it was made from.

Only this process writes: each output atomically (``output.write_atomic``), the state after
each output at most once a second and at the end, also after an interrupt. A job that fails
is reported with its reason and the others go on.
"""
from __future__ import annotations

import hashlib
import time
import warnings
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..errors import RenderError
from .manifest import Job
from .state import BatchState
from .workers import Outcome, Task, run_dask, run_here, run_pool

#: the least time between two writes of the state file while a batch runs
STATE_SAVE_SECONDS = 1.0

DONE, SKIPPED, FAILED, NOT_RUN = "done", "skipped", "failed", "not run"


@dataclass
class JobRecord:
    """How one job went: status (done, skipped, failed, not run), the reason of a failure,
    the seconds it took in its worker, the render's stats, the worker, whether the worker
    loaded the scene for this job and how many BSP trees it built for it."""

    job: Job
    status: str = NOT_RUN
    error: str | None = None
    seconds: float = 0.0
    stats: dict = field(default_factory=dict)
    worker: str = ""
    loaded: bool = False
    trees_built: int = 0


@dataclass
class BatchResult:
    records: list
    seconds: float
    interrupted: bool = False

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.records)

    @property
    def failed(self) -> list:
        return [r for r in self.records if r.status == FAILED]


def run_batch(jobs: list[Job], workers: int = 1, scheduler: str | None = None,
              force: bool = False, progress: Callable[[JobRecord], None] | None = None
              ) -> BatchResult:
    """Run the jobs that are not up to date (all of them with ``force``); ``workers``
    local processes (1: this one) or the Dask cluster at ``scheduler``. ``progress`` is
    called once per job as it is settled, skipped ones first."""
    t0 = time.perf_counter()
    state = BatchState.for_jobs(jobs)
    records = {j.index: JobRecord(j) for j in jobs}
    todo = []
    for j in jobs:
        if not force and state.up_to_date(j):
            records[j.index].status = SKIPPED
            if j.depfile is not None and not j.depfile.is_file():
                try:
                    _write_depfile(j, state.inputs(j))
                except RenderError as e:
                    records[j.index].status, records[j.index].error = FAILED, str(e)
            if progress:
                progress(records[j.index])
        else:
            todo.append(j)
    tasks = [Task(j.index, j.source, j.options) for j in todo]
    if not tasks:
        runner = _nothing()
    elif scheduler:
        runner = run_dask(tasks, scheduler)
    elif workers > 1 and len(tasks) > 1:
        runner = run_pool(tasks, workers)
    else:
        runner = run_here(tasks)
    saved = time.perf_counter()
    interrupted = False
    shown: set = set()
    try:
        with closing(runner):
            for outcome in runner:
                for message in outcome.warnings:
                    if message not in shown:
                        shown.add(message)
                        warnings.warn(message, stacklevel=1)
                record = records[outcome.index]
                _settle(record, outcome, state)
                if progress:
                    progress(record)
                if time.perf_counter() - saved > STATE_SAVE_SECONDS:
                    _keep(state)
                    saved = time.perf_counter()
    except KeyboardInterrupt:
        interrupted = True
    finally:
        _keep(state)
    return BatchResult([records[j.index] for j in jobs], time.perf_counter() - t0,
                       interrupted)


def _keep(state: BatchState) -> None:
    """Write the state; a folder that cannot hold it costs the next run its skips, not this
    run its outputs."""
    try:
        state.save()
    except RenderError as e:
        warnings.warn(f"cannot keep the batch's state ({e}): the next run redoes every job")


def _nothing():
    yield from ()


def beside(output, data) -> dict:
    """{path relative to the output's folder: sha256} of the files written beside an
    output (a 3D scene's texture folder), for the batch's state."""
    from ..export.output import WithFolder, folder_beside

    if not isinstance(data, WithFolder):
        return {}
    folder = folder_beside(output).name
    return {f"{folder}/{name}": hashlib.sha256(content).hexdigest()
            for name, content in sorted(data.files.items())}


def _settle(record: JobRecord, outcome: Outcome, state: BatchState) -> None:
    from ..export.output import write_atomic

    record.seconds, record.stats, record.worker = outcome.seconds, outcome.stats, \
        outcome.worker
    record.loaded, record.trees_built = outcome.loaded, outcome.trees_built
    if not outcome.ok:
        record.status, record.error = FAILED, outcome.error
        return
    job = record.job
    try:
        Path(job.output).parent.mkdir(parents=True, exist_ok=True)
        written = write_atomic(job.output, outcome.data)
    except (RenderError, OSError) as e:
        record.status, record.error = FAILED, str(e) if isinstance(e, RenderError) else \
            f"{job.output}: cannot write ({e.strerror})"
        return
    state.record(job, outcome.inputs, written, beside(job.output, outcome.data))
    if job.depfile is not None:
        try:
            _write_depfile(job, outcome.inputs)
        except (RenderError, OSError) as e:
            record.status, record.error = FAILED, str(e) if isinstance(e, RenderError) else \
                f"{job.depfile}: cannot write ({e.strerror})"
            return
    record.status = DONE


def _write_depfile(job: Job, inputs) -> None:
    """The job's make depfile, after its output: the files its scene was read from (those
    the loader opened) and its view and light files."""
    from ..export import depfile

    Path(job.depfile).parent.mkdir(parents=True, exist_ok=True)
    depfile.write(job.depfile, [depfile.shown(job.output)],
                  [depfile.shown(p) for p in inputs] + depfile.inputs(None, job.options))


def report(result: BatchResult, manifest: str) -> dict:
    """The JSON report of a batch: per job its output, scene, options, status, reason,
    seconds and stats; the totals."""
    jobs = []
    for r in result.records:
        j = r.job
        jobs.append({"index": j.index, "output": str(j.output), "scene": j.scene,
                     "fields": j.fields, "options": j.options.as_dict(),
                     "status": r.status, "error": r.error, "seconds": r.seconds,
                     "worker": r.worker, "scene_loaded": r.loaded,
                     "trees_built": r.trees_built, "stats": r.stats})
    return {"manifest": manifest, "seconds": result.seconds, "interrupted": result.interrupted,
            "summary": {s: result.count(s) for s in (DONE, SKIPPED, FAILED, NOT_RUN)},
            "jobs": jobs}
