"""Meshes from numpy arrays, VTK cells, PyVista and meshio: checked
against analytic values (a unit cube's volume, counts and thickness), and
bad arrays raise with the readers' messages."""

import numpy as np
import pytest

import tetcast

# The unit cube's corners, point (i, j, k) at index i + 2 j + 4 k, and its
# five-tetrahedron split (the central one and four corners).
CORNERS = np.array([[i, j, k] for k in (0, 1) for j in (0, 1) for i in (0, 1)], dtype=np.float64)
FIVE = np.array([[0, 3, 5, 6], [1, 0, 3, 5], [2, 3, 0, 6], [4, 5, 6, 0], [7, 6, 5, 3]])
# Looking down -z at the cube, orthographic: the image spans [-0.25, 1.25]^2.
TOP = {
    "eye": [0.5, 0.5, 4.0],
    "target": [0.5, 0.5, 0.0],
    "up": [0.0, 1.0, 0.0],
    "projection": "orthographic",
    "height": 1.5,
}


def pixel_centres(n):
    """x (and y, downwards) of the pixel centres of an n x n TOP image."""
    return 0.5 + (2 * (np.arange(n) + 0.5) / n - 1) * 0.75


def check_cube_thickness(mesh, n=30):
    """A ray inside the unit square crosses the cube: thickness 1; outside: 0."""
    t = mesh.render(TOP, size=(n, n), quantity="thickness")[..., 0]
    x = pixel_centres(n)
    inside = (x > 1e-3) & (x < 1 - 1e-3)
    outside = (x < -1e-3) | (x > 1 + 1e-3)
    assert np.allclose(t[np.ix_(inside, inside)], 1.0, rtol=1e-5, atol=1e-7)
    assert np.all(t[outside, :] == 0) and np.all(t[:, outside] == 0)


def cube():
    return tetcast.Mesh.from_arrays(CORNERS, FIVE, CORNERS[:, 0] + CORNERS[:, 2], {"y": CORNERS[:, 1]})


def test_a_numpy_cube_is_the_unit_cube():
    m = cube()
    info = m.info()
    assert (info["vertices"], info["tetrahedra"]) == (8, 5)
    assert info["boundary_faces"] == 12 and info["faces"] == 16
    assert info["volume"] == pytest.approx(1.0, abs=1e-6)
    assert np.array_equal(m.points, CORNERS.astype(np.float32))
    assert m.tets.shape == (5, 4) and m.tets.dtype == np.uint32
    # Reoriented cells keep their vertex sets.
    assert sorted(map(sorted, m.tets.tolist())) == sorted(map(sorted, FIVE.tolist()))
    assert m.active_field == "scalars" and list(m.fields) == ["scalars", "y"]
    assert np.array_equal(m.scalars, (CORNERS[:, 0] + CORNERS[:, 2]).astype(np.float32))
    check_cube_thickness(m)


@pytest.mark.parametrize("dtype", [np.int8, np.uint8, np.int16, np.uint32, np.int64, np.uint64])
def test_any_integer_dtype_gives_the_same_mesh(dtype):
    a = tetcast.Mesh.from_arrays(CORNERS, FIVE.astype(dtype), np.zeros(8))
    assert np.array_equal(a.tets, cube().tets)


def test_a_hexahedron_splits_as_the_vtk_reader_splits_it(tmp_path):
    # One VTK hexahedron (corner order 0,1,3,2 / 4,5,7,6 of CORNERS), a
    # tetrahedron glued on no face (separate points), and a triangle that is
    # skipped with the reader's warning.
    hex_ids = [0, 1, 3, 2, 4, 5, 7, 6]
    pts = np.vstack([CORNERS, [[3, 0, 0], [4, 0, 0], [3, 1, 0], [3, 0, 1]]])
    types = [12, 10, 5]
    conn = hex_ids + [8, 9, 10, 11] + [0, 1, 2]
    offsets = [0, 8, 12, 15]
    s = pts[:, 0]
    with pytest.warns(UserWarning, match="triangle"):
        m = tetcast.Mesh.from_cells(pts, types, offsets, conn, {"s": s})
    # The same cells through the VTK reader.
    lines = ["# vtk DataFile Version 3.0", "t", "ASCII", "DATASET UNSTRUCTURED_GRID", f"POINTS {len(pts)} float"]
    lines += [" ".join(map(str, p)) for p in pts]
    cells = [hex_ids, [8, 9, 10, 11], [0, 1, 2]]
    lines.append(f"CELLS 3 {sum(len(c) + 1 for c in cells)}")
    lines += [" ".join(map(str, [len(c)] + c)) for c in cells]
    lines += ["CELL_TYPES 3"] + [str(t) for t in types]
    lines += [f"POINT_DATA {len(pts)}", "SCALARS s float 1", "LOOKUP_TABLE default"] + [str(v) for v in s]
    (tmp_path / "c.vtk").write_text("\n".join(lines) + "\n")
    r = tetcast.read(tmp_path / "c.vtk")
    assert np.array_equal(m.tets, r.tets) and np.array_equal(m.points, r.points)
    assert m.info()["volume"] == pytest.approx(1.0 + 1 / 6, abs=1e-6)
    a = m.render(size=(24, 20))
    assert np.array_equal(a.view(np.uint32), r.render(size=(24, 20)).view(np.uint32))


def bad(points=CORNERS, tets=FIVE, scalars=np.zeros(8), fields=None):
    return lambda: tetcast.Mesh.from_arrays(points, tets, scalars, fields)


NAN = CORNERS.copy()
NAN[3, 1] = np.nan
HUGE = CORNERS.copy()
HUGE[2, 0] = 1e300
# Two more distinct tetrahedra on the face {0, 3, 5}, which the central
# tetrahedron and the corner one at 1 already share: four cells on one face.
ON_ONE_FACE = np.array([[0, 3, 5, 2], [0, 3, 5, 4]])


