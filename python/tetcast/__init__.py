"""tetcast: exact ray casting of unstructured tetrahedral meshes, from Python.

A thin layer over the tetcast renderer (the Rust crates and the ``tetcast``
command line): every reader, check, image and report is the command line's,
and so is every error message. Images come back as numpy arrays, reports and
camera paths as dicts.

    >>> import tetcast
    >>> mesh = tetcast.read("bluntfinxyz.bin")          # or "demo"
    >>> image = mesh.render(size=(256, 256))            # float32 (256, 256, 4)

From PyVista, in three lines::

    mesh = tetcast.Mesh.from_pyvista(grid)              # a pyvista.UnstructuredGrid
    image = mesh.render(size=(512, 512))                # raw (C, A), float32
    rgb = mesh.render_png(size=(512, 512))              # 8-bit, over the background

Cameras and transfer functions are dicts in the JSON form of the image model
(``{"eye": [...], "target": [...], "up": [...], "projection": "perspective",
"fov_y_deg": 30}``, ``{"points": [[s, r, g, b, tau], ...]}``), paths of such
JSON files, or ``None`` (``"auto"``: a three-quarter view, and a transfer
function from the active field's range).

Rendering releases the GIL, so threads render at once. Errors are
:class:`InputError` (a ``ValueError``) or :class:`FileError` (an ``OSError``),
both :class:`Error`.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np

from . import _tetcast as _native
from .errors import Error, FileError, InputError, InternalError

__all__ = [
    "Error",
    "FileError",
    "InputError",
    "InternalError",
    "Mesh",
    "Renderer",
    "camera_path",
    "read",
    "replay",
]

PathLike = Union[str, "os.PathLike[str]"]
#: A camera or transfer function: a dict (the image model's JSON), a JSON
#: file, or ``None`` / ``"auto"``.
Spec = Union[Mapping[str, Any], PathLike, None]
#: An image size: ``(width, height)`` or ``"WxH"``.
Size = Union[Tuple[int, int], Sequence[int], str]

# meshio's cell type names, as VTK cell type ids (tetcast's VTK split reads
# these; lower-dimensional cells are skipped with a warning, as in a file).
_MESHIO_VTK = {
    "vertex": 1,
    "line": 3,
    "triangle": 5,
    "quad": 9,
    "tetra": 10,
    "hexahedron": 12,
    "wedge": 13,
    "pyramid": 14,
}


def _size(size: Size) -> str:
    """``(w, h)`` or ``"WxH"`` as the command line's ``WxH`` (which it checks)."""
    if isinstance(size, str):
        return size
    try:
        w, h = size
    except (TypeError, ValueError):
        raise InputError(f"size {size!r}: expected (width, height) or 'WxH'") from None
    for v in (w, h):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise InputError(f"size {size!r}: width and height must be integers")
    return f"{int(w)}x{int(h)}"


def _source(x: Spec, what: str) -> Optional[Tuple[str, str]]:
    """A camera or transfer function as the native layer takes it."""
    if x is None or (isinstance(x, str) and x == "auto"):
        return None
    if isinstance(x, Mapping):
        try:
            return ("json", json.dumps(dict(x), allow_nan=False))
        except (TypeError, ValueError) as e:
            raise InputError(f"{what}: not JSON: {e}") from None
    if isinstance(x, (str, os.PathLike)):
        return ("file", os.fspath(x))
    raise InputError(f"{what}: expected a dict, a JSON file or 'auto', not {type(x).__name__}")


def _path(x: Optional[PathLike]) -> Optional[str]:
    return None if x is None else os.fspath(x)


def _knobs(
    *,
    quantity: str = "color",
    optics: str = "emission-absorption",
    background: Optional[Sequence[float]] = None,
    eps: Optional[float] = None,
    block: Optional[int] = None,
    reconstruct: str = "nearest",
    deadline_ms: Optional[float] = None,
) -> dict:
    """A frame's options as the native layer takes them."""
    if background is not None and not isinstance(background, str):
        try:
            background = ",".join(repr(float(c)) for c in background)
        except (TypeError, ValueError):
            raise InputError(f"background {background!r}: expected (r, g, b)") from None
    return {
        "quantity": quantity,
        "optics": optics,
        "background": background,
        "eps": None if eps is None else float(eps),
        "block": None if block is None else int(block),
        "reconstruct": reconstruct,
        "deadline_ms": None if deadline_ms is None else float(deadline_ms),
    }


