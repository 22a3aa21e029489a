"""SVG, PDF and SWF files as the command writes them: their structure, sizes, determinism,
standard output, and the options they refuse (SPEC §7, §8). What real clients draw of them
is in test_clients.py; the SWF structure is read here by yaswfp, a parser we did not write."""
import re
import xml.etree.ElementTree as ET
import zlib

import pytest
from yaswfp.swfparser import parsefile

from vrender.cli.main import main

SVG_NS = "{http://www.w3.org/2000/svg}"


def run(capfdbinary, *args):
    code = main([str(a) for a in args])
    out, err = capfdbinary.readouterr()
    return code, out, err.decode(errors="replace")


def ok(capfdbinary, *args):
    code, out, err = run(capfdbinary, *args)
    assert code == 0, err
    return out


# ---- SVG ------------------------------------------------------------------------------------

def test_svg_is_the_size_asked_for_with_a_viewbox_and_integer_coordinates(tmp_path, capfdbinary):
    ok(capfdbinary, "house", "--size", "400x300", "-o", tmp_path / "h.svg")
    root = ET.parse(tmp_path / "h.svg").getroot()
    assert root.tag == f"{SVG_NS}svg"
    assert (root.get("width"), root.get("height")) == ("400", "300")
    assert root.get("viewBox") == "0 0 4000 3000"
    paths = list(root.iter(f"{SVG_NS}path"))
    fills = [p for p in paths if p.get("fill") != "none"]
    assert len(fills) >= 10
    for p in fills:
        assert re.fullmatch(r"(M-?\d+ -?\d+l(-?\d+ -?\d+ ?)+z)+", p.get("d")), p.get("d")[:80]
        assert re.fullmatch(r"#[0-9a-f]{6}", p.get("fill"))
    # the drawing's visible edges: one unfilled path of open polylines
    (lines,) = [p for p in paths if p.get("fill") == "none"]
    assert re.fullmatch(r"M-?\d+ -?\d+l-?\d+ -?\d+( -?\d+ -?\d+)*"
                        r"( M-?\d+ -?\d+l-?\d+ -?\d+( -?\d+ -?\d+)*)*", lines.get("d"))


def test_svg_outlines_are_the_line_options(tmp_path, capfdbinary):
    ok(capfdbinary, "house", "--line-color", "red", "--line-width", "2.5", "-o",
       tmp_path / "h.svg")
    root = ET.parse(tmp_path / "h.svg").getroot()
    (lines,) = [p for p in root.iter(f"{SVG_NS}path") if p.get("fill") == "none"]
    assert (lines.get("stroke"), lines.get("stroke-width")) == ("#ff0000", "25")
    # the painter strokes every polygon instead (Script 10.8.7)
    ok(capfdbinary, "house", "--vector", "painter", "--line-color", "red", "--line-width",
       "2.5", "-o", tmp_path / "p.svg")
    group = ET.parse(tmp_path / "p.svg").getroot().find(f"{SVG_NS}g")
    assert (group.get("stroke"), group.get("stroke-width")) == ("#ff0000", "25")


def test_svg_of_the_painter_holds_every_polygon_with_its_alpha(tmp_path, capfdbinary):
    ok(capfdbinary, "house", "--vector", "painter", "--fill", "0,1,1,0.5", "-o",
       tmp_path / "p.svg")
    ok(capfdbinary, "house", "-o", tmp_path / "f.svg")
    painter = list(ET.parse(tmp_path / "p.svg").getroot().iter(f"{SVG_NS}path"))
    fragments = list(ET.parse(tmp_path / "f.svg").getroot().iter(f"{SVG_NS}path"))
    assert all(p.get("fill") == "#00ffff" and p.get("fill-opacity") == ".502" for p in painter)
    assert len(painter) > len(fragments)


@pytest.mark.parametrize("fmt", ["svg", "pdf", "swf", "vrml", "x3d", "x3dv"])
def test_same_command_same_bytes_and_standard_output(tmp_path, capfdbinary, fmt):
    ext = {"vrml": "wrl"}.get(fmt, fmt)
    a, b = tmp_path / f"a.{ext}", tmp_path / f"b.{ext}"
    for path in (a, b):
        ok(capfdbinary, "jewel", "--view", "dimetric", "-o", path)
    assert a.read_bytes() == b.read_bytes()
    out = ok(capfdbinary, "jewel", "--view", "dimetric", "--format", fmt, "-o", "-")
    assert out == a.read_bytes()


