"""Golden-image regressions for users: `render diff` and `render batch --check`."""
from __future__ import annotations

import html.parser
import io
import json

import numpy as np
import pytest
from PIL import Image

from vrender.cli.main import main
from vrender.renderer.jobs.compare import Tolerance, compare_pictures


def picture(colour=(200, 200, 200), size=(40, 30)):
    a = np.zeros((size[1], size[0], 4), np.uint8)
    a[...] = colour + (255,)
    return a


def save(a, path):
    Image.fromarray(a).save(path)
    return path


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out.decode(), err.decode()


def test_equal_within_tolerance_passes():
    a = picture()
    b = a.copy()
    b[::2, :, 0] += 1  # half the pixels off by one level: rounding, not a change
    b[0, :5, 1] += 2  # a few by the channel tolerance
    c = compare_pictures(a, b)
    assert c.equal and c.bad == 0 and c.worst == 2


def test_one_wrong_face_fails_however_small_the_rms():
    a = picture(size=(200, 200))
    b = a.copy()
    b[:10, :10] = (0, 0, 0, 255)  # 100 of 40,000 pixels: 0.25 %
    c = compare_pictures(a, b)
    assert not c.equal and c.bad == 100 and c.worst == 200 and c.where == (0, 0)
    assert compare_pictures(a, b, Tolerance(max_bad_fraction=0.003, max_rms=20)).equal


def test_many_slightly_wrong_pixels_fail_on_rms():
    a = picture()
    b = a.copy()
    b[..., 1] += 3
    c = compare_pictures(a, b, Tolerance(channel_tol=2, max_bad_fraction=1.0, max_rms=1.0))
    assert not c.equal and c.rms == pytest.approx(3.0)


def test_diff_exit_codes(tmp_path, capfdbinary):
    a = save(picture(), tmp_path / "a.png")
    b = picture()
    b[5:15, 5:15] = (255, 0, 0, 255)
    b = save(b, tmp_path / "b.png")
    code, out, _ = run(capfdbinary, "diff", a, a)
    assert code == 0 and "equal" in out
    code, out, _ = run(capfdbinary, "diff", a, b, "--diff-image", tmp_path / "d.png")
    assert code == 1 and "100/1200 pixels differ by more than 2" in out
    code, _, err = run(capfdbinary, "diff", a, tmp_path / "none.png")
    assert code == 2 and "none.png: cannot read" in err
    code, _, err = run(capfdbinary, "diff", a)
    assert code == 2


def test_diff_tolerances_are_options(tmp_path, capfdbinary):
    a = save(picture(), tmp_path / "a.png")
    b = picture()
    b[0, 0] = (0, 0, 0, 255)
    b = save(b, tmp_path / "b.png")
    assert run(capfdbinary, "diff", a, b)[0] == 1
    assert run(capfdbinary, "diff", a, b, "--max-bad-fraction", "0.001",
               "--max-rms", "10")[0] == 0
    code, out, _ = run(capfdbinary, "diff", a, b, "--json")
    report = json.loads(out)
    assert code == 1 and report["bad_pixels"] == 1 and report["at"] == [0, 0]


def test_the_diff_image_shows_where_pictures_differ(tmp_path, capfdbinary):
    a = save(picture(), tmp_path / "a.png")
    b = picture()
    b[5:15, 5:15] = (255, 0, 0, 255)
    b = save(b, tmp_path / "b.png")
    run(capfdbinary, "diff", a, b, "--diff-image", tmp_path / "d.png")
    d = np.asarray(Image.open(tmp_path / "d.png").convert("RGB"))
    bad = np.all(d == (255, 0, 255), axis=2)
    assert bad[5:15, 5:15].all() and bad.sum() == 100


def test_sizes_that_differ_are_a_difference(tmp_path, capfdbinary):
    a = save(picture(size=(40, 30)), tmp_path / "a.png")
    b = save(picture(size=(30, 40)), tmp_path / "b.png")
    code, out, _ = run(capfdbinary, "diff", a, b)
    assert code == 1 and "size 30x40, expected 40x30" in out


