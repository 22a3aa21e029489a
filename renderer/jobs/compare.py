"""Golden-image comparisons for users: ``render diff`` and ``render batch --check``.

Pictures are compared decoded, never as file bytes: with delta the largest difference over
R, G, B and A of a pixel (0..255), a pixel is bad when delta > ``channel_tol``, and two
pictures are equal within tolerance when at most ``max_bad_fraction`` of the pixels are bad
and the RMS of delta is at most ``max_rms`` (the policy of the project's own goldens, which
``tests/test_golden.py`` applies). Animations are compared frame by frame, the worst frame
counting. Files Pillow cannot decode (vector and 3D formats) must be equal byte for byte.
"""
from __future__ import annotations

import base64
import difflib
import html
import io
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import RenderError

if TYPE_CHECKING:  # numpy is imported where pictures are compared: `render --help` needs none
    import numpy as np

#: a channel may move this many levels: rounding in encoders and decoders, not a change
CHANNEL_TOL = 2
#: a picture may have this share of bad pixels: a few edge pixels of one tie, not a face
MAX_BAD_FRACTION = 0.001
#: RMS of delta over the picture, in levels: many slightly wrong pixels add up
MAX_RMS = 1.0
#: how much a difference is magnified in a diff image
DIFF_GAIN = 10


