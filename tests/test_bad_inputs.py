"""Bad input through the real `render` command (SPEC §2, §8): the corpus under bad_inputs/.

Every case of bad_inputs/expected.toml gets its exit status and exactly one line on stderr
naming the problem, no traceback, no output file, and an existing output left as it was. A
render that goes on after a warning writes only warning lines ('render: warning: ...'). With
--debug the traceback is shown.
"""
from __future__ import annotations

import http.server
import json
import os
import subprocess
import sys
import threading
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

CORPUS = Path(__file__).resolve().parent / "bad_inputs"
RENDER = Path(sys.executable).with_name("render")
CASES = tomllib.loads((CORPUS / "expected.toml").read_text())["case"]
SCENE_EXTENSIONS = {".obj", ".gltf", ".glb", ".ply", ".stl", ".off", ".xyz", ""}
PRECIOUS = b"an earlier render, which a failed one must not touch"


def case_id(case) -> str:
    words = case.get("argv") or [case["input"], *case.get("args", [])]
    return " ".join(w.replace("{out}", "OUT").replace("{tmp}", "TMP") for w in words)


def command(case, out: Path, tmp: Path) -> list[str]:
    if "argv" in case:
        argv = [w.replace("{out}", str(out)).replace("{tmp}", str(tmp)) for w in case["argv"]]
    else:
        argv = [case["input"], "--size", "40x30", *case.get("args", []), "-o", str(out)]
    return [str(RENDER), *argv]


def run_case(case, folder: Path, existing: bytes | None, *extra):
    """Run one case in its own output folder; the outcome and what the folder holds after."""
    folder.mkdir(parents=True)
    tmp = folder / "tmp"
    tmp.mkdir()
    out = folder / "out.png"
    if existing is not None:
        out.write_bytes(existing)
    cmd = command(case, out, tmp) + list(extra)
    p = subprocess.run(cmd, cwd=CORPUS, capture_output=True, timeout=300,
                       env=dict(os.environ, COLUMNS="200"))
    left = sorted(str(f.relative_to(folder)) for f in folder.rglob("*"))
    return {"code": p.returncode, "stderr": p.stderr.decode(errors="replace"),
            "stdout": p.stdout, "left": left,
            "out": out.read_bytes() if out.is_file() else None}


def sample_of_each_kind() -> list[int]:
    """The first case of each kind of input (folder of the corpus, or option), and every
    case that renders after a warning."""
    seen, chosen = set(), []
    for i, case in enumerate(CASES):
        kind = (case.get("input") or "argv").split("/")[0]
        if kind not in seen or case["code"] == 0:
            seen.add(kind)
            chosen.append(i)
    return chosen


FRESH = sample_of_each_kind()


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """Every case with an earlier output in place, and a sample of them into an empty
    folder, over a few processes at once (each one a cold start of `render`)."""
    root = tmp_path_factory.mktemp("bad")
    jobs = {}
    with ThreadPoolExecutor(max_workers=3) as pool:
        for i, case in enumerate(CASES):
            jobs[i, "existing"] = pool.submit(run_case, case, root / f"{i}-existing", PRECIOUS)
            if i in FRESH:
                jobs[i, "fresh"] = pool.submit(run_case, case, root / f"{i}-fresh", None)
    return {key: job.result() for key, job in jobs.items()}


def error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.strip()
            and not ln.startswith("render: warning:")]


def warning_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("render: warning:")]


@pytest.mark.parametrize("index", range(len(CASES)), ids=[case_id(c) for c in CASES])
def test_each_bad_input_gets_its_exit_status_and_one_line(outcomes, index):
    case = CASES[index]
    got = outcomes[index, "existing"]
    err = got["stderr"]
    assert "Traceback" not in err
    assert got["code"] == case["code"], err
    if case["code"] == 0:
        assert error_lines(err) == [], err
        assert any(case["message"] in ln for ln in warning_lines(err)), err
        return
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err  # not even a warning beside the error
    line = lines[0]
    assert case["message"] in line
    prefix = "render: usage error: " if case["code"] == 2 else "render: error: "
    assert line.startswith(prefix), line
    named = case.get("names") or (case.get("input") if "/" in case.get("input", "") else None)
    if named:
        assert named in line


@pytest.mark.parametrize("index", range(len(CASES)), ids=[case_id(c) for c in CASES])
def test_a_failed_render_leaves_the_earlier_output_untouched_and_nothing_else(outcomes, index):
    case = CASES[index]
    got = outcomes[index, "existing"]
    if case["code"] == 0:
        # the render went on: the output was replaced whole, by a PNG
        assert got["out"][:8] == b"\x89PNG\r\n\x1a\n"
    else:
        assert got["out"] == PRECIOUS
    assert [f for f in got["left"] if f != "tmp"] == ["out.png"]


