"""Nothing lost (SPEC §2): the picture goes to a temporary file beside the target and is
renamed over it; an interrupted or failing run leaves no partial file and leaves an earlier
output exactly as it was.

The interrupt tests run the real command line (``vrender.cli.main.main``) in a child process
in which one function is wrapped so that the run stops at a known point and says so by
creating a marker file: in the middle of the pipeline (the rasteriser), or while writing,
after the new picture is complete but before it gets a name (``os.fsync``). The signal then
arrives exactly there, every time.
"""
from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vrender.cli.main import main
from vrender.renderer.export.output import write_atomic

RENDER = Path(sys.executable).with_name("render")
EARLIER = b"an earlier render that must survive"

PAUSING_RENDER = r"""
import os, sys, time

marker, where = sys.argv[1], sys.argv[2]

def pause():
    open(marker, "w").close()
    time.sleep(300)

if where == "raster":
    import vrender.renderer.stages.raster as stage
    rasterize = stage.rasterize
    def paused(*args, **kwargs):
        pause()
        return rasterize(*args, **kwargs)
    stage.rasterize = paused
elif where == "write":
    fsync = os.fsync
    def paused(fd):
        fsync(fd)
        pause()
    os.fsync = paused

from vrender.cli.main import main
sys.exit(main(sys.argv[3:]))
"""


def default_sigint():
    # a child of a shell's background job starts with SIGINT ignored, and Python then
    # installs no KeyboardInterrupt handler; a terminal's Ctrl-C reaches a foreground job
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_paused(tmp_path, where, out):
    marker = tmp_path / "paused"
    cmd = [sys.executable, "-c", PAUSING_RENDER, str(marker), where,
           "house", "--size", "160x120", "-o", str(out)]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         preexec_fn=default_sigint)
    deadline = time.monotonic() + 300
    while not marker.exists():
        if p.poll() is not None:
            pytest.fail(f"the render ended before pausing: {p.stderr.read().decode()}")
        if time.monotonic() > deadline:
            p.kill()
            pytest.fail("the render never reached the pause")
        time.sleep(0.02)
    return p


def files_beside(out: Path) -> list[str]:
    return sorted(os.listdir(out.parent))


@pytest.mark.parametrize("where", ["raster", "write"])
@pytest.mark.parametrize("signum, status, word", [(signal.SIGINT, 130, "interrupted"),
                                                 (signal.SIGTERM, 143, "terminated")])
def test_an_interrupted_render_leaves_the_earlier_output_whole_and_no_partial_file(
        tmp_path, where, signum, status, word):
    folder = tmp_path / "out"
    folder.mkdir()
    out = folder / "picture.png"
    out.write_bytes(EARLIER)
    p = start_paused(tmp_path, where, out)
    if where == "write":
        # the moment that matters: the new picture is complete, in a file without a name
        assert files_beside(out) == ["picture.png"]
    p.send_signal(signum)
    _, err = p.communicate(timeout=120)
    err = err.decode()
    assert p.returncode == status, err
    assert err.strip() == f"render: {word}"
    assert out.read_bytes() == EARLIER
    assert files_beside(out) == ["picture.png"]


@pytest.mark.parametrize("where", ["raster", "write"])
def test_a_killed_render_leaves_nothing_behind(tmp_path, where):
    """SIGKILL cannot be caught, so nothing can be cleaned up: the picture is written to a
    file without a name (O_TMPFILE), which the kernel drops with the process."""
    folder = tmp_path / "out"
    folder.mkdir()
    out = folder / "picture.png"
    out.write_bytes(EARLIER)
    p = start_paused(tmp_path, where, out)
    p.kill()
    p.communicate(timeout=120)
    assert p.returncode == -signal.SIGKILL
    assert out.read_bytes() == EARLIER
    assert files_beside(out) == ["picture.png"]