@dataclass(frozen=True)
class Tolerance:
    channel_tol: int = CHANNEL_TOL
    max_bad_fraction: float = MAX_BAD_FRACTION
    max_rms: float = MAX_RMS

    @classmethod
    def of(cls, values: dict) -> "Tolerance":
        """The tolerances ``values`` gives (by name; the defaults for the others), checked as
        ``render diff`` checks its options: ValueError naming the first bad one."""
        names = tuple(f for f in cls.__dataclass_fields__)
        for key, v in values.items():
            if key not in names:
                close = difflib.get_close_matches(key, names, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise ValueError(f"unknown tolerance '{key}'{hint}; the tolerances are "
                                 f"{', '.join(names)}")
            ok = not isinstance(v, bool) and isinstance(v, (int, float)) and v >= 0
            if key == "channel_tol":
                ok = ok and isinstance(v, int) and v <= 255
            elif key == "max_bad_fraction":
                ok = ok and v <= 1
            if not ok:
                limits = {"channel_tol": "a whole number of levels, 0 to 255",
                          "max_bad_fraction": "a share from 0 to 1",
                          "max_rms": "a number of levels, at least 0"}[key]
                raise ValueError(f"{key} = {v!r} is not {limits}")
        return cls(**values)


@dataclass
class Comparison:
    """How ACTUAL differs from EXPECTED. equal : within tolerance. bad / pixels : bad and all
    pixels of the worst frame; rms, worst (largest delta) and where (x, y) it is; frame : the
    worst frame's index, frames : how many; problem : why no pixels could be compared
    (sizes, frame counts, bytes), else None. diff : (H, W, 3) uint8 diff image of the worst
    frame, or None."""

    equal: bool
    bad: int = 0
    pixels: int = 0
    rms: float = 0.0
    worst: int = 0
    where: tuple = (0, 0)
    frame: int = 0
    frames: int = 1
    problem: str | None = None
    diff: np.ndarray | None = None
    tolerance: Tolerance = Tolerance()

    @property
    def fraction(self) -> float:
        return self.bad / self.pixels if self.pixels else (0.0 if self.equal else 1.0)

    @property
    def badness(self) -> tuple:
        """Sorts comparisons worst first: no comparison possible, then by bad share, RMS."""
        return (self.problem is not None and not self.equal, self.fraction, self.rms)

    def summary(self) -> str:
        if self.problem:
            return self.problem
        t = self.tolerance
        frame = f"frame {self.frame} of {self.frames}: " if self.frames > 1 else ""
        return (f"{frame}{self.bad}/{self.pixels} pixels differ by more than {t.channel_tol} "
                f"({self.fraction:.3%}, max {t.max_bad_fraction:.3%}), rms {self.rms:.3f} "
                f"(max {t.max_rms:g}), largest difference {self.worst} at "
                f"(x={self.where[0]}, y={self.where[1]})")


def decode(data: bytes) -> list[np.ndarray] | None:
    """The frames of a picture file as (H, W, 4) uint8 RGBA arrays, or None when Pillow
    cannot decode it."""
    import numpy as np

    from PIL import Image, UnidentifiedImageError

    try:
        image = Image.open(io.BytesIO(data))
        frames = []
        for i in range(getattr(image, "n_frames", 1)):
            image.seek(i)
            frames.append(np.asarray(image.convert("RGBA")))
        return frames
    except (UnidentifiedImageError, OSError, ValueError, EOFError):
        return None


def compare_bytes(expected: bytes, actual: bytes, tol: Tolerance = Tolerance(),
                  want_diff: bool = False) -> Comparison:
    """Compare two files' contents as pictures (bytes when they are not pictures)."""
    if expected == actual and not want_diff:
        return Comparison(True, tolerance=tol)
    a, b = decode(expected), decode(actual)
    if (a is None or b is None) and expected == actual:
        return Comparison(True, tolerance=tol)
    if a is None or b is None:
        if a is None and b is None:
            return Comparison(False, problem="the files differ (not pictures: compared as "
                                             "bytes)", tolerance=tol)
        return Comparison(False, problem="one file is a picture, the other not", tolerance=tol)
    if len(a) != len(b):
        return Comparison(False, problem=f"{len(b)} frames, expected {len(a)}", tolerance=tol)
    worst = None
    for i, (e, x) in enumerate(zip(a, b)):
        c = compare_pictures(e, x, tol, want_diff)
        c.frame = i
        if worst is None or c.badness > worst.badness:
            worst = c
    equal = all(compare_pictures(e, x, tol).equal for e, x in zip(a, b)) if len(a) > 1 \
        else worst.equal
    worst.equal, worst.frames = equal, len(a)
    return worst


def compare_pictures(expected: np.ndarray, actual: np.ndarray, tol: Tolerance = Tolerance(),
                     want_diff: bool = False) -> Comparison:
    """Compare two (H, W, 4) uint8 pictures under ``tol``."""
    import numpy as np

    if expected.shape != actual.shape:
        return Comparison(False, problem=f"size {actual.shape[1]}x{actual.shape[0]}, "
                                         f"expected {expected.shape[1]}x{expected.shape[0]}",
                          tolerance=tol)
    delta = np.abs(actual.astype(np.int16) - expected.astype(np.int16)).max(axis=2)
    bad = delta > tol.channel_tol
    n_bad = int(bad.sum())
    rms = float(np.sqrt(np.mean(delta.astype(np.float64) ** 2)))
    y, x = np.unravel_index(int(np.argmax(delta)), delta.shape)
    equal = n_bad <= tol.max_bad_fraction * delta.size and rms <= tol.max_rms
    return Comparison(equal, n_bad, int(delta.size), rms, int(delta.max()), (int(x), int(y)),
                      diff=diff_picture(expected, delta, tol.channel_tol) if want_diff
                      else None, tolerance=tol)


def diff_picture(expected: np.ndarray, delta: np.ndarray, channel_tol: int) -> np.ndarray:
    """(H, W, 3) uint8: |delta| x DIFF_GAIN over a dimmed copy of the expected picture,
    bad pixels in magenta."""
    import numpy as np

    base = expected[..., :3].astype(np.float64) * 0.3 + 255 * 0.7 * 0.3
    out = np.clip(base + np.minimum(delta * DIFF_GAIN, 255)[..., None], 0, 255)
    out = out.astype(np.uint8)
    out[delta > channel_tol] = (255, 0, 255)
    return out


def png_bytes(rgb: np.ndarray) -> bytes:
    import numpy as np

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buf, format="PNG")
    return buf.getvalue()