def _array(a: Any, what: str, shape: Tuple[Optional[int], ...], kind: str) -> np.ndarray:
    """``a`` as a contiguous array of ``shape`` (``None``: any length) and
    kind ``"float"`` (float32) or ``"int"`` (int64), or an :class:`InputError`."""
    arr = np.asarray(a)
    want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape)):
        raise InputError(f"{what}: expected shape {want}, got {arr.shape}")
    if kind == "int":
        if not np.issubdtype(arr.dtype, np.integer):
            raise InputError(f"{what}: expected an integer dtype, got {arr.dtype}")
        if arr.size and np.issubdtype(arr.dtype, np.unsignedinteger):
            top = int(arr.max())
            if top > np.iinfo(np.int64).max:
                raise InputError(f"{what}: id {top} is out of range")
        return np.ascontiguousarray(arr, dtype=np.int64)
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise InputError(f"{what}: expected real numbers, got {arr.dtype}")
    # Values beyond float32 become infinite, which the mesh's own check
    # reports by vertex; numpy's warning would only repeat it.
    with np.errstate(over="ignore"):
        return np.ascontiguousarray(arr, dtype=np.float32)


def _fields(fields: Optional[Mapping[str, Any]], n: Optional[int]) -> list:
    out = []
    for name, values in (fields or {}).items():
        out.append((str(name), _array(values, f"field {name!r}", (n,), "float")))
    return out