def test_animations_are_compared_frame_by_frame(tmp_path, capfdbinary):
    scene = "house"
    a, b = tmp_path / "a.apng", tmp_path / "b.apng"
    assert run(capfdbinary, "orbit", scene, "--frames", "3", "--size", "40x30", "-o", a)[0] == 0
    assert run(capfdbinary, "orbit", scene, "--frames", "3", "--size", "40x30",
               "--elevation", "60", "-o", b)[0] == 0
    assert run(capfdbinary, "diff", a, a)[0] == 0
    code, out, _ = run(capfdbinary, "diff", a, b)
    assert code == 1 and "frame" in out


class Rows(html.parser.HTMLParser):
    """The rows of the report's table: their cells' text and pictures."""

    def __init__(self):
        super().__init__()
        self.rows, self.row = [], None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "tr":
            self.row = {"class": attrs.get("class"), "text": "", "images": []}
            self.rows.append(self.row)
        elif tag == "img" and self.row is not None:
            self.row["images"].append(attrs["alt"])
            data = attrs["src"].split(",", 1)[1]
            import base64

            Image.open(io.BytesIO(base64.b64decode(data))).load()  # a real picture

    def handle_data(self, data):
        if self.row is not None:
            self.row["text"] += data


@pytest.fixture
def checked(tmp_path, capfdbinary):
    m = tmp_path / "m.toml"
    m.write_text('scenes = ["house", "jewel"]\nviews = ["isometric", "cabinet"]\n'
                 'size = "48x36"\noutput = "out/{scene}/{view}.png"\n')
    golden = tmp_path / "golden"
    code, _, err = run(capfdbinary, "batch", m, "-j", "1", "--check", golden)
    assert code == 1 and "missing: house/isometric.png" in err
    code, _, err = run(capfdbinary, "batch", m, "-j", "1", "--check", golden, "--update")
    assert code == 0
    assert sorted(str(p.relative_to(golden)) for p in golden.rglob("*.png")) == [
        "house/cabinet.png", "house/isometric.png", "jewel/cabinet.png", "jewel/isometric.png"]
    return m, golden


def test_check_passes_when_the_pictures_equal_their_goldens(checked, capfdbinary):
    m, golden = checked
    code, _, err = run(capfdbinary, "batch", m, "--check", golden)
    assert code == 0 and "4 of 4 equal to their goldens" in err


def test_check_fails_on_a_changed_picture_and_the_report_names_it(checked, capfdbinary):
    m, golden = checked
    changed = golden / "jewel" / "cabinet.png"
    a = np.asarray(Image.open(changed).convert("RGBA")).copy()
    a[10:20, 10:20] = (255, 0, 0, 255)
    save(a, changed)
    code, _, err = run(capfdbinary, "batch", m, "--check", golden)
    assert code == 1
    assert "differs: jewel/cabinet.png: 100/1728 pixels" in err
    page = m.parent / "m-check.html"
    parser = Rows()
    parser.feed(page.read_text())
    body = [r for r in parser.rows if r["class"]]
    assert [r["class"] for r in body] == ["fail", "pass", "pass", "pass"]  # worst first
    assert "jewel/cabinet.png" in body[0]["text"] and "FAIL" in body[0]["text"]
    assert body[0]["images"] == ["expected", "actual", "diff"]
    code, _, _ = run(capfdbinary, "batch", m, "--check", golden, "--update")
    assert code == 0
    assert run(capfdbinary, "batch", m, "--check", golden)[0] == 0


def test_update_needs_check(tmp_path, capfdbinary):
    m = tmp_path / "m.toml"
    m.write_text('scenes = ["house"]\noutput = "a.png"\n')
    code, _, err = run(capfdbinary, "batch", m, "--update")
    assert code == 2 and "--update rewrites the goldens of --check" in err


def test_tolerances_without_check_are_refused(tmp_path, capfdbinary):
    m = tmp_path / "m.toml"
    m.write_text('scenes = ["house"]\noutput = "a.png"\n')
    code, _, err = run(capfdbinary, "batch", m, "--max-rms", "3")
    assert code == 2 and "belong to --check" in err