# ---- PDF ------------------------------------------------------------------------------------

def test_pdf_is_one_page_of_the_picture_size_without_dates(tmp_path, capfdbinary):
    ok(capfdbinary, "house", "--size", "640x480", "-o", tmp_path / "h.pdf")
    data = (tmp_path / "h.pdf").read_bytes()
    assert data.startswith(b"%PDF-1.4") and data.rstrip().endswith(b"%%EOF")
    assert b"/Count 1" in data and b"/MediaBox [0 0 640 480]" in data
    assert b"CreationDate" not in data and b"ModDate" not in data
    # the cross-reference table points at the objects
    xref = int(data[data.rindex(b"startxref") + 9:].split()[0])
    assert data[xref:xref + 4] == b"xref"
    for n, line in enumerate(data[xref:].split(b"\n")[3:7], start=1):
        assert data[int(line[:10]):].startswith(f"{n} 0 obj".encode())


# ---- SWF ------------------------------------------------------------------------------------

def tags(path):
    return [t.name for t in parsefile(str(path)).tags]


def test_swf_header_frame_in_twips_and_tags_in_order(tmp_path, capfdbinary):
    ok(capfdbinary, "house", "--view", "cabinet", "--size", "400x300", "-o", tmp_path / "h.swf")
    data = (tmp_path / "h.swf").read_bytes()
    assert data[:3] == b"CWS" and data[3] == 10
    assert int.from_bytes(data[4:8], "little") == 8 + len(zlib.decompress(data[8:]))
    swf = parsefile(str(tmp_path / "h.swf"))
    assert swf.header.FrameSize == (0, 8000, 0, 6000)
    assert swf.header.FrameRate == 12 * 256 and swf.header.FrameCount == 1
    # yaswfp does not list the End tag
    # the fills, then the drawing's lines over them
    assert tags(tmp_path / "h.swf") == ["FileAttributes", "SetBackgroundColor",
                                        "DefineShape3", "PlaceObject2", "DefineShape3",
                                        "PlaceObject2", "ShowFrame"]


def test_no_swf_compress_writes_the_plain_movie_of_the_same_tags(tmp_path, capfdbinary):
    ok(capfdbinary, "house", "--no-swf-compress", "-o", tmp_path / "plain.swf")
    ok(capfdbinary, "house", "-o", tmp_path / "packed.swf")
    plain, packed = (tmp_path / "plain.swf").read_bytes(), (tmp_path / "packed.swf").read_bytes()
    assert plain[:3] == b"FWS" and int.from_bytes(plain[4:8], "little") == len(plain)
    assert plain[8:] == zlib.decompress(packed[8:])


def test_figure_10_55_fill_and_line_styles_are_fillcolor_linecolor_linesize(tmp_path,
                                                                            capfdbinary):
    """Script 10.8.7: FILLCOLOR <0,1,1,0.5>, LINECOLOR <0,0,0,1>, LINESIZE 5."""
    path = tmp_path / "house2.swf"
    ok(capfdbinary, "house", "--view", "isometric", "--vector", "painter", "--fill",
       "0,1,1,0.5", "--line-color", "black", "--line-width", "5", "-o", path)
    shapes = [t for t in parsefile(str(path)).tags if t.name == "DefineShape3"]
    places = [t for t in parsefile(str(path)).tags if t.name == "PlaceObject2"]
    # the painter's polygons: one shape each, placed back to front at rising depths
    assert len(shapes) == len(places) > 100
    assert [p.Depth for p in places] == list(range(1, len(places) + 1))
    for s in shapes:
        fills = s.Shapes.FillStyles.FillStyles
        lines = s.Shapes.LineStyles.LineStyles
        assert [(f.FillStyleType, list(f.Color)) for f in fills] == [(0, [0, 255, 255, 128])]
        assert [(ls.Width, list(ls.Color)) for ls in lines] == [(100, [0, 0, 0, 255])]
        first = s.Shapes.ShapeRecords[0]
        assert (first.StateMoveTo, first.FillStyle0, first.FillStyle1, first.LineStyle) == \
            (1, 0, 1, 1)


