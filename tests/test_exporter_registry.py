"""Each output format is one entry of the exporter registry: what it needs, its default
backend (none for a 3D file) and the options it refuses; the options module checks them."""
import dataclasses

import pytest

from vrender.cli.main import main
from vrender.renderer import export
from vrender.renderer.enums import HSR, Need
from vrender.renderer.errors import OptionError
from vrender.renderer.jobs.manifest import read_manifest
from vrender.renderer.options import render_options


def test_every_format_declares_its_default_backend():
    for e in export.EXPORTERS.values():
        expected = {Need.RASTER: HSR.ZBUFFER, Need.FRAGMENTS: HSR.DEPTHSORT,
                    Need.ORDERED: HSR.DEPTHSORT, Need.WORLD: None}[e.needs]
        assert e.default_hsr is expected, e.name


@pytest.mark.parametrize("fmt", ["vrml", "x3d", "x3dv"])
def test_a_3d_file_has_no_backend(fmt):
    assert render_options(format=fmt).backend is None


def test_every_format_declares_the_options_it_refuses():
    for e in export.EXPORTERS.values():
        refused = {n for r in e.refuses for n in r.options}
        if e.needs is Need.RASTER:
            assert {"vector", "fill", "vrml_ortho", "swf_compress"} <= refused, e.name
        elif e.needs is Need.WORLD:
            assert {"hsr", "vector", "ssaa", "clip"} <= refused, e.name
        else:
            assert {"hsr", "depth_bits", "ssaa"} <= refused, e.name


def test_a_new_format_is_an_entry_whose_refusals_the_options_honour(monkeypatch):
    """A format added to the registry refuses what its entry says, with its message, and
    nothing else has to know of it."""
    refusal = export.Refusal(("ssaa",), "{flags} makes no sense in {a} file",
                             lambda o, name: o.ssaa > 1)
    plain = dataclasses.replace(export.get("png"), name="xyz", extensions=(".xyz",),
                                refuses=(refusal,))
    monkeypatch.setitem(export.EXPORTERS, "xyz", plain)
    assert render_options(format="xyz").backend is HSR.ZBUFFER
    with pytest.raises(OptionError, match=r"^--ssaa makes no sense in an XYZ file$"):
        render_options(format="xyz", ssaa=2)


def test_the_hsr_field_of_an_output_template_works_for_every_format(tmp_path):
    """``{hsr}`` is the backend a job used, and "none" for a 3D file, which has none."""
    manifest = tmp_path / "m.toml"
    manifest.write_text('[[jobs]]\nscenes = ["house"]\nsize = "40x30"\n'
                        'output = "out/house-{hsr}.{ext}"\n'
                        'format = ["png", "svg", "vrml"]\n')
    outputs = sorted(str(j.output) for j in read_manifest(manifest))
    assert [o.rsplit("/", 1)[-1] for o in outputs] == [
        "house-depthsort.svg", "house-none.wrl", "house-zbuffer.png"]
    manifest.write_text('[[jobs]]\nscenes = ["house"]\nsize = "40x30"\n'
                        'output = "out/house-{hsr}.wrl"\n')
    assert main(["batch", str(manifest)]) == 0
    assert (tmp_path / "out" / "house-none.wrl").read_bytes().startswith(b"#VRML V2.0")