def test_where_unnamed_files_are_not_supported_a_named_one_is_used(tmp_path, monkeypatch):
    out = tmp_path / "picture.png"
    out.write_bytes(EARLIER)
    real_open = os.open

    def no_tmpfile(path, flags, *args):
        if (flags & os.O_TMPFILE) == os.O_TMPFILE:
            raise OSError(errno.EOPNOTSUPP, os.strerror(errno.EOPNOTSUPP))
        return real_open(path, flags, *args)

    monkeypatch.setattr(os, "open", no_tmpfile)
    seen = []
    real_replace = os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: (seen.append(Path(a).name),
                                                     real_replace(a, b)))
    write_atomic(out, b"new picture")
    assert out.read_bytes() == b"new picture"
    assert len(seen) == 1 and seen[0].startswith(".picture.png.") and seen[0].endswith(".part")
    assert os.listdir(tmp_path) == ["picture.png"]
    assert (out.stat().st_mode & 0o777) == 0o666 & ~current_umask()


def current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_new_picture_gets_ordinary_permissions(tmp_path):
    out = tmp_path / "picture.png"
    write_atomic(out, b"new picture")
    assert (out.stat().st_mode & 0o777) == 0o666 & ~current_umask()


def test_a_render_stopped_at_a_random_moment_leaves_one_whole_file_or_the_old_one(tmp_path):
    """No hooks: a large render of the real command, terminated soon after it starts;
    whatever it was doing, the target is the earlier file or a complete new PNG."""
    out = tmp_path / "big.png"
    out.write_bytes(EARLIER)
    p = subprocess.Popen([str(RENDER), "house", "--size", "4000x3000", "-o", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    time.sleep(1.0)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=300)
    # a machine busy enough that the signal comes before the command has set its handler
    # up ends it there, by the signal's default action (-15): the earlier file is untouched
    assert p.returncode in (0, 143, -signal.SIGTERM), err.decode()
    data = out.read_bytes()
    assert data == EARLIER or (p.returncode == 0 and data[:8] == b"\x89PNG\r\n\x1a\n")
    assert sorted(os.listdir(tmp_path)) == ["big.png"]


def test_a_failed_write_removes_its_temporary_file(tmp_path, monkeypatch, capfd):
    """The disk fills up while the picture is written: one line, exit 1, nothing left."""
    out = tmp_path / "picture.png"
    out.write_bytes(EARLIER)

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    code = main(["house", "--size", "40x30", "-o", str(out)])
    err = capfd.readouterr().err
    assert code == 1
    assert err.strip() == f"render: error: {out}: cannot write (No space left on device)"
    assert out.read_bytes() == EARLIER
    assert os.listdir(tmp_path) == ["picture.png"]


def test_an_unexpected_exception_mid_way_leaves_the_earlier_output(tmp_path, monkeypatch,
                                                                     capfd):
    """A bug in a stage after the picture is made: one line naming it, exit 1."""
    from vrender.renderer.export import png

    def broken(*args, **kwargs):
        raise RuntimeError("the encoder broke")

    monkeypatch.setattr(png, "encode", broken)
    out = tmp_path / "picture.png"
    out.write_bytes(EARLIER)
    code = main(["house", "--size", "40x30", "-o", str(out)])
    err = capfd.readouterr().err
    assert code == 1
    assert err.strip() == ("render: internal error: RuntimeError: the encoder broke "
                           "(run with --debug for details)")
    assert out.read_bytes() == EARLIER
    assert os.listdir(tmp_path) == ["picture.png"]


def test_a_new_output_gets_the_permissions_of_an_ordinary_new_file(tmp_path):
    # the temporary file is made private (0600); the renamed result must not stay so
    out = tmp_path / "picture.png"
    old = os.umask(0o022)
    try:
        assert main(["house", "--size", "40x30", "-o", str(out)]) == 0
    finally:
        os.umask(old)
    assert out.stat().st_mode & 0o777 == 0o644