def test_several_views_make_one_frame_each(tmp_path, capfdbinary):
    path = tmp_path / "views.swf"
    ok(capfdbinary, "house", "--view", "isometric,cabinet,threepoints", "--frame-rate", "2.5",
       "-o", path)
    swf = parsefile(str(path))
    assert swf.header.FrameCount == 3 and swf.header.FrameRate == int(2.5 * 256)
    names = tags(path)
    # a shape of fills and one of lines a frame
    assert names.count("ShowFrame") == 3 and names.count("DefineShape3") == 6
    # each later frame takes the last one's shapes away before placing its own
    assert names.count("RemoveObject2") == 4


def test_api_frames_are_one_options_object_per_view():
    from vrender.renderer.options import render_options

    frames = render_options(view="isometric, cabinet,threePoints", format="swf").frames()
    assert [f.view for f in frames] == ["isometric", "cabinet", "threepoints"]
    assert [f.view_model.name for f in frames] == ["isometric", "cabinet", "threepoints"]


# ---- refused -------------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["--hsr", "zbuffer", "-o", "x.svg"], "--hsr zbuffer draws pixels; an SVG file"),
    (["--view", "isometric,cabinet", "-o", "x.svg"], "SVG holds one picture"),
    (["--view", "isometric,cabinet", "-o", "x.png"], "PNG holds one picture"),
    (["--ssaa", "2", "-o", "x.pdf"], "--ssaa cannot apply to a PDF file"),
    (["--depth-bits", "24", "-o", "x.svg"], "--depth-bits cannot apply"),
    (["--vector", "fragments", "--fill", "0,1,1,0.5", "-o", "x.svg"],
     "a translucent --fill needs --vector painter"),
    (["--vector", "painter", "-o", "x.png"], "--vector cannot apply to a PNG picture"),
    (["--fill", "red", "-o", "x.png"], "--fill cannot apply to a PNG picture"),
    (["--frame-rate", "5", "-o", "x.svg"], "--frame-rate needs an animation format, not SVG"),
    (["--hsr", "bsp", "-o", "x.wrl"], "--hsr cannot apply to a VRML file"),
    (["--line-width", "3", "-o", "x.x3d"], "--line-width cannot apply to an X3D file"),
    (["--clip", "both", "-o", "x.wrl"], "--clip cannot be expressed in a VRML file"),
    (["--vrml-ortho", "-o", "x.x3d"], "--vrml-ortho applies to .wrl files only"),
    (["--vrml-ortho", "-o", "x.svg"], "--vrml-ortho applies to .wrl files only"),
    (["--transparent", "-o", "x.swf"], "SWF cannot hold a transparent background"),
    (["--no-swf-compress", "-o", "x.svg"], "--swf-compress / --no-swf-compress apply to SWF"),
])
def test_options_a_format_cannot_honour_are_one_line_usage_errors(tmp_path, capfdbinary,
                                                                  monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capfdbinary, "house", *args)
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


def test_a_vector_output_defaults_to_an_object_space_backend(capfdbinary):
    from vrender.renderer.options import HSR, render_options

    for fmt in ("svg", "pdf", "swf"):
        assert render_options(format=fmt).backend is HSR.DEPTHSORT
    assert render_options(format="svg", hsr="bsp").backend is HSR.BSP


def test_depthsort_and_bsp_give_the_same_visible_picture(tmp_path, capfdbinary):
    from vrender.renderer import pipeline
    from vrender.renderer.load import load_scene
    from vrender.renderer.options import render_options

    scene = load_scene("jewel")
    areas = [pipeline.vector_picture(scene, render_options(format="svg", hsr=h)).ring_areas()
             .sum() for h in ("bsp", "depthsort")]
    assert areas[0] == pytest.approx(areas[1], rel=1e-6)