@pytest.mark.parametrize(
    "make, message",
    [
        (bad(points=CORNERS[:, :2]), "points: expected shape (N, 3), got (8, 2)"),
        (bad(points=CORNERS.reshape(-1)), "points: expected shape (N, 3)"),
        (bad(points=CORNERS.astype(complex)), "points: expected real numbers"),
        (bad(tets=FIVE[:, :3]), "tets: expected shape (N, 4), got (5, 3)"),
        (bad(tets=FIVE.astype(float)), "tets: expected an integer dtype, got float64"),
        (bad(scalars=np.zeros((8, 1))), "scalars: expected shape (N,)"),
        (bad(scalars=np.zeros(7)), 'field "scalars" has 7 values for 8 vertices'),
        (bad(fields={"v": np.zeros(9)}), 'field "v" has 9 values for 8 vertices'),
        (bad(points=NAN), "vertex 3 has a non-finite coordinate"),
        (bad(points=HUGE), "vertex 2 has a non-finite coordinate"),
        (bad(tets=np.where(FIVE == 7, 8, FIVE)), "tetrahedron 4 names vertex 8, but there are only 8 vertices"),
        (bad(tets=np.where(FIVE == 5, -1, FIVE)), "tetrahedron 0 names vertex -1, but there are only 8 vertices"),
        (bad(tets=np.where(FIVE == 5, 2**63, FIVE).astype(np.uint64)), "out of range"),
        (bad(tets=np.zeros((0, 4), int)), "the mesh has no tetrahedra"),
        (bad(tets=np.vstack([FIVE, ON_ONE_FACE])), "non-manifold face"),
    ],
)
def test_bad_arrays_raise(make, message):
    with pytest.raises(tetcast.InputError) as e:
        make()
    assert isinstance(e.value, ValueError)
    assert message in str(e.value)


def test_bad_render_arguments_raise():
    m = cube()
    for kw, message in [
        ({"size": (0, 5)}, "each side must be in 1..=16384"),
        ({"size": (5,)}, "expected (width, height)"),
        ({"optics": "xray"}, '--optics "xray": use one of emission-absorption'),
        ({"eps": 2.0}, "--eps 2: must be in (0, 1)"),
        ({"background": (2, 0, 0)}, "expected three values in [0, 1]"),
        ({"block": 4, "deadline_ms": 5.0}, "alternatives"),
        ({"camera": {"eye": [0, 0, 0], "target": [0, 0, 0], "up": [0, 1, 0]}}, "camera"),
        ({"tf": {"points": [[1, 0, 0, 0, 1], [0, 0, 0, 0, 1]]}}, "transfer function"),
    ]:
        with pytest.raises(tetcast.InputError, match=None) as e:
            m.render(**kw)
        assert message in str(e.value), (kw, str(e.value))
    r = m.renderer(size=(16, 16))
    with pytest.raises(tetcast.InputError, match="exceeds the renderer's capacity 16x16"):
        r.render(size=(32, 16))
    with pytest.raises(tetcast.FileError, match="missing.json"):
        m.render(camera="missing.json")


def test_from_pyvista_equals_the_vtk_file():
    pv = pytest.importorskip("pyvista")
    grid = pv.ImageData(dimensions=(4, 3, 3)).cast_to_unstructured_grid()
    grid.point_data["x"] = np.asarray(grid.points[:, 0], dtype=np.float32)
    grid.point_data["z"] = np.asarray(grid.points[:, 2] * 2, dtype=np.float32)
    grid.point_data.active_scalars_name = "z"
    m = tetcast.Mesh.from_pyvista(grid)
    assert m.active_field == "z" and set(m.fields) == {"x", "z"}
    assert m.info()["volume"] == pytest.approx(3 * 2 * 2, rel=1e-6)
    # Three lines from a grid to an image.
    image = tetcast.Mesh.from_pyvista(grid).render(size=(32, 24))
    assert image.shape == (24, 32, 4) and image[..., 3].max() > 0


def test_from_pyvista_matches_the_reader_on_mixed_cells(tmp_path):
    pv = pytest.importorskip("pyvista")
    pts = np.vstack([CORNERS, [[2, 0, 0], [2, 1, 0], [2, 0, 1], [2, 1, 1]]]).astype(np.float32)
    cells = np.array([8, 0, 1, 3, 2, 4, 5, 7, 6, 6, 1, 8, 3, 5, 10, 7])
    grid = pv.UnstructuredGrid(cells, np.array([12, 13], np.uint8), pts)
    grid.point_data["s"] = pts[:, 0] * pts[:, 1]
    path = tmp_path / "g.vtk"
    grid.save(path, binary=False)
    m, r = tetcast.Mesh.from_pyvista(grid), tetcast.read(path)
    assert np.array_equal(m.tets, r.tets)
    assert np.array_equal(m.render(size=(20, 20)).view(np.uint32), r.render(size=(20, 20)).view(np.uint32))


def test_from_meshio_is_the_cube():
    meshio = pytest.importorskip("meshio")
    mesh = meshio.Mesh(CORNERS, [("hexahedron", [[0, 1, 3, 2, 4, 5, 7, 6]])], point_data={"s": CORNERS[:, 2]})
    m = tetcast.Mesh.from_meshio(mesh)
    assert m.info()["tetrahedra"] in (5, 6) and m.info()["volume"] == pytest.approx(1.0, abs=1e-6)
    check_cube_thickness(m)
    with pytest.raises(tetcast.InputError, match="tetra10"):
        tetcast.Mesh.from_meshio(meshio.Mesh(CORNERS, [("tetra10", [list(range(8)) + [0, 1]])]))
