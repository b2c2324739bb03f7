"""The Python images are the command line's, bit for bit: the float image is
``tetcast render --exr`` (read back with the OpenEXR package, an
independent reader), the 8-bit image ``--png`` (read back with Pillow)."""

import json

import numpy as np
import pytest

import tetcast

OpenEXR = pytest.importorskip("OpenEXR")

CAMERA = {
    "eye": [2.5, -3.0, 1.5],
    "target": [0.0, 0.0, 0.0],
    "up": [0.0, 0.0, 1.0],
    "projection": "perspective",
    "fov_y_deg": 35.0,
}


def read_exr(path):
    """The EXR's R, G, B, A as float32 (height, width, 4)."""
    with OpenEXR.File(str(path), separate_channels=True) as f:
        ch = f.channels()
        return np.stack([np.asarray(ch[c].pixels, dtype=np.float32) for c in "RGBA"], axis=-1)


def same_bits(a, b):
    assert a.shape == b.shape and a.dtype == b.dtype
    return np.array_equal(a.view(np.uint32), b.view(np.uint32))


@pytest.fixture(params=["demo", "spx.vtk"])
def mesh_name(request, data):
    return "demo" if request.param == "demo" else str(data(request.param))


@pytest.mark.parametrize(
    "options",
    [
        [],
        ["--quantity", "thickness"],
        ["--block", "3", "--reconstruct", "bilinear"],
        ["--optics", "absorption", "--eps", "0.01"],
    ],
    ids=["exact", "thickness", "block3", "absorption"],
)
def test_render_equals_the_cli_exr(cli, mesh_name, options, tmp_path):
    exr = tmp_path / "cli.exr"
    cli("render", mesh_name, "--size", "48x40", "--exr", exr, *options)
    kw = {}
    it = iter(options)
    for flag in it:
        key = flag[2:].replace("-", "_")
        value = next(it)
        kw[key] = int(value) if key == "block" else float(value) if key == "eps" else value
    mesh = tetcast.read(mesh_name)
    image = mesh.render(size=(48, 40), **kw)
    assert image.shape == (40, 48, 4) and image.dtype == np.float32
    want = read_exr(exr)
    assert same_bits(image, want)
    # Not a blank frame: the comparison has something to compare.
    assert np.count_nonzero(want) > 100


def test_dict_camera_and_tf_equal_the_cli_with_json_files(cli, mesh_name, tmp_path):
    mesh = tetcast.read(mesh_name)
    lo, hi = mesh.info()["bounds"]
    centre = [(a + b) / 2 for a, b in zip(lo, hi)]
    span = max(b - a for a, b in zip(lo, hi))
    cam = dict(CAMERA, target=centre, eye=[c + span * e for c, e in zip(centre, CAMERA["eye"])])
    s0, s1 = mesh.fields[mesh.active_field].min(), mesh.fields[mesh.active_field].max()
    tf = {"points": [[float(s0), 0.1, 0.2, 0.9, 0.0], [float(s1), 1.0, 0.6, 0.1, 4.0 / span]]}
    (tmp_path / "cam.json").write_text(json.dumps(cam))
    (tmp_path / "tf.json").write_text(json.dumps(tf))
    exr, png = tmp_path / "cli.exr", tmp_path / "cli.png"
    args = ["--camera", tmp_path / "cam.json", "--tf", tmp_path / "tf.json", "--size", "40x32"]
    cli("render", mesh_name, *args, "--exr", exr, "--png", png)
    assert same_bits(mesh.render(cam, tf, (40, 32)), read_exr(exr))
    # A path is read as the CLI reads it.
    assert same_bits(mesh.render(tmp_path / "cam.json", str(tmp_path / "tf.json"), "40x32"), read_exr(exr))
    Image = pytest.importorskip("PIL.Image")
    want = np.asarray(Image.open(png).convert("RGB"))
    got = mesh.render_png(cam, tf, (40, 32))
    assert got.dtype == np.uint8 and np.array_equal(got, want)
    # A kept renderer gives the same frames, and a smaller one inside it.
    r = mesh.renderer(size=(40, 32))
    assert same_bits(r.render(cam, tf), read_exr(exr))
    assert np.array_equal(r.render_png(cam, tf), want)
    small = tmp_path / "small.exr"
    cli("render", mesh_name, *args[:4], "--size", "24x16", "--exr", small)
    assert same_bits(r.render(cam, tf, size=(24, 16)), read_exr(small))


def test_info_counts_are_the_cli_counts(cli, mesh_name):
    out = cli("info", mesh_name).stdout
    lines = dict(line.split(None, 1) for line in out.splitlines() if line and not line.startswith("field"))
    info = tetcast.read(mesh_name).info()
    assert int(lines["vertices"].replace(",", "")) == info["vertices"]
    assert int(lines["tetrahedra"].replace(",", "")) == info["tetrahedra"]
    assert int(lines["faces"].replace(",", "")) == info["faces"]
    assert f"{info['volume']:.6f}" == lines["volume"].strip()


def test_convert_writes_the_cli_file(cli, mesh_name, tmp_path):
    cli("convert", mesh_name, "--out", tmp_path / "cli.vtu")
    tetcast.read(mesh_name).convert(tmp_path / "py.vtu")
    assert (tmp_path / "py.vtu").read_bytes() == (tmp_path / "cli.vtu").read_bytes()


def test_camera_path_is_the_cli_path(cli, tmp_path):
    cli("path", "stop-and-go", "demo", "--size", "64x48", "--seconds", "2.5", "--out", tmp_path / "p.json")
    want = json.loads((tmp_path / "p.json").read_text())
    got = tetcast.camera_path("stop-and-go", tetcast.read("demo"), (64, 48), seconds=2.5)
    assert got == want


def test_errors_carry_the_cli_message(cli, tmp_path):
    bad = tmp_path / "bad.vtk"
    bad.write_text("# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 2 float\n0 0\n")
    for path, kind in [(bad, tetcast.InputError), (tmp_path / "missing.vtk", tetcast.FileError)]:
        r = cli("info", path, check=False)
        assert r.returncode != 0
        with pytest.raises(kind) as e:
            tetcast.read(path)
        assert "tetcast: error: " + str(e.value) == r.stderr.strip()


def test_a_level_of_detail_equals_the_cli_level(cli, tmp_path):
    # Both build or load the demo's pyramid in the suite's cache folder
    # (TETCAST_CACHE, set by conftest, is inherited by the binary).
    exr = tmp_path / "lod.exr"
    cli("render", "demo", "--lod", "2", "--size", "32x24", "--exr", exr)
    demo = tetcast.read("demo")
    image = demo.render(size=(32, 24), lod=2)
    assert same_bits(image, read_exr(exr))
    assert not same_bits(image, demo.render(size=(32, 24)))