def test_a_translucent_material_with_fragments_fails_without_a_file(tmp_path, capfdbinary):
    from scenes_for_tests import box

    v, f = box()
    obj = tmp_path / "glass.obj"
    (tmp_path / "glass.mtl").write_text("newmtl glass\nKd 1 0 0\nd 0.5\n")
    obj.write_text("mtllib glass.mtl\nusemtl glass\n"
                   + "".join(f"v {x} {y} {z}\n" for x, y, z in v)
                   + "".join("f " + " ".join(str(i + 1) for i in face) + "\n" for face in f))
    code, _, err = run(capfdbinary, obj, "--vector", "fragments", "-o", tmp_path / "g.svg")
    assert code == 1 and "translucent materials need --vector painter" in err
    assert not (tmp_path / "g.svg").exists()
    ok(capfdbinary, obj, "-o", tmp_path / "g.svg")
    assert 'fill-opacity=".502"' in (tmp_path / "g.svg").read_text()


# ---- the SWF shape records, read back by yaswfp ----------------------------------------------

from hypothesis import example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import naive  # noqa: E402

coordinate = st.integers(-200_000, 200_000)
# consecutive vertices distinct (a zero-length edge is left out of the records)
rings = st.lists(st.lists(st.tuples(coordinate, coordinate), min_size=3, max_size=7).filter(
    lambda r: all(r[i] != r[(i + 1) % len(r)] for i in range(len(r)))), min_size=1, max_size=4)


@settings(max_examples=naive.examples(40), deadline=None)
@given(rings=rings, styles=st.integers(1, 300), outline=st.booleans())
# a move to y = -1: a one-bit signed field reads as +1 in some readers
@example(rings=[[(0, -1), (0, 0), (0, 1)]], styles=1, outline=False)
def test_swf_edges_walk_through_every_ring_vertex_in_order(tmp_path_factory, rings, styles,
                                                           outline):
    """The bit-packed StyleChange and StraightEdge records of any rings (negative and
    farther apart than one record's 17-bit deltas reach) decode to the rings' vertices."""
    import struct

    import numpy as np

    from vrender.renderer.export import swf

    pts = np.array([p for r in rings for p in r], np.int64)
    ring_start = np.cumsum([0] + [len(r) for r in rings]).astype(np.int64)
    fill = (np.arange(len(rings)) % styles + 1).astype(np.int64)
    fill_bits = int(styles).bit_length()
    line_bits = 1 if outline else 0
    line = np.full(len(rings), line_bits, np.int64)
    records = swf._records(pts, ring_start, fill, line, fill_bits, line_bits)
    fills = swf._style_array(styles) + b"".join(b"\0\x10\x20\x30\xff" for _ in range(styles))
    lines = swf._style_array(1) + struct.pack("<H", 20) + b"\0\0\0\xff" if outline \
        else swf._style_array(0)
    shape = struct.pack("<H", 1) + swf.rect(-1, 1, -1, 1) + fills + lines \
        + bytes([(fill_bits << 4) | line_bits]) + records
    body = swf.rect(0, 20, 0, 20) + struct.pack("<HH", 256, 1) \
        + swf.tag(swf.DEFINE_SHAPE3, shape) + swf.tag(swf.SHOW_FRAME, b"") + swf.tag(swf.END, b"")
    path = tmp_path_factory.mktemp("swf") / "shape.swf"
    path.write_bytes(b"FWS" + struct.pack("<BI", 10, 8 + len(body)) + body)
    (tag,) = [t for t in parsefile(str(path)).tags if t.name == "DefineShape3"]
    walked, current, x, y = [], None, 0, 0
    for r in tag.Shapes.ShapeRecords:
        if r.TypeFlag == 0 and getattr(r, "StateMoveTo", 0):
            x, y = r.MoveDeltaX, r.MoveDeltaY
            current = [(x, y)]
            walked.append((current, getattr(r, "FillStyle1", None)))
        elif r.TypeFlag == 1:
            if r.GeneralLineFlag:
                x, y = x + r.DeltaX, y + r.DeltaY
            elif r.VertLineFlag:
                y += r.DeltaY
            else:
                x += r.DeltaX
            current.append((x, y))
    assert len(walked) == len(rings)
    for (visited, style), ring, f in zip(walked, rings, fill):
        ring = [tuple(p) for p in ring]
        assert visited[-1] == visited[0]                   # each ring is closed
        # every vertex in order (long edges are split into several records in between)
        it = iter(visited)
        assert all(any(v == p for v in it) for p in ring)
    # the fill style is set on the first ring and wherever it changes
    assert [s for _, s in walked if s is not None][0] == 1
