"""render batch (SPEC §8): manifests whose keys are the options' names, outputs equal to
single renders, resumable runs, isolated failures, clean interrupts."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from PIL import Image

from vrender.cli.main import main
from vrender.renderer.jobs.manifest import ManifestError, jobs_of
from vrender.renderer.jobs.state import STATE_NAME

VIEWS = ["isometric", "cabinet", "twopoints", "orthox", "trimetric"]
BACKENDS = ["zbuffer", "depthsort", "bsp"]
RENDER = [sys.executable, "-m", "vrender.cli.main"]


def render(*args, cwd=None, timeout=600):
    """The command as a user runs it, in a process of its own."""
    return subprocess.run(RENDER + [str(a) for a in args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def write_manifest(folder: Path, text: str) -> Path:
    path = folder / "manifest.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def workspace(tmp_path_factory, models):
    """The house and two third-party models (an OBJ with its .mtl and textures, a glTF with
    colours per vertex) x five views x three backends, rendered once by `render batch -j 2`."""
    root = tmp_path_factory.mktemp("batch")
    shutil.copytree(models / "assimp-spider", root / "spider")
    (root / "box").mkdir()
    shutil.copy(models / "khronos-box-vertex-colors" / "BoxVertexColors.glb", root / "box")
    write_manifest(root, f"""
