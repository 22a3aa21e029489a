"""Running the jobs of a batch: in this process, in a pool of local worker processes, or on a
Dask distributed cluster. Every way gives the same bytes: a job is ``pipeline.export`` of its
scene and options, the function a single ``render`` runs.

Workers never write files. They send the encoded output back and the process that runs the
batch writes it (atomically, ``output.write_atomic``), so an interrupted batch leaves only
whole files and no shared file system is needed.

A scene is loaded once per worker and kept (with what its cache holds: normals, bounds, the
BSP tree of §10.3.3) for all the jobs of that scene the worker is given. The local pool hands
a worker jobs of the scene it already holds while there are any, and otherwise of the scene
with the most jobs left per worker on it; Dask places the jobs where their scene already is.
"""
from __future__ import annotations

import os
import pickle
import signal
import time
import traceback
import warnings
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from typing import Callable, Iterator

from ..errors import RenderError

#: scenes a worker keeps loaded at once (the least recently used one goes first)
SCENES_KEPT = 2


@dataclass
class Task:
    """What a worker needs for one job: its index, what to load, the options (a checked
    RenderOptions, pickled as it is)."""

    index: int
    source: str
    options: object


@dataclass
class Outcome:
    """What comes back from one job: the bytes, or the one-line reason it failed; the
    stats of the render, the seconds it took in the worker, the digests of the files the
    scene was read from, which worker ran it, the warnings it gave, whether the worker
    loaded the scene for it and how many BSP trees it built."""

    index: int
    data: bytes | None = None
    error: str | None = None
    stats: dict = field(default_factory=dict)
    seconds: float = 0.0
    inputs: dict = field(default_factory=dict)
    worker: str = ""
    warnings: list = field(default_factory=list)
    loaded: bool = False
    trees_built: int = 0

    @property
    def ok(self) -> bool:
        return self.error is None


def reason(e: BaseException) -> str:
    """The one line a job's failure is reported with (what the ``render`` command prints)."""
    if isinstance(e, MemoryError):
        return "out of memory; try a smaller --size or --ssaa, or a smaller scene"
    if isinstance(e, RenderError):
        return str(e)
    first = str(e).splitlines()[0] if str(e) else ""
    return f"internal error: {type(e).__name__}: {first}"


class SceneKeeper:
    """The scenes a worker holds, by (source, hsr_budget): a tree built under one budget is
    not reused by a job with a smaller one, which must fail as it would alone."""

    def __init__(self, kept: int = SCENES_KEPT):
        self.kept = kept
        self.scenes: OrderedDict = OrderedDict()
        self.loaded = False  # whether the last get loaded its scene

    def get(self, source: str, options, loader: Callable | None = None):
        from .state import load_recorded

        key = (source, options.hsr_budget)
        self.loaded = key not in self.scenes
        if not self.loaded:
            self.scenes.move_to_end(key)
        else:
            try:
                value = (loader or load_recorded)(source)
            except Exception as e:  # noqa: BLE001 - a broken scene fails its jobs, alone
                value = e
            self.scenes[key] = value
            while len(self.scenes) > self.kept:
                self.scenes.popitem(last=False)
        value = self.scenes[key]
        if isinstance(value, Exception):
            raise value
        return value


def run_task(task: Task, keeper: SceneKeeper) -> Outcome:
    """One job in this process: the scene from the keeper, then ``pipeline.export``."""
    from ..pipeline import STAGE_RUNS, export

    t = time.perf_counter()
    out = Outcome(task.index, worker=f"pid {os.getpid()}")
    trees = STAGE_RUNS["bsp build"]
    # warnings travel with the outcome: the batch's process shows them (or not, --quiet)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene, out.inputs = keeper.get(task.source, task.options)
            out.data, out.stats = export(scene, task.options)
        except Exception as e:  # noqa: BLE001 - isolated: the batch goes on
            out.error = reason(e)
            if os.environ.get("VRENDER_DEBUG"):
                out.error += "\n" + traceback.format_exc()
    out.warnings = [str(w.message) for w in caught]
    out.loaded, out.trees_built = keeper.loaded, STAGE_RUNS["bsp build"] - trees
    out.seconds = time.perf_counter() - t
    return out