class Mesh:
    """A tetrahedral mesh with point fields, one of them active.

    Make one with :func:`read`, :meth:`from_arrays`, :meth:`from_pyvista` or
    :meth:`from_meshio`. Every way validates as the command line's readers
    do: ids in range, finite coordinates, one value per vertex, manifold
    faces; negative cells are reoriented and cells repeating a vertex are
    dropped (with a warning).
    """

    __slots__ = ("_m",)

    def __init__(self, native: _native.Mesh) -> None:
        self._m = native

    def __repr__(self) -> str:
        return (
            f"<tetcast.Mesh {self.name!r}: {self._m.vertex_count} vertices, "
            f"{self._m.tet_count} tetrahedra, active field {self.active_field!r}>"
        )

    # -- making one -----------------------------------------------------

    @staticmethod
    def from_arrays(
        points: Any,
        tets: Any,
        scalars: Any,
        fields: Optional[Mapping[str, Any]] = None,
        *,
        name: str = "arrays",
    ) -> "Mesh":
        """A mesh of ``points`` (N, 3), ``tets`` (M, 4) of any integer dtype
        (0-based point ids) and ``scalars`` (N,), the active field (called
        ``"scalars"``), with more point ``fields`` {name: (N,)} if given.

        Raises :class:`InputError` for wrong shapes or dtypes, NaN or
        infinite coordinates, out-of-range ids, or an invalid mesh, with
        the message a reader gives.
        """
        p = _array(points, "points", (None, 3), "float")
        t = _array(tets, "tets", (None, 4), "int")
        s = _array(scalars, "scalars", (None,), "float")
        f = [("scalars", s)] + _fields(fields, None)
        return Mesh._built(_native.Mesh.from_arrays(name, p, t, f, None))

    @staticmethod
    def from_cells(
        points: Any,
        cell_types: Any,
        offsets: Any,
        connectivity: Any,
        fields: Optional[Mapping[str, Any]] = None,
        *,
        field: Optional[str] = None,
        name: str = "cells",
    ) -> "Mesh":
        """A mesh of VTK cells: ``cell_types`` (C,) VTK type ids,
        ``offsets`` (C + 1,) into ``connectivity``, split into tetrahedra as
        tetcast's VTK readers split them (hexahedra, voxels, wedges and
        pyramids conformingly; lower-dimensional cells skipped)."""
        p = _array(points, "points", (None, 3), "float")
        ty = _array(cell_types, "cell types", (None,), "int")
        off = _array(offsets, "offsets", (None,), "int")
        conn = _array(connectivity, "connectivity", (None,), "int")
        f = _fields(fields, None)
        return Mesh._built(_native.Mesh.from_cells(name, p, ty, off, conn, f, field))

    @staticmethod
    def from_pyvista(grid: Any, field: Optional[str] = None) -> "Mesh":
        """A mesh of a PyVista dataset (an ``UnstructuredGrid``, or anything
        that casts to one), mixed cells split as the VTK reader splits them.
        Its one-component point arrays are the fields; the active one is
        ``field``, else the grid's active scalars, else the first."""
        try:
            import pyvista
        except ImportError:
            raise ImportError("Mesh.from_pyvista needs pyvista (pip install pyvista)") from None
        if not isinstance(grid, pyvista.UnstructuredGrid):
            grid = grid.cast_to_unstructured_grid()
        pd = grid.point_data
        fields = {k: np.asarray(pd[k]) for k in pd.keys() if np.asarray(pd[k]).ndim == 1}
        if field is None and pd.active_scalars_name in fields:
            field = pd.active_scalars_name
        return Mesh.from_cells(
            grid.points,
            grid.celltypes,
            grid.cell_offsets if hasattr(grid, "cell_offsets") else grid.offset,
            grid.cell_connectivity,
            fields,
            field=field,
            name="pyvista grid",
        )

    @staticmethod
    def from_meshio(mesh: Any, field: Optional[str] = None) -> "Mesh":
        """A mesh of a ``meshio.Mesh``: tetra, hexahedron, wedge and pyramid
        blocks split as the VTK reader splits them (vertex, line, triangle
        and quad blocks skipped). Its one-component point data are the
        fields; the active one is ``field``, else the first."""
        try:
            import meshio  # noqa: F401
        except ImportError:
            raise ImportError("Mesh.from_meshio needs meshio (pip install meshio)") from None
        types, sizes, conn = [], [], []
        for block in mesh.cells:
            vtk = _MESHIO_VTK.get(block.type)
            if vtk is None:
                known = ", ".join(_MESHIO_VTK)
                raise InputError(f"meshio mesh: cell type {block.type!r} is not one tetcast reads ({known})")
            data = np.asarray(block.data)
            types.append(np.full(len(data), vtk, dtype=np.int64))
            sizes.append(np.full(len(data), data.shape[1] if data.ndim == 2 else 0, dtype=np.int64))
            conn.append(data.reshape(-1))
        offsets = np.concatenate([[0], np.cumsum(np.concatenate(sizes or [np.zeros(0, np.int64)]))])
        fields = {}
        for k, v in mesh.point_data.items():
            v = np.asarray(v)
            if v.ndim == 2 and v.shape[1] == 1:
                v = v[:, 0]
            if v.ndim == 1:
                fields[k] = v
        return Mesh.from_cells(
            mesh.points,
            np.concatenate(types or [np.zeros(0, np.int64)]),
            offsets,
            np.concatenate(conn or [np.zeros(0, np.int64)]),
            fields,
            field=field,
            name="meshio mesh",
        )

    @staticmethod
    def _built(native: _native.Mesh) -> "Mesh":
        import warnings

        for w in native.warnings:
            warnings.warn(f"{native.name}: {w}", stacklevel=3)
        return Mesh(native)

    # -- what it holds ----------------------------------------------------

    @property
    def name(self) -> str:
        """The file it was read from, ``"demo"``, or the arrays' name."""
        return self._m.name

    @property
    def points(self) -> np.ndarray:
        """Vertex positions, float32 (N, 3) (a copy)."""
        return self._m.points

    @property
    def tets(self) -> np.ndarray:
        """Tetrahedra as point ids, uint32 (M, 4), each positively oriented
        (a copy; cells that repeat a vertex are not in it)."""
        return self._m.tets

    @property
    def fields(self) -> "dict[str, np.ndarray]":
        """The point fields, {name: float32 (N,)}, in order (copies)."""
        return dict(self._m.fields)

    @property
    def active_field(self) -> Optional[str]:
        """The name of the field that is rendered."""
        return self._m.active_field

    @property
    def scalars(self) -> Optional[np.ndarray]:
        """The active field's values, float32 (N,), or ``None``."""
        name = self.active_field
        return None if name is None else self.fields[name]

    def info(self) -> "dict[str, Any]":
        """The ``tetcast info`` counts: vertices, tetrahedra, faces,
        boundary faces and vertices, zero-volume, inverted, reoriented and
        dropped cells, bounds, diagonal, volume and the fields with their
        ranges."""
        d = json.loads(self._m.info_json())
        d["name"] = self.name
        d["load_time_ms"] = self._m.load_time * 1e3
        return d

    def convert(self, path: PathLike) -> None:
        """Write the mesh as ``.vtu`` (every field) or ``.off`` (the active
        field), as ``tetcast convert`` does."""
        self._m.convert(os.fspath(path))

    # -- rendering ----------------------------------------------------------

    def _level(self, lod: Optional[int], lod_file: Optional[PathLike]) -> _native.Mesh:
        if not lod:
            return self._m
        return self._m.level(int(lod), _path(lod_file))

    def render(self, camera: Spec = None, tf: Spec = None, size: Size = (512, 512), **options: Any) -> np.ndarray:
        """One frame, as ``tetcast render --exr`` writes it: float32
        (height, width, 4) holding the raw premultiplied colour and opacity
        (C, A) before the background, or for ``quantity="thickness"`` or
        ``"crossings"`` the quantity in channel 0.

        Options (keywords), as ``tetcast render`` takes them:
        ``quantity`` (``color``, ``thickness``, ``crossings``),
        ``optics`` (``emission-absorption`` or ``ea``, ``absorption``,
        ``emission``, ``mip``), ``background`` (r, g, b in [0, 1]; black,
        white for absorption), ``eps`` (early ray termination at opacity
        1 - eps), ``block=P`` (one ray per P x P block, rebuilt by
        ``reconstruct``: ``nearest``, ``bilinear``, or ``adaptive`` with P
        as the ray budget), ``deadline_ms`` (an anytime frame), ``lod=N``
        (level N of the mesh's level-of-detail pyramid, from ``lod_file``,
        else the cache folder, built there when missing), ``threads`` (0:
        all cores) and ``lazy``. The GIL is released while it renders.
        """
        return self._frame(camera, tf, size, False, **options)

    def render_png(self, camera: Spec = None, tf: Spec = None, size: Size = (512, 512), **options: Any) -> np.ndarray:
        """One frame as ``tetcast render --png`` writes it: uint8
        (height, width, 3), round(255 clamp(C + (1 - A) background)), or a
        quantity as grey scaled by the frame's maximum. Options as
        :meth:`render`."""
        return self._frame(camera, tf, size, True, **options)

    def _frame(
        self,
        camera: Spec,
        tf: Spec,
        size: Size,
        rgb8: bool,
        *,
        lod: Optional[int] = None,
        lod_file: Optional[PathLike] = None,
        threads: int = 0,
        lazy: bool = False,
        **knobs: Any,
    ) -> np.ndarray:
        m = self._level(lod, lod_file)
        cam, tfs = _source(camera, "camera"), _source(tf, "transfer function")
        return _native.render(m, cam, tfs, _size(size), _knobs(**knobs), threads, lazy, rgb8)

    def renderer(
        self,
        size: Size = (512, 512),
        *,
        lod: Optional[int] = None,
        lod_file: Optional[PathLike] = None,
        threads: int = 0,
        lazy: bool = False,
    ) -> "Renderer":
        """A :class:`Renderer` of this mesh (or its level ``lod``) for
        frames of up to ``size``, which keeps its buffers across frames."""
        return Renderer(self, size, lod=lod, lod_file=lod_file, threads=threads, lazy=lazy)