@pytest.mark.parametrize("index", FRESH, ids=[case_id(CASES[i]) for i in FRESH])
def test_a_failed_render_writes_no_file(outcomes, index):
    case = CASES[index]
    got = outcomes[index, "fresh"]
    assert got["code"] == case["code"], got["stderr"]
    expected = ["out.png"] if case["code"] == 0 else []
    assert [f for f in got["left"] if f != "tmp"] == expected
    assert got["stdout"] == b"" or case["code"] == 0


# a few bad inputs of each kind, with --debug
DEBUG_CASES = ["obj/nan.obj", "glb/declared-length-bomb.glb", "gltf/buffer-url.gltf",
               "stl/count-bomb.stl", "misc/no-such-file.obj"]


@pytest.mark.parametrize("name", DEBUG_CASES)
def test_debug_shows_the_traceback_of_the_error(tmp_path, name):
    case = next(c for c in CASES if c.get("input") == name)
    got = run_case(case, tmp_path / "run", PRECIOUS, "--debug")
    err = got["stderr"]
    assert got["code"] == 1
    assert "Traceback (most recent call last)" in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("vrender.renderer.errors.SceneError: ") and case["message"] in last
    assert got["out"] == PRECIOUS


def test_every_corpus_file_has_an_expectation_and_the_script_remakes_it(tmp_path):
    """The committed files are exactly what make_corpus.py writes, and each scene file of
    the corpus is a case (companions such as .bin, .mtl and .png are not)."""
    sys.path.insert(0, str(CORPUS))
    try:
        import make_corpus
    finally:
        sys.path.remove(str(CORPUS))
    make_corpus.main(tmp_path)
    made = {str(p.relative_to(tmp_path)): p.read_bytes()
            for p in tmp_path.rglob("*") if p.is_file()}
    committed = {str(p.relative_to(CORPUS)): p.read_bytes()
                 for folder in make_corpus.FOLDERS for p in (CORPUS / folder).rglob("*")
                 if p.is_file()}
    assert made == committed, "run tests/bad_inputs/make_corpus.py to regenerate the corpus"
    inputs = {c.get("input") for c in CASES}
    scenes = {name for name in made if Path(name).suffix in SCENE_EXTENSIONS
              and not name.endswith(".keep")}
    assert scenes <= inputs, sorted(scenes - inputs)
    missing = {i for i in inputs if i and "/" in i and i not in made
               and not (CORPUS / i).exists()}
    assert missing == {"misc/no-such-file.obj"}


class _Recorder(http.server.BaseHTTPRequestHandler):
    requests: list = []

    def do_GET(self):  # noqa: N802 - the name http.server calls
        self.requests.append(self.path)
        self.send_response(404)
        self.end_headers()

    def log_message(self, *args):
        pass


def test_a_buffer_url_is_refused_without_any_request(tmp_path):
    """A glTF naming its buffer by URL fails before anything is fetched: a server on the
    named port hears nothing."""
    server = http.server.HTTPServer(("127.0.0.1", 0), _Recorder)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        doc = json.loads((CORPUS / "gltf" / "buffer-url.gltf").read_text())
        url = f"http://127.0.0.1:{server.server_port}/triangle.bin"
        doc["buffers"][0]["uri"] = url
        scene = tmp_path / "remote.gltf"
        scene.write_text(json.dumps(doc))
        p = subprocess.run([str(RENDER), str(scene), "-o", str(tmp_path / "out.png")],
                           capture_output=True, timeout=300)
    finally:
        server.shutdown()
        server.server_close()
    assert p.returncode == 1
    assert "URLs are not fetched" in p.stderr.decode()
    assert _Recorder.requests == []
    assert not (tmp_path / "out.png").exists()


def test_an_absurd_size_is_refused_before_anything_is_allocated(tmp_path):
    """The refusal says how much memory the frame buffers would take (hundreds of GiB),
    and the process never grows beyond an ordinary start."""
    # Linux folds a parent's resident size at fork into its child's peak, which survives the
    # exec: the render is started from a small launcher, not from this (large) test process
    launcher = ("import os, subprocess, sys\n"
                "p = subprocess.Popen(sys.argv[1:], stderr=subprocess.PIPE)\n"
                "err = p.stderr.read()\n"
                "_, status, usage = os.wait4(p.pid, 0)\n"
                "sys.stderr.buffer.write(err)\n"
                "print(os.waitstatus_to_exitcode(status), usage.ru_maxrss)\n")
    run = subprocess.run([sys.executable, "-c", launcher, str(RENDER), "house", "--size",
                          "100000x100000", "-o", str(tmp_path / "big.png")],
                         capture_output=True, text=True, timeout=300)
    err = run.stderr
    returncode, maxrss = (int(v) for v in run.stdout.split())
    assert returncode == 1
    assert "would need about 335.3 GiB of frame buffers" in err
    assert maxrss * 1024 < 400 * 2 ** 20  # Linux reports KiB
    assert list(tmp_path.iterdir()) == []