# ---- in this process ---------------------------------------------------------------------

def run_here(tasks: list[Task]) -> Iterator[Outcome]:
    """The jobs one after the other in this process (``-j 1``)."""
    keeper = SceneKeeper()
    for task in tasks:
        yield run_task(task, keeper)


# ---- a pool of local worker processes ------------------------------------------------------

def _worker_main(conn, threads: int) -> None:
    """A worker process: jobs in, outcomes out, until it is sent None."""
    # the batch's process decides what an interrupt stops; a worker just gets ended
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from ..runtime.tune import tune_process

    tune_process()
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    from .. import pipeline  # noqa: F401 - the imports paid once, before the first job

    keeper = SceneKeeper()
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        conn.send(run_task(task, keeper))


class _Worker:
    def __init__(self, context, threads: int):
        parent, child = context.Pipe()
        self.conn = parent
        self.process = context.Process(target=_worker_main, args=(child, threads),
                                       daemon=True)
        self.process.start()
        child.close()
        self.task: Task | None = None
        self.scene: str | None = None


def run_pool(tasks: list[Task], workers: int) -> Iterator[Outcome]:
    """The jobs on ``workers`` local processes, scene-affine (see the module's docstring).
    Outcomes come in the order the jobs finish. Closing the iterator (an interrupt) ends
    the workers at once."""
    import multiprocessing
    from multiprocessing.connection import wait

    context = multiprocessing.get_context("spawn")
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)
    threads = max(1, cores // workers)
    pending: dict[str, deque] = {}
    for task in tasks:
        pending.setdefault(task.source, deque()).append(task)
    pool = [_Worker(context, threads) for _ in range(min(workers, len(tasks)))]
    left = len(tasks)

    def next_task(w: _Worker) -> Task | None:
        if w.scene in pending and pending[w.scene]:
            queue = pending[w.scene]
        else:
            on = {}
            for other in pool:
                if other.task is not None:
                    on[other.scene] = on.get(other.scene, 0) + 1
            open_ = [(len(q) / (on.get(s, 0) + 1), s) for s, q in pending.items() if q]
            if not open_:
                return None
            w.scene = max(open_, key=lambda x: (x[0], x[1]))[1]
            queue = pending[w.scene]
        return queue.popleft()

    def feed(w: _Worker) -> None:
        w.task = next_task(w)
        if w.task is not None:
            w.conn.send(w.task)

    try:
        for w in pool:
            feed(w)
        while left:
            busy = {w.conn: w for w in pool if w.task is not None}
            gone = {w.process.sentinel: w for w in pool if w.task is not None}
            ready = wait(list(busy) + list(gone))
            for r in ready:
                w = busy.get(r) or gone.get(r)
                if w is None or w.task is None:
                    continue
                try:
                    outcome = w.conn.recv() if r in busy else None
                except (EOFError, OSError):
                    outcome = None
                if outcome is None:
                    # the worker died in the job (killed, out of memory): that job fails,
                    # a new worker takes the dead one's place
                    w.process.join(1)
                    code = w.process.exitcode
                    outcome = Outcome(w.task.index, error=f"the worker process died "
                                      f"(exit status {code}) in this job")
                    # its pipe and its sentinel may both be ready in this round: the job
                    # is counted once
                    w.task = None
                    pool[pool.index(w)] = w = _Worker(context, threads)
                left -= 1
                yield outcome
                feed(w)
    finally:
        for w in pool:
            if w.process.is_alive():
                try:
                    if w.task is None:
                        w.conn.send(None)
                except OSError:
                    pass
        for w in pool:
            if w.task is not None and w.process.is_alive():
                w.process.terminate()
            w.process.join(5)
            if w.process.is_alive():
                w.process.kill()


# ---- a Dask distributed cluster ------------------------------------------------------------

def scene_from_bytes(payload: bytes):
    """A Dask task: the scene the client pickled. Being a task and not scattered data,
    Dask can run it again on another worker when the one holding the scene is lost."""
    return pickle.loads(payload)


def render_remote(scene, options, scene_key: str) -> Outcome:
    """A job on a Dask worker: the scene (the result of ``scene_from_bytes``, computed
    once per worker or copied from another), the encoded output back to the client."""
    from ..runtime.tune import tune_process

    tune_process()
    def held(_source):
        # a tree built under one budget is not reused by a job with a smaller one
        return (scene if options.hsr_budget == 1.0 else scene.replace()), {}

    return run_task(Task(-1, scene_key, options), _KeeperFor(_worker_scenes(), held))


class _KeeperFor:
    """A SceneKeeper that loads with a given function."""

    def __init__(self, keeper: SceneKeeper, loader):
        self.keeper, self.loader = keeper, loader

    def get(self, source, options):
        return self.keeper.get(source, options, self.loader)

    @property
    def loaded(self) -> bool:
        return self.keeper.loaded


_REMOTE: list = []


def _worker_scenes() -> SceneKeeper:
    if not _REMOTE:
        _REMOTE.append(SceneKeeper())
    return _REMOTE[0]


def _digest(data: bytes) -> str:
    import hashlib

    return hashlib.sha256(data).hexdigest()


def run_dask(tasks: list[Task], scheduler: str, connect_timeout: float = 20.0
             ) -> Iterator[Outcome]:
    """The jobs on the Dask cluster at ``scheduler`` (``tcp://host:8786``). Each scene is
    loaded here once and pickled into a task of its own, which Dask runs (or copies) once
    per worker that needs it; each job is a task depending on it, which Dask runs again
    elsewhere when its worker is lost. Closing the iterator cancels what has not run."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise RenderError("--scheduler needs the dask and distributed packages: "
                          "pip install 'vrender[cluster]'") from None
    from .state import load_recorded

    try:
        client = Client(scheduler, timeout=connect_timeout, set_as_default=False)
    except (OSError, TimeoutError) as e:
        raise RenderError(f"cannot reach the Dask scheduler at {scheduler} ({e})") from None
    futures = {}
    try:
        by_scene: dict[str, list[Task]] = {}
        for task in tasks:
            by_scene.setdefault(task.source, []).append(task)
        for source, group in by_scene.items():
            try:
                scene, inputs = load_recorded(source)
            except Exception as e:  # noqa: BLE001 - a broken scene fails its jobs, alone
                for task in group:
                    yield Outcome(task.index, error=reason(e), worker="client")
                continue
            payload = pickle.dumps(scene.replace(), protocol=pickle.HIGHEST_PROTOCOL)
            scene_key = f"vrender-scene-{_digest(payload)}"
            with warnings.catch_warnings():
                # the scene rides in its task on purpose (see above): not a mistake to warn of
                warnings.filterwarnings("ignore", message=".*[Ll]arge object")
                shared = client.submit(scene_from_bytes, payload, key=scene_key)
            for task in group:
                f = client.submit(render_remote, shared, task.options, scene_key,
                                  pure=False, retries=2,
                                  key=f"vrender-job-{task.index}-{os.getpid()}")
                futures[f] = (task, inputs)
        for f in as_completed(list(futures), loop=client.loop):
            task, inputs = futures.pop(f)
            try:
                outcome = f.result()
            except Exception as e:  # noqa: BLE001 - lost too often, or a failed task
                outcome = Outcome(-1, error=f"the cluster could not run this job "
                                            f"({type(e).__name__}: {e})")
            outcome.index, outcome.inputs = task.index, inputs
            outcome.worker = outcome.worker or "dask"
            yield outcome
    finally:
        if futures:
            client.cancel(list(futures))
        client.close()
