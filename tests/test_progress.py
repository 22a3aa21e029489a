"""Progress bars (SPEC §8): on standard error when it is a terminal, never in a pipe or a log,
never with --quiet."""
from __future__ import annotations

import os
import re
import subprocess
import sys

RENDER = [sys.executable, "-m", "vrender.cli.main"]
FULL_BAR = re.compile(r"\[#{20,}\]")
MANIFEST = ('scenes = ["house", "jewel"]\nviews = ["isometric", "cabinet", "orthox"]\n'
            'size = "48x36"\noutput = "out/{scene}-{view}.png"\n')


def on_a_terminal(args, cwd) -> tuple[int, str]:
    """Run the command with standard error on a pseudo-terminal; what the terminal shows."""
    main, sub = os.openpty()
    proc = subprocess.Popen(RENDER + [str(a) for a in args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=sub, stdin=subprocess.DEVNULL)
    os.close(sub)
    shown = b""
    while True:
        try:
            chunk = os.read(main, 4096)
        except OSError:  # the other end closed
            break
        if not chunk:
            break
        shown += chunk
    os.close(main)
    proc.communicate(timeout=300)
    return proc.returncode, shown.decode(errors="replace")


def test_a_batch_shows_a_bar_on_a_terminal(tmp_path):
    (tmp_path / "m.toml").write_text(MANIFEST)
    code, shown = on_a_terminal(["batch", "m.toml", "-j", "1"], tmp_path)
    assert code == 0
    assert "render batch" in shown and "6/6" in shown and FULL_BAR.search(shown)
    assert "6 done" in shown


def test_no_bar_in_a_pipe(tmp_path):
    (tmp_path / "m.toml").write_text(MANIFEST)
    done = subprocess.run(RENDER + ["batch", "m.toml", "-j", "1"], cwd=tmp_path,
                          capture_output=True, text=True)
    assert done.returncode == 0
    assert done.stderr.splitlines() == [done.stderr.strip()]  # the summary line alone
    assert done.stderr.startswith("render batch: 6 done") and "[" not in done.stderr


def test_no_bar_with_quiet(tmp_path):
    (tmp_path / "m.toml").write_text(MANIFEST)
    code, shown = on_a_terminal(["batch", "m.toml", "-j", "1", "--quiet"], tmp_path)
    assert code == 0 and "[" not in shown and "6/6" not in shown


def test_an_orbit_shows_its_frames_on_a_terminal(tmp_path):
    code, shown = on_a_terminal(["orbit", "house", "--frames", "4", "--size", "48x36",
                                 "-o", "o.gif"], tmp_path)
    assert code == 0 and "render orbit" in shown and FULL_BAR.search(shown)


def test_a_large_render_shows_its_stages_and_a_quick_one_shows_none(tmp_path, models):
    bunny = models / "stanford-bunny" / "stanford-bunny.obj"
    code, shown = on_a_terminal([bunny, "--hsr", "bsp", "--size", "1600x1200",
                                 "-o", "b.png"], tmp_path)
    assert code == 0 and "rendering" in shown and FULL_BAR.search(shown)
    code, shown = on_a_terminal(["house", "--size", "48x36", "-o", "h.png"], tmp_path)
    assert code == 0 and shown == ""