class Renderer:
    """A renderer kept across frames: every buffer a frame needs is made
    once, for frames of up to its ``size``. For loops::

        r = mesh.renderer(size=(512, 512))
        for cam in cameras:
            image = r.render(cam, tf)

    The GIL is released while it renders. Threads sharing one renderer take
    turns; give each thread its own to render at once.
    """

    __slots__ = ("_r", "mesh")

    def __init__(
        self,
        mesh: Mesh,
        size: Size = (512, 512),
        *,
        lod: Optional[int] = None,
        lod_file: Optional[PathLike] = None,
        threads: int = 0,
        lazy: bool = False,
    ) -> None:
        self.mesh = mesh
        self._r = _native.Renderer(mesh._level(lod, lod_file), _size(size), threads, lazy)

    @property
    def size(self) -> Tuple[int, int]:
        """The largest (and default) frame, (width, height)."""
        w, h = self._r.size.lower().split("x")
        return (int(w), int(h))

    def render(self, camera: Spec = None, tf: Spec = None, *, size: Optional[Size] = None, **options: Any) -> np.ndarray:
        """One frame, float32 (height, width, 4), as :meth:`Mesh.render`
        (``size``: at most the renderer's, by default its own; the other
        options but ``lod``, ``threads`` and ``lazy``, which the renderer
        fixes)."""
        return self._frame(camera, tf, size, False, options)

    def render_png(self, camera: Spec = None, tf: Spec = None, *, size: Optional[Size] = None, **options: Any) -> np.ndarray:
        """One frame, uint8 (height, width, 3), as :meth:`Mesh.render_png`."""
        return self._frame(camera, tf, size, True, options)

    def _frame(self, camera: Spec, tf: Spec, size: Optional[Size], rgb8: bool, knobs: dict) -> np.ndarray:
        cam, tfs = _source(camera, "camera"), _source(tf, "transfer function")
        return self._r.render(cam, tfs, _knobs(**knobs), None if size is None else _size(size), rgb8)


