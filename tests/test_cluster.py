"""render batch --scheduler: the same jobs on a real Dask distributed cluster (a scheduler and
two worker processes started here, on the loopback address), the same bytes as a local run,
outputs written by the client, a lost worker's jobs run again elsewhere."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import distributed  # the test extra installs it, as the cluster extra does
import pytest

RENDER = [sys.executable, "-m", "vrender.cli.main"]
DASK = str(Path(sys.executable).with_name("dask"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """`dask scheduler` and `dask worker --nworkers 2` as a user would start them."""
    logs = tmp_path_factory.mktemp("dask")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=open(logs / "scheduler.log", "w"), env=env,
                              start_new_session=True)]
    procs.append(subprocess.Popen([DASK, "worker", address, "--nworkers", "2", "--nthreads",
                                   "1", "--host", "127.0.0.1", "--no-dashboard"],
                                  stdout=subprocess.DEVNULL,
                                  stderr=open(logs / "worker.log", "w"), env=env,
                                  start_new_session=True))
    try:
        with distributed.Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def make_batch(folder: Path, models: Path) -> Path:
    folder.mkdir()
    (folder / "manifest.toml").write_text(f"""
scenes = ["house", "{models / 'assimp-spider' / 'spider.obj'}",
          "{models / 'khronos-box-vertex-colors' / 'BoxVertexColors.glb'}", "broken.obj"]
views = ["isometric", "cabinet", "twopoints", "orthoy"]
hsr = ["zbuffer", "bsp"]
size = "64x48"
output = "out/{{scene}}/{{view}}-{{hsr}}.png"
""")
    (folder / "broken.obj").write_text("v 0 0 0\nf 1 2 3\n")
    return folder


def pictures(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted((folder / "out").rglob("*.png"))}


def test_the_cluster_gives_the_bytes_of_a_local_run(cluster, tmp_path, models):
    local = make_batch(tmp_path / "local", models)
    remote = make_batch(tmp_path / "remote", models)
    a = subprocess.run(RENDER + ["batch", "manifest.toml", "-j", "2"], cwd=local,
                       capture_output=True, text=True, timeout=600)
    b = subprocess.run(RENDER + ["batch", "manifest.toml", "--scheduler", cluster,
                                 "--report", "report.json"], cwd=remote,
                       capture_output=True, text=True, timeout=600)
    assert a.returncode == b.returncode == 1  # the broken scene, alone
    assert "24 done, 0 skipped, 8 failed" in a.stderr
    assert "24 done, 0 skipped, 8 failed" in b.stderr, b.stderr
    assert len(pictures(local)) == 24 and pictures(local) == pictures(remote)
    jobs = json.loads((remote / "report.json").read_text())["jobs"]
    ran_on = {j["worker"] for j in jobs if j["status"] == "done"}
    assert len(ran_on) == 2  # both worker processes took jobs
    assert all(j["error"].startswith(str(remote / "broken.obj")) for j in jobs
               if j["status"] == "failed")
    # the client keeps the state: a second run asks nothing of the cluster
    c = subprocess.run(RENDER + ["batch", "manifest.toml", "--scheduler", cluster],
                       cwd=remote, capture_output=True, text=True, timeout=600)
    assert "0 done, 24 skipped, 8 failed" in c.stderr


def test_a_lost_worker_costs_no_output(cluster, tmp_path, models):
    remote = make_batch(tmp_path / "remote", models)
    (remote / "manifest.toml").write_text(f"""
scenes = ["house", "jewel", "{models / 'assimp-spider' / 'spider.obj'}"]
views = ["isometric", "cabinet", "twopoints", "orthoy", "orthox", "dimetric"]
hsr = ["zbuffer", "bsp"]
size = "200x150"
output = "out/{{scene}}/{{view}}-{{hsr}}.png"
""")
    proc = subprocess.Popen(RENDER + ["batch", "manifest.toml", "--scheduler", cluster],
                            cwd=remote, stderr=subprocess.PIPE, text=True)
    with distributed.Client(cluster, timeout=60) as client:
        deadline = time.time() + 300
        while time.time() < deadline and not list((remote / "out").rglob("*.png")):
            time.sleep(0.05)
        # a worker process dies in the middle of the batch; its nanny starts another
        pid = next(iter(client.run(os.getpid).values()))
        os.kill(pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=600)
        client.wait_for_workers(2, timeout=120)
    assert proc.returncode == 0, err
    assert "36 done, 0 skipped, 0 failed" in err
    local = make_batch(tmp_path / "local", models)
    (local / "manifest.toml").write_text((remote / "manifest.toml").read_text())
    subprocess.run(RENDER + ["batch", "manifest.toml", "-j", "1"], cwd=local, check=True,
                   capture_output=True, timeout=600)
    assert pictures(local) == pictures(remote)
