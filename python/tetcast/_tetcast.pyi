"""Type stubs of the native module ``tetcast._tetcast``.

It is the package's private half: use the ``tetcast`` package, which gives
these functions their pythonic arguments (numpy arrays of any dtype, dicts,
tuples) and documentation. Here every value is already of the one type the
native code takes.
"""

from os import PathLike
from typing import Optional, TypedDict

import numpy as np
import numpy.typing as npt

# ("json", text) or ("file", path); None for auto.
_Source = Optional[tuple[str, str]]
_Path = str | PathLike[str]

class _Knobs(TypedDict):
    quantity: str
    optics: str
    background: Optional[str]
    eps: Optional[float]
    block: Optional[int]
    reconstruct: str
    deadline_ms: Optional[float]

class _Motion(TypedDict):
    deg_per_s: float
    elevation: float
    seconds: Optional[float]

class _ReplayOptions(TypedDict):
    path: str
    path_json: Optional[str]
    hz: float
    size: Optional[str]
    controller: str
    tf: Optional[str]
    motion: _Motion
    lazy: bool
    threads: int
    levels: bool
    lod_file: Optional[_Path]
    errors: Optional[_Path]
    check_exact: bool
    frames_out: Optional[_Path]

class Mesh:
    @staticmethod
    def read(path: str, field: Optional[str] = None, q: Optional[_Path] = None) -> Mesh: ...
    @staticmethod
    def from_arrays(
        name: str,
        points: npt.NDArray[np.float32],
        tets: npt.NDArray[np.int64],
        fields: list[tuple[str, npt.NDArray[np.float32]]],
        field: Optional[str] = None,
    ) -> Mesh: ...
    @staticmethod
    def from_cells(
        name: str,
        points: npt.NDArray[np.float32],
        types: npt.NDArray[np.int64],
        offsets: npt.NDArray[np.int64],
        connectivity: npt.NDArray[np.int64],
        fields: list[tuple[str, npt.NDArray[np.float32]]],
        field: Optional[str] = None,
    ) -> Mesh: ...
    @property
    def name(self) -> str: ...
    @property
    def vertex_count(self) -> int: ...
    @property
    def tet_count(self) -> int: ...
    @property
    def points(self) -> npt.NDArray[np.float32]: ...
    @property
    def tets(self) -> npt.NDArray[np.uint32]: ...
    @property
    def fields(self) -> list[tuple[str, npt.NDArray[np.float32]]]: ...
    @property
    def active_field(self) -> Optional[str]: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def load_time(self) -> float: ...
    def info_json(self) -> str: ...
    def convert(self, path: _Path) -> None: ...
    def level(self, lod: int, lod_file: Optional[_Path] = None) -> Mesh: ...

class Renderer:
    def __init__(self, mesh: Mesh, size: str, threads: int = 0, lazy: bool = False) -> None: ...
    @property
    def size(self) -> str: ...
    def render(
        self,
        camera: _Source,
        tf: _Source,
        knobs: _Knobs,
        size: Optional[str] = None,
        rgb8: bool = False,
    ) -> npt.NDArray[np.float32] | npt.NDArray[np.uint8]: ...

def render(
    mesh: Mesh,
    camera: _Source,
    tf: _Source,
    size: str,
    knobs: _Knobs,
    threads: int = 0,
    lazy: bool = False,
    rgb8: bool = False,
) -> npt.NDArray[np.float32] | npt.NDArray[np.uint8]: ...
def camera_path(kind: str, mesh: Mesh, size: str, motion: _Motion) -> str: ...
def replay(mesh: Mesh, options: _ReplayOptions) -> str: ...