def read(path: PathLike, field: Optional[str] = None, q: Optional[PathLike] = None) -> Mesh:
    """Read a mesh as ``tetcast`` does: ``.vtk``, ``.vtu``, ``.off``, PLOT3D
    XYZ (with its Q file ``q``, by default the one beside it), or
    ``"demo"`` for the embedded demo scene; ``field`` is made active.
    Reader warnings go to stderr, as the command line prints them."""
    return Mesh(_native.Mesh.read(os.fspath(path), field, _path(q)))


def _motion(deg_per_s: float, elevation: float, seconds: Optional[float]) -> dict:
    return {
        "deg_per_s": float(deg_per_s),
        "elevation": float(elevation),
        "seconds": None if seconds is None else float(seconds),
    }


def camera_path(
    kind: str,
    mesh: Mesh,
    size: Size = (512, 512),
    *,
    deg_per_s: float = 45.0,
    elevation: float = 25.0,
    seconds: Optional[float] = None,
) -> "dict[str, Any]":
    """A generated camera path around ``mesh``, as ``tetcast path`` writes
    it: ``{"size": [w, h], "keyframes": [{"t": ..., "camera": {...}}, ...]}``.
    ``kind``: ``orbit``, ``zoom`` or ``stop-and-go``; ``seconds`` defaults
    to 4 (stop-and-go: 3)."""
    text = _native.camera_path(kind, mesh._m, _size(size), _motion(deg_per_s, elevation, seconds))
    return json.loads(text)


def replay(
    mesh: Mesh,
    path: Union[str, Mapping[str, Any], "os.PathLike[str]"] = "orbit",
    hz: float = 30.0,
    size: Optional[Size] = None,
    controller: str = "tetcast",
    *,
    tf: Spec = None,
    deg_per_s: float = 45.0,
    elevation: float = 25.0,
    seconds: Optional[float] = None,
    levels: bool = True,
    lod_file: Optional[PathLike] = None,
    errors: Optional[PathLike] = None,
    check_exact: bool = False,
    frames_out: Optional[PathLike] = None,
    threads: int = 0,
    lazy: bool = False,
) -> "dict[str, Any]":
    """Replay a camera path at ``hz`` under a frame controller, as
    ``tetcast replay`` does, and return its JSON report as a dict
    (``summary`` and one record per frame in ``frames``).

    ``path``: ``orbit``, ``zoom``, ``stop-and-go`` (generated around the
    mesh, with ``deg_per_s``, ``elevation``, ``seconds``), a path file, or a
    path dict (from :func:`camera_path`). ``controller``: ``tetcast``,
    ``tetcast-fit``, ``vtk-rule``, ``fixed:P`` or ``fixed:L,P``. With
    ``levels`` the mesh's level-of-detail pyramid is in the loop (from
    ``lod_file``, else the cache folder, built there when missing).
    Frames are timed on the wall clock, so the report is a measurement.
    """
    path_json = None
    if isinstance(path, Mapping):
        path_json, path = json.dumps(dict(path), allow_nan=False), "camera path (dict)"
    with tempfile.TemporaryDirectory(prefix="tetcast-") as tmp:
        tf_arg = _source(tf, "transfer function")
        tf_file = None
        if tf_arg is not None and tf_arg[0] == "json":
            # The replay reads its transfer function from a file.
            tf_file = os.path.join(tmp, "tf.json")
            with open(tf_file, "w") as f:
                f.write(tf_arg[1])
        elif tf_arg is not None:
            tf_file = tf_arg[1]
        options = {
            "path": os.fspath(path),
            "path_json": path_json,
            "hz": float(hz),
            "size": None if size is None else _size(size),
            "controller": controller,
            "tf": tf_file,
            "motion": _motion(deg_per_s, elevation, seconds),
            "lazy": lazy,
            "threads": threads,
            "levels": levels,
            "lod_file": _path(lod_file),
            "errors": _path(errors),
            "check_exact": check_exact,
            "frames_out": _path(frames_out),
        }
        return json.loads(_native.replay(mesh._m, options))