def read(path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as e:
        raise RenderError(f"{path}: cannot read ({e.strerror})") from None


# ---- outputs against their goldens ----------------------------------------------------------

@dataclass
class Check:
    """One output against its golden: name (the output relative to its template's fixed
    folder, or a test's name), the files, the comparison (None when the golden is missing or
    the job failed), a note (missing, failed, updated) and where the diff image was written
    (None when none was)."""

    name: str
    actual: Path
    golden: Path
    comparison: Comparison | None
    note: str = ""
    diff_path: Path | None = None
    failed_job: bool = False
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return self.comparison is not None and self.comparison.equal

    @property
    def missing(self) -> bool:
        return self.comparison is None and not self.failed_job

    @property
    def badness(self) -> tuple:
        if self.comparison is None:
            return (2, 1.0, 0.0)
        return (int(self.comparison.badness[0]),) + self.comparison.badness[1:]

    def summary(self) -> str:
        """One line: the figures, or why there are none."""
        if self.comparison is None:
            return self.note
        text = self.comparison.summary()
        return text + (f"; {self.note}" if self.note else "")


def check_file(name: str, actual: Path, golden: Path, tol: Tolerance = Tolerance(),
               update: bool = False, diff_dir=None) -> Check:
    """Compare the file ``actual`` with ``golden``, as ``render diff`` does: the one
    comparison of ``render diff``, ``render batch --check`` and the pytest plugin. With
    ``update`` the golden is rewritten when it differs or is missing; with ``diff_dir`` the
    diff image of a difference is written to ``diff_dir / (name + '.diff.png')``."""
    from ..export.output import write_atomic

    t = time.perf_counter()
    actual, golden = Path(actual), Path(golden)
    data = read(actual)
    if not golden.is_file():
        c = Check(name, actual, golden, None, f"no golden {golden} (looked in "
                                              f"{golden.parent})")
    else:
        c = Check(name, actual, golden, compare_bytes(read(golden), data, tol, want_diff=True))
        if not c.passed and diff_dir is not None and c.comparison.diff is not None:
            c.diff_path = Path(diff_dir) / f"{name}.diff.png"
            c.diff_path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(c.diff_path, png_bytes(c.comparison.diff))
    if update and not c.passed:
        golden.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(golden, data)
        c.note = (c.note + "; " if c.note else "") + "golden updated"
    c.seconds = time.perf_counter() - t
    return c


def check_outputs(items: list[tuple], golden_dir, tol: Tolerance, update: bool = False,
                  diff_dir=None) -> list[Check]:
    """Compare each (name, output, failure[, tolerance]) with ``golden_dir / name``
    (``check_file``, under the item's tolerance or else ``tol``); with ``update`` rewrite
    the goldens that differ or are missing. Worst first."""
    golden_dir = Path(golden_dir)
    checks = []
    for name, actual, failure, *own in items:
        if failure is not None:
            checks.append(Check(name, Path(actual), golden_dir / name, None,
                                f"job failed: {failure}", failed_job=True))
            continue
        c = check_file(name, actual, golden_dir / name, own[0] if own else tol, update,
                       diff_dir)
        if c.comparison is None:
            # the folder searched, whole: a relative one is the manifest's, not the user's
            c.note = c.note.replace(f"no golden {c.golden} (looked in {c.golden.parent})",
                                    f"no golden {name} in {golden_dir.resolve()}")
        checks.append(c)
    checks.sort(key=lambda c: c.badness, reverse=True)
    return checks


#: the largest side of the thumbnail a passing output gets in the report
THUMBNAIL = 96


def html_report(checks: list[Check], title: str, page=None) -> str:
    """A page that opens in any browser: for each output, worst first, the golden, the
    output and their difference side by side. The failures' pictures are inside the page,
    so that it can be kept as a CI artifact on its own; a passing output gets a thumbnail
    and links to its files (relative to ``page``, where the page is written), so that a
    report of many good pictures stays small."""
    failed = sum(not c.passed for c in checks)
    folder = Path(page).resolve().parent if page is not None else None
    rows = []
    for c in checks:
        status = "pass" if c.passed else "FAIL"
        text = c.summary()
        if c.passed and not c.note and c.comparison.worst == 0:
            text = "identical pixels"
        if c.passed:
            cells = [_link(c.golden, "expected", folder), _thumbnail(c.actual, folder),
                     "<td></td>"]
        else:
            cells = [_picture(c.golden, "expected"), _picture(c.actual, "actual")]
            diff = c.comparison.diff if c.comparison is not None else None
            cells.append(_img(png_bytes(diff), "diff") if diff is not None else "<td></td>")
        rows.append(f'<tr class="{status.lower()}"><td><b>{html.escape(c.name)}</b><br>'
                    f'{status}<br><small>{html.escape(text)}</small></td>{"".join(cells)}</tr>')
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>
body {{ font-family: sans-serif; margin: 1em; }}
table {{ border-collapse: collapse; }}
td, th {{ border: 1px solid #ccc; padding: 4px; vertical-align: top; max-width: 28em; }}
tr.fail td:first-child {{ background: #fdd; }}
tr.pass td:first-child {{ background: #dfd; }}
img {{ image-rendering: pixelated; max-width: 400px; }}
</style></head><body>
<h1>{html.escape(title)}</h1>
<p>{failed} of {len(checks)} outputs differ from their goldens (worst first); the pictures of
those that differ are in this page, the others are linked.</p>
<table><tr><th>output</th><th>expected</th><th>actual</th><th>difference</th></tr>
{chr(10).join(rows)}
</table></body></html>
"""


def _href(path: Path, folder) -> str:
    """A link to ``path`` from the page's folder (relative where it can be)."""
    target = Path(path).resolve()
    if folder is not None:
        try:
            return html.escape(Path(os.path.relpath(target, folder)).as_posix(), quote=True)
        except ValueError:  # another drive
            pass
    return html.escape(target.as_uri(), quote=True)


def _link(path: Path, alt: str, folder) -> str:
    if not Path(path).is_file():
        return f"<td>{alt}: none</td>"
    return f'<td><a href="{_href(path, folder)}">{html.escape(os.path.basename(path))}</a></td>'


def _thumbnail(path: Path, folder) -> str:
    """A small picture of the file's first frame, linked to the file."""
    try:
        data = Path(path).read_bytes()
    except OSError:
        return "<td>actual: none</td>"
    frames = decode(data)
    link = f'<a href="{_href(path, folder)}">{html.escape(os.path.basename(path))}</a>'
    if frames is None:
        return f"<td>{link} ({len(data)} bytes)</td>"
    from PIL import Image

    small = Image.fromarray(frames[0])
    small.thumbnail((THUMBNAIL, THUMBNAIL))
    buf = io.BytesIO()
    # a preview: 128 colours are plenty, and far fewer bytes than the full colours
    small.convert("RGB").quantize(128).save(buf, format="PNG", optimize=True)
    return (f'<td><a href="{_href(path, folder)}"><img alt="actual" src="data:image/png;base64,'
            f'{base64.b64encode(buf.getvalue()).decode()}"></a><br>{link}</td>')


def _picture(path: Path, alt: str) -> str:
    try:
        data = path.read_bytes()
    except OSError:
        return f"<td>{alt}: none</td>"
    frames = decode(data)
    if frames is None:
        return f"<td>{alt}: {html.escape(os.path.basename(path))} ({len(data)} bytes)</td>"
    return _img(png_bytes(frames[0]), alt)


def _img(png: bytes, alt: str) -> str:
    return (f'<td><img alt="{alt}" src="data:image/png;base64,'
            f'{base64.b64encode(png).decode()}"></td>')