scenes = ["house", "spider/spider.obj", "box/BoxVertexColors.glb"]
views = {json.dumps(VIEWS)}
hsr = {json.dumps(BACKENDS)}
size = "64x48"
output = "out/{{scene}}/{{view}}-{{hsr}}.png"
""")
    first = render("batch", "manifest.toml", "-j", "2", "--report", "first.json", cwd=root)
    assert first.returncode == 0, first.stderr
    return root


def outputs(root: Path) -> dict:
    return {p: p.stat().st_mtime_ns for p in sorted((root / "out").rglob("*.png"))}


def test_outputs_are_byte_identical_to_single_renders(workspace, capfdbinary):
    scenes = {"house": "house", "spider": workspace / "spider" / "spider.obj",
              "BoxVertexColors": workspace / "box" / "BoxVertexColors.glb"}
    single = workspace / "single.png"
    compared = 0
    for label, scene in scenes.items():
        for view in VIEWS:
            for hsr in BACKENDS:
                code = main([str(scene), "--view", view, "--hsr", hsr, "--size", "64x48",
                             "-o", str(single), "--quiet"])
                assert code == 0
                batch = workspace / "out" / label / f"{view}-{hsr}.png"
                assert batch.read_bytes() == single.read_bytes(), batch
                compared += 1
    capfdbinary.readouterr()
    assert compared == 45 == len(outputs(workspace))


def test_each_worker_loads_a_scene_once_and_builds_its_tree_once(workspace):
    report = json.loads((workspace / "first.json").read_text())
    assert report["summary"] == {"done": 45, "skipped": 0, "failed": 0, "not run": 0}
    loads, trees, held = {}, {}, {}
    for job in report["jobs"]:
        key = (job["scene"], job["worker"])
        loads[key] = loads.get(key, 0) + job["scene_loaded"]
        trees[key] = trees.get(key, 0) + job["trees_built"]
        held.setdefault(job["scene"], set()).add(job["worker"])
        assert job["seconds"] > 0 and job["stats"]["stages"]
    assert set(loads.values()) == {1}  # one load per scene and worker
    # the BSP jobs of a scene on a worker share one tree (a worker may hold no BSP job)
    assert set(trees.values()) <= {0, 1} and 1 in set(trees.values())
    assert all(1 <= len(w) <= 2 for w in held.values())  # two workers


def test_a_second_run_skips_everything(workspace):
    before = outputs(workspace)
    again = render("batch", "manifest.toml", "-j", "2", cwd=workspace)
    assert again.returncode == 0, again.stderr
    assert "0 done, 45 skipped, 0 failed" in again.stderr
    assert outputs(workspace) == before


def test_a_touch_that_changes_nothing_redoes_nothing(workspace):
    obj = workspace / "spider" / "spider.obj"
    os.utime(obj, ns=(time.time_ns(), time.time_ns()))
    again = render("batch", "manifest.toml", cwd=workspace)
    assert "0 done, 45 skipped" in again.stderr


def test_changing_one_scene_file_redoes_only_its_jobs(workspace):
    # the .mtl is one of the files the spider was read from: its jobs are redone
    before = outputs(workspace)
    with open(workspace / "spider" / "spider.mtl", "a") as fh:
        fh.write("\n# edited\n")
    again = render("batch", "manifest.toml", "-j", "2", "--report", "again.json",
                   cwd=workspace)
    assert again.returncode == 0, again.stderr
    assert "15 done, 30 skipped, 0 failed" in again.stderr
    report = json.loads((workspace / "again.json").read_text())
    done = {j["scene"] for j in report["jobs"] if j["status"] == "done"}
    assert done == {"spider/spider.obj"}
    after = outputs(workspace)
    changed = {p for p in after if after[p] != before[p]}
    assert changed == {p for p in after if p.parent.name == "spider"}


def test_a_user_edit_of_an_output_is_redone(workspace):
    victim = workspace / "out" / "house" / "cabinet-bsp.png"
    good = victim.read_bytes()
    Image.new("RGB", (64, 48), "red").save(victim)
    again = render("batch", "manifest.toml", cwd=workspace)
    assert "1 done, 44 skipped" in again.stderr
    assert victim.read_bytes() == good


def test_force_redoes_every_job(tmp_path, capfdbinary):
    m = write_manifest(tmp_path, 'scenes = ["house"]\nviews = ["isometric", "orthoy"]\n'
                                 'size = "32x24"\noutput = "{scene}-{view}.png"\n')
    assert main(["batch", str(m), "-j", "1"]) == 0
    assert main(["batch", str(m), "-j", "1", "--force"]) == 0
    err = capfdbinary.readouterr().err.decode()
    assert "2 done, 0 skipped" in err.splitlines()[-1]


def test_a_broken_scene_fails_alone_with_its_reason(tmp_path, capfdbinary):
    (tmp_path / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    m = write_manifest(tmp_path, 'scenes = ["house", "broken.obj", "missing.obj"]\n'
                                 'views = ["isometric", "cabinet"]\nsize = "32x24"\n'
                                 'output = "out/{scene}-{view}.png"\n')
    code = main(["batch", str(m), "-j", "1"])
    err = capfdbinary.readouterr().err.decode()
    assert code == 1
    assert "2 done, 0 skipped, 4 failed" in err
    failures = [line for line in err.splitlines() if line.startswith("  failed:")]
    assert len(failures) == 4
    assert all("broken.obj" in line or "missing.obj: no such file" in line
               for line in failures)
    assert any("broken.obj" in line and "9" in line for line in failures)
    assert sorted(p.name for p in (tmp_path / "out").glob("*.png")) == \
        ["house-cabinet.png", "house-isometric.png"]


def test_unknown_keys_are_refused_naming_the_key(tmp_path, capfdbinary):
    m = write_manifest(tmp_path, 'scenes = ["house"]\nfvo = 30\noutput = "a.png"\n')
    assert main(["batch", str(m)]) == 2
    err = capfdbinary.readouterr().err.decode().strip()
    assert len(err.splitlines()) == 1 and "unknown key 'fvo'" in err


def test_bad_values_are_refused_as_the_command_line_refuses_them(tmp_path, capfdbinary):
    m = write_manifest(tmp_path, 'scenes = ["house"]\nhsr = ["zbuffer", "painter"]\n'
                                 'output = "{hsr}.png"\n')
    assert main(["batch", str(m)]) == 2
    err = capfdbinary.readouterr().err.decode()
    assert "'painter' is not one of 'zbuffer', 'depthsort', 'bsp'" in err
    assert not (tmp_path / "zbuffer.png").exists()


def test_the_product_follows_the_options_declarations():
    jobs = jobs_of({"scenes": ["house", "jewel"], "views": ["isometric", "cabinet"],
                    "hsr": ["zbuffer", "bsp"], "size": [64, 48], "ssaa": [1, 2],
                    "background": [1, 0, 0], "output": "o/{scene}/{view}-{hsr}-{ssaa}.png",
                    "jobs": [{"scenes": "convex1", "shading": "gouraud", "ssaa": 1, "hsr": "bsp",
                              "output": "o/extra/{scene}.{ext}", "format": "webp"}]},
                   Path("/tmp"))
    assert len(jobs) == 2 * 2 * 2 * 2 + 1
    assert {j.options.size for j in jobs} == {(64, 48)}  # [64, 48] is one size, not two
    assert {j.options.background for j in jobs} == {(1.0, 0.0, 0.0, 1.0)}
    extra = jobs[-1]
    assert extra.options.exporter.name == "webp" and extra.output.name == "convex1.webp"
    assert extra.options.shading == "gouraud"
    assert extra.options.ssaa == 1 and extra.relative == "extra/convex1.webp"  # from o/
    assert extra.options.size == (64, 48)  # the top level's options, inherited
    assert jobs[0].relative == "house/isometric-zbuffer-1.png"


def test_two_jobs_writing_one_file_are_refused():
    with pytest.raises(ManifestError, match="the output of two jobs.*differ in hsr"):
        jobs_of({"scenes": ["house"], "hsr": ["zbuffer", "bsp"], "output": "o/{scene}.png"},
                Path("/tmp"))


def test_a_template_field_that_is_no_option_is_refused():
    with pytest.raises(ManifestError, match=r"field \{colour\} is unknown"):
        jobs_of({"scenes": ["house"], "output": "{colour}.png"}, Path("/tmp"))


def test_the_report_has_timings_and_stats(tmp_path, capfdbinary):
    m = write_manifest(tmp_path, 'scenes = ["house"]\nhsr = ["bsp"]\nsize = "32x24"\n'
                                 'output = "h.png"\n')
    assert main(["batch", str(m), "--report", str(tmp_path / "r.json"), "-j", "1"]) == 0
    job, = json.loads((tmp_path / "r.json").read_text())["jobs"]
    assert job["status"] == "done" and job["options"]["hsr"] == "bsp"
    assert job["stats"]["stages"][1] == "bsp" and job["stats"]["seconds"]["total"] > 0
    capfdbinary.readouterr()


def test_an_interrupt_leaves_whole_files_and_a_resumable_state(tmp_path):
    from vrender.renderer.stages.view import STANDARD_VIEWS

    # enough jobs that the batch is still running when three outputs exist, however fast
    # each one is: 5 scenes x 15 views x 3 backends
    views = list(STANDARD_VIEWS)
    total = 5 * len(views) * 3
    write_manifest(tmp_path, f'scenes = ["house", "jewel", "convex1", "convex2", "convex3"]\n'
                             f'views = {json.dumps(views)}\n'
                             f'hsr = ["zbuffer", "bsp", "depthsort"]\n'
                             f'size = "400x300"\noutput = "out/{{scene}}/{{view}}-{{hsr}}.png"\n')
    out = tmp_path / "out"
    # a child of a shell's background job (CI's) starts with SIGINT ignored, and Python then
    # installs no KeyboardInterrupt handler; a terminal's Ctrl-C reaches a foreground job
    proc = subprocess.Popen(RENDER + ["batch", "manifest.toml", "-j", "2"], cwd=tmp_path,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 300
    while time.time() < deadline and len(list(out.rglob("*.png"))) < 3:
        time.sleep(0.02)
    # Ctrl-C: the terminal signals the whole foreground process group
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "not run (interrupted)" in err
    written = sorted(out.rglob("*.png"))
    assert 3 <= len(written) < total
    for p in written:
        with Image.open(p) as im:
            im.load()
            assert im.size == (400, 300)
    leftovers = [p for p in out.rglob("*") if p.is_file() and
                 (p.name.endswith(".part") or p.name.startswith(".") and p.name != STATE_NAME)]
    assert leftovers == []
    json.loads((out / STATE_NAME).read_text())
    # the workers are gone with the batch
    for _ in range(100):
        ps = subprocess.run(["ps", "-o", "pid=,args=", "-g", str(proc.pid)],
                            capture_output=True, text=True)
        if not ps.stdout.strip():
            break
        time.sleep(0.1)
    assert ps.stdout.strip() == ""
    resumed = render("batch", "manifest.toml", "-j", "2", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{total - len(written)} done, {len(written)} skipped" in resumed.stderr


@pytest.mark.parametrize("sub", ["batch", "orbit", "diff"])
def test_every_new_command_has_help(capfdbinary, sub):
    assert main([sub, "--help"]) == 0
    out = capfdbinary.readouterr().out.decode()
    assert f"Usage: render {sub}" in out


def test_the_readme_manifest_reads_as_it_says(tmp_path):
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    example = text.split("# renders.toml\n", 1)[1].split("```", 1)[0]
    jobs = jobs_of(__import__("tomllib").loads(example), tmp_path, "renders.toml")
    assert len(jobs) == 2 * 3 * 2 + 2
    assert jobs[0].output == tmp_path / "out" / "house" / "isometric-zbuffer.png"
    extra = jobs[-2:]
    assert [j.output.name for j in extra] == ["Duck-zbuffer.webp", "Duck-bsp.webp"]
    # the jobs table starts from the top level's options: its size and hsr axis
    assert all(j.options.size == (320, 240) and j.options.shading == "gouraud"
               for j in extra)


class _EndsTheWorker:
    """Options that end the worker process that unpickles them (a job it dies in)."""

    def __reduce__(self):
        return os._exit, (3,)


def test_a_worker_that_dies_in_a_job_fails_that_job_and_the_others_finish():
    from vrender.renderer.options import render_options
    from vrender.renderer.jobs.workers import Task, run_pool

    good = render_options(format="png", size=(64, 48))
    tasks = [Task(i, "house", _EndsTheWorker() if i % 2 else good) for i in range(6)]
    outcomes = {o.index: o for o in run_pool(tasks, 2)}
    assert sorted(outcomes) == list(range(6))
    for i, o in outcomes.items():
        if i % 2:
            assert o.data is None and "worker process died (exit status 3)" in o.error
        else:
            assert o.error is None and o.data[:8] == b"\x89PNG\r\n\x1a\n"
