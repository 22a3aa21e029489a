"""What a new user met scripting the renderer: the golden folder of --check, the size of its
report, suggestions for typos, outputs that are folders, terminals, full disks or links, the
JPEG refusal, the API's names, the orbit's progress, warmup's count, and BSP's early refusal
of a convex surface too large for it."""
from __future__ import annotations

import os
import pty
import re
import select
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import vrender
from vrender.renderer.options import render_options

RENDER = [sys.executable, "-m", "vrender.cli.main"]


def render(*args, cwd=None, **kw):
    return subprocess.run(RENDER + [str(a) for a in args], cwd=cwd, capture_output=True,
                          text=True, timeout=300, **kw)


def on_a_terminal(*args, cwd=None) -> tuple[int, bytes, str]:
    """Run the command with its standard output and error on a pseudo-terminal; its exit
    status, what reached the terminal, and nothing else."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(RENDER + [str(a) for a in args], cwd=cwd, stdout=slave,
                            stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    out = b""
    while True:
        ready, _, _ = select.select([master], [], [], 120)
        if not ready:
            proc.kill()
            break
        try:
            chunk = os.read(master, 65536)
        except OSError:  # the other end closed
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    return proc.wait(60), out, out.decode("latin-1")


# ---- render batch --check ----------------------------------------------------------------

def project(root: Path, scenes=("house",), views=("isometric",), size="64x48") -> Path:
    folder = root / "project"
    folder.mkdir()
    (folder / "m.toml").write_text(f"scenes = {list(scenes)!r}\nviews = {list(views)!r}\n"
                                   f'size = "{size}"\noutput = "out/{{scene}}/{{view}}.png"\n'
                                   .replace("'", '"'))
    return folder


def test_a_relative_golden_folder_is_the_manifest_s_and_a_missing_golden_names_it(tmp_path):
    folder = project(tmp_path, views=("isometric", "cabinet"))
    assert render("batch", "m.toml", "-j", "1", "--check", "golden", "--update",
                  cwd=folder).returncode == 0
    assert (folder / "golden" / "house" / "cabinet.png").is_file()
    # from another folder: the goldens are found beside the manifest, as the outputs are
    done = render("batch", "project/m.toml", "-j", "1", "--check", "golden", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "2 of 2 equal to their goldens" in done.stderr
    (folder / "golden" / "house" / "cabinet.png").unlink()
    done = render("batch", "project/m.toml", "-j", "1", "--check", "golden", cwd=tmp_path)
    assert done.returncode == 1
    line = next(ln for ln in done.stderr.splitlines() if "missing" in ln)
    assert f"in {folder / 'golden'}" in line and "house/cabinet.png" in line


def test_a_manifest_kept_among_its_goldens(tmp_path):
    """golden/manifest.toml --check golden, from the folder above: the goldens are the
    current folder's golden/ when the manifest's folder has no golden/ of its own."""
    (tmp_path / "golden").mkdir()
    (tmp_path / "golden" / "manifest.toml").write_text(
        'scenes = ["house"]\nsize = "32x24"\noutput = "../out/{scene}.png"\n')
    assert render("batch", "golden/manifest.toml", "-j", "1", cwd=tmp_path).returncode == 0
    shutil.copy(tmp_path / "out" / "house.png", tmp_path / "golden" / "house.png")
    done = render("batch", "golden/manifest.toml", "-j", "1", "--check", "golden", cwd=tmp_path)
    assert done.returncode == 0 and "1 of 1 equal" in done.stderr, done.stderr
    assert not (tmp_path / "golden" / "golden").exists()


def test_the_check_report_embeds_the_failures_only(tmp_path):
    views = ("onepoint", "twopoints", "threepoints", "orthox", "orthoy", "orthoz", "isometric",
             "dimetric", "trimetric", "centralCavalier", "leftCavalier", "rightCavalier",
             "cabinet", "xCavalier")
    folder = project(tmp_path, views=views, size="320x240")
    assert render("batch", "m.toml", "-j", "2", "--check", "golden", "--update",
                  cwd=folder).returncode == 0
    done = render("batch", "m.toml", "-j", "1", "--check", "golden", cwd=folder)
    assert done.returncode == 0, done.stderr
    page = (folder / "m-check.html").read_text()
    # 14 passing pictures: a thumbnail and links each, not the pictures themselves
    assert len(page.encode()) < 120_000, len(page.encode())
    assert page.count('<tr class="pass">') == 14
    assert page.count('href="golden/house/') == 14 and page.count('href="out/house/') >= 14
    # one that differs: its expected, actual and difference pictures in the page
    shutil.copy(folder / "golden" / "house" / "isometric.png",
                folder / "golden" / "house" / "cabinet.png")
    assert render("batch", "m.toml", "-j", "1", "--check", "golden",
                  cwd=folder).returncode == 1
    page = (folder / "m-check.html").read_text()
    failed = page.split('<tr class="fail">')[1].split("</tr>")[0]
    assert "house/cabinet.png" in failed and failed.count("data:image/png;base64,") == 3
    assert (folder / "m-check-diffs" / "house" / "cabinet.png.diff.png").is_file()


def test_a_manifest_s_tolerances_and_scene_folders(tmp_path):
    folder = project(tmp_path)
    models = tmp_path / "models"
    models.mkdir()
    (models / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (folder / "m.toml").write_text('scene_dirs = ["../models"]\nscenes = ["tri.obj"]\n'
                                   'size = "64x48"\noutput = "out/{scene}.png"\n'
                                   "[check]\nmax_rms = 255\nmax_bad_fraction = 1\n")
    assert render("batch", "m.toml", "-j", "1", "--check", "golden", "--update",
                  cwd=folder).returncode == 0
    golden = folder / "golden" / "tri.png"
    Image.fromarray(255 - np.asarray(Image.open(golden))[..., :3]).save(golden)
    # the manifest's tolerances let the inverted picture pass; the command line's win
    assert render("batch", "m.toml", "-j", "1", "--check", "golden", cwd=folder).returncode == 0
    assert render("batch", "m.toml", "-j", "1", "--check", "golden", "--max-rms", "1",
                  cwd=folder).returncode == 1
    (folder / "m.toml").write_text('scenes = ["house"]\noutput = "o/{scene}.png"\n'
                                   "[check]\nmax_rsm = 2\n")
    done = render("batch", "m.toml", cwd=folder)
    assert done.returncode == 2 and "did you mean 'max_rms'" in done.stderr


# ---- suggestions ---------------------------------------------------------------------------

def test_a_mistyped_subcommand_gets_a_suggestion(tmp_path):
    done = render("vews", cwd=tmp_path)
    assert done.returncode == 2
    assert "did you mean 'render views'" in done.stderr and "-o" not in done.stderr
    # a scene is still a scene: a built-in name, or a file of that name
    assert render("house", "-o", "h.png", "--size", "16x12", cwd=tmp_path).returncode == 0


def test_a_mistyped_manifest_key_gets_a_suggestion(tmp_path):
    (tmp_path / "m.toml").write_text('scenes = ["house"]\nveiws = ["isometric"]\n'
                                     'output = "o/{scene}.png"\n')
    done = render("batch", "m.toml", cwd=tmp_path)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "unknown key 'veiws' (did you mean 'views'?)" in done.stderr


# ---- outputs ----------------------------------------------------------------------------

def test_an_output_that_is_a_folder_is_named_so(tmp_path):
    (tmp_path / "pictures").mkdir()
    done = render("house", "-o", "pictures", cwd=tmp_path)
    assert done.returncode == 2 and "-o pictures: is a folder" in done.stderr


def test_a_binary_format_to_a_terminal_is_refused_unless_forced(tmp_path):
    code, _, text = on_a_terminal("house", "--size", "16x12", "--format", "png", "-o", "-")
    assert code == 2 and "refusing to write PNG (binary) to a terminal" in text
    assert "--force" in text
    code, raw, _ = on_a_terminal("house", "--size", "16x12", "--format", "png", "-o", "-",
                                 "--force")
    assert code == 0 and b"PNG" in raw[:16]
    code, raw, _ = on_a_terminal("house", "--size", "16x12", "--format", "svg", "-o", "-")
    assert code == 0 and b"<svg" in raw


def test_a_full_disk_is_one_line_and_exit_1():
    with open("/dev/full", "wb") as full:
        done = subprocess.run(RENDER + ["house", "--size", "16x12", "--format", "png", "-o",
                                        "-"], stdout=full, stderr=subprocess.PIPE, text=True,
                              timeout=300)
    assert done.returncode == 1
    assert done.stderr.strip() == ("render: error: standard output: cannot write (No space "
                                   "left on device)")
    done = render("house", "--size", "16x12", "-o", "/dev/full", "--format", "png")
    assert done.returncode == 1 and "No space left on device" in done.stderr
    assert Path("/dev/full").is_char_device()


def test_an_output_that_is_a_link_is_written_through_it(tmp_path):
    (tmp_path / "real").mkdir()
    (tmp_path / "real" / "picture.png").write_bytes(b"old")
    link = tmp_path / "latest.png"
    link.symlink_to(Path("real") / "picture.png")
    assert render("house", "--size", "16x12", "-o", link).returncode == 0
    assert link.is_symlink()
    assert (tmp_path / "real" / "picture.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_jpeg_refusal_names_only_the_flags_given():
    with pytest.raises(vrender.OptionError) as e:
        render_options(format="jpeg", background="transparent")
    assert "--transparent" not in str(e.value) and "--background" in str(e.value)
    with pytest.raises(vrender.OptionError) as e:
        render_options(format="jpeg", transparent=True)
    assert "drop --transparent" in str(e.value) and "--background" not in str(e.value)


def test_the_api_takes_the_command_line_s_names():
    light = "point location=7,5,12 color=red"
    a = vrender.render("house", size="40x30", light=light)
    b = vrender.render("house", size="40x30", lights=[light])
    assert np.array_equal(a, b)
    assert not np.array_equal(a, vrender.render("house", size="40x30"))
    with pytest.raises(vrender.OptionError, match="give light or lights, not both"):
        vrender.render("house", light=light, lights=[light])


# ---- progress and counts --------------------------------------------------------------------

def test_the_orbit_progress_bar_counts_frames(tmp_path):
    code, _, text = on_a_terminal("orbit", "house", "--frames", "5", "--size", "32x24",
                                  "-o", tmp_path / "o.gif")
    assert code == 0, text
    counts = set(re.findall(r"\b\d+/(\d+)\b", text))
    assert counts == {"5"}, text


def test_warmup_counts_what_its_renders_reach_not_what_the_cache_holds(monkeypatch):
    from vrender.renderer.jobs import warmup

    # a kernel compiled into its caller: found whether the caller was compiled here (the
    # callee compiled with it) or loaded from the cache (the callee untouched)
    vrender.render("house", size="16x12", hsr="bsp")
    called = warmup.called_here()
    assert "renderer.hsr.bsp._build" in called
    reached = warmup.reached(called)
    assert {"renderer.kernels.arrays.grow",
            "renderer.kernels.geometry.split_by_plane"} <= reached
    # the count does not depend on what the cache holds
    counts = []
    for cached in (0, 1):
        monkeypatch.setattr(warmup, "cached_signatures", lambda d, c=cached: c)
        counts.append([f"{k.module}.{k.name}" for k in warmup.unreached(called)])
    assert counts[0] == counts[1] and counts[0]


def test_bsp_refuses_a_large_convex_surface_early_by_a_count():
    """A 1.3M-triangle sphere: its BSP tree is a chain of n^2 / 2 steps; the build says so
    after a few dozen nodes, before a tenth of a per cent of its limit, with the same counts
    on every run."""
    import trimesh

    from vrender.renderer.errors import WorkLimitError
    from vrender.renderer.hsr.bsp import limits

    sphere = vrender.load(trimesh.creation.icosphere(subdivisions=8))
    n = sphere.n_faces
    assert n == 1_310_720
    messages = []
    for _ in range(2):
        with pytest.raises(WorkLimitError) as e:
            vrender.render(sphere.replace(), hsr="bsp", size="32x24")
        messages.append(str(e.value))
    assert messages[0] == messages[1]
    done, estimate, limit = (int(x.replace(",", "")) for x in re.search(
        r"after ([\d,]+) steps.*about ([\d,]+) steps \(limit ([\d,]+)\)", messages[0]).groups())
    assert limit == limits(n)[0]
    assert done < limit / 50
    assert abs(estimate - n * n / 2) < 0.02 * n * n / 2
    assert "convex surface" in messages[0] and "--hsr zbuffer" in messages[0]
