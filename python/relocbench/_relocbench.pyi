"""Type stub of the native module ``relocbench._relocbench`` (use the ``relocbench`` package: it
checks arguments and converts dtypes before calling these)."""

from os import PathLike
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

KTuple = Tuple[float, float, float, float, int, int]  # fx, fy, cx, cy, width, height
Columns = Tuple[List[str], List[List[float]]]
_Path = Union[str, PathLike[str]]

class RelocbenchError(RuntimeError):
    """A failure of the machine or device (no adapter, GPU error, device limit) or an internal error."""

class Gpu:
    """A GPU device, or lavapipe (software Vulkan). ``adapter``: ``"auto"`` (the environment
    variable ``RELOCBENCH_ADAPTER`` = ``cpu``/``gpu`` when set, else a real GPU when there is one),
    ``"gpu"`` or ``"cpu"``."""
    def __init__(self, adapter: str = "auto") -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def kind(self) -> str:
        """``"discrete-gpu"``, ``"integrated-gpu"``, ``"virtual-gpu"``, ``"cpu"`` or ``"other"``."""
    @property
    def backend(self) -> str: ...
    @property
    def driver(self) -> str: ...
    @property
    def is_cpu(self) -> bool: ...

class Model:
    @staticmethod
    def load(path: _Path) -> Tuple[Model, List[str]]: ...
    @staticmethod
    def from_arrays(
        vertices: npt.NDArray[np.float32],
        faces: npt.NDArray[np.uint32],
        uv: Optional[npt.NDArray[np.float32]] = None,
        texture: Optional[npt.NDArray[np.uint8]] = None,
        colors: Optional[npt.NDArray[np.uint8]] = None,
        instance_ids: Optional[npt.NDArray[np.uint32]] = None,
        name: str = "arrays",
    ) -> Model: ...
    @property
    def name(self) -> str: ...
    @property
    def vertex_count(self) -> int: ...
    @property
    def triangle_count(self) -> int: ...
    @property
    def vertices(self) -> npt.NDArray[np.float32]: ...
    @property
    def faces(self) -> npt.NDArray[np.uint32]: ...
    @property
    def uv(self) -> Optional[npt.NDArray[np.float32]]: ...
    @property
    def texture(self) -> Optional[npt.NDArray[np.uint8]]: ...
    @property
    def colors(self) -> Optional[npt.NDArray[np.uint8]]: ...
    @property
    def instance_ids(self) -> Optional[npt.NDArray[np.uint32]]: ...

class Renderer:
    def __init__(self, gpu: Gpu, near: float = 0.05, far: float = 100.0) -> None: ...
    def upload(self, model: Model) -> Scene: ...

class Scene:
    @property
    def triangle_count(self) -> int: ...
    def render(
        self, poses: npt.NDArray[np.float64], k: KTuple, color: bool, depth: bool, ids: bool, batched: bool
    ) -> Tuple[Optional[npt.NDArray[np.uint8]], Optional[npt.NDArray[np.float32]], Optional[npt.NDArray[np.uint32]]]: ...

class Report:
    def json(self) -> str: ...
    def table_text(self) -> str: ...
    def problems_text(self) -> str: ...
    @property
    def dcre_backend(self) -> str: ...
    def errors(
        self, i: int
    ) -> Tuple[List[str], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]: ...
    def write_to(self, out: _Path, stats: Optional[_Path] = None) -> List[str]: ...

def dcre_batch(
    depths: npt.NDArray[np.float32], k: KTuple, gts: npt.NDArray[np.float64], preds: npt.NDArray[np.float64],
    backend: str, gpu: Optional[Gpu] = None, strict: bool = False,
) -> npt.NDArray[np.float64]: ...
def dcre_many(
    depth: npt.NDArray[np.float32], k: KTuple, gt: npt.NDArray[np.float64], preds: npt.NDArray[np.float64],
    backend: str, gpu: Optional[Gpu] = None, strict: bool = False,
) -> npt.NDArray[np.float64]: ...
def dcre_map(
    depth: npt.NDArray[np.float32], k: KTuple, gt: npt.NDArray[np.float64], pred: npt.NDArray[np.float64],
    backend: str, gpu: Optional[Gpu] = None, strict: bool = False,
) -> npt.NDArray[np.float32]: ...
def pose_errors(
    gts: npt.NDArray[np.float64], preds: npt.NDArray[np.float64]
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def change_measures(
    rescan: Scene, reference: Scene, pose: npt.NDArray[np.float64], k: KTuple
) -> Tuple[float, float, Optional[float], Optional[float]]: ...
def variance_of_laplacian(image: npt.NDArray[np.uint8], gpu: Optional[Gpu] = None) -> float: ...
def context_volume(depth: npt.NDArray[np.float32], k: KTuple, stride: int) -> float: ...
def pose_novelty(
    depth: npt.NDArray[np.float32], k: KTuple, gt: npt.NDArray[np.float64], train: npt.NDArray[np.float64],
    backend: str, gpu: Optional[Gpu] = None,
) -> float: ...
def evaluate(
    data: _Path,
    predictions: Sequence[Tuple[str, Optional[str], Optional[List[str]], Optional[npt.NDArray[np.float64]]]],
    split: Optional[str] = None, sequences: Optional[List[str]] = None, depth: str = "auto",
    strict_dcre: bool = False, lenient: bool = False, gpu: Optional[Gpu] = None,
    threads: Optional[int] = None, backend: Optional[str] = None, progress: bool = False,
    scan_ids: Optional[_Path] = None,
) -> Tuple[Report, List[str]]: ...
def statistics(
    data: _Path, split: Optional[str] = None, sequences: Optional[List[str]] = None, out: Optional[_Path] = None,
    approx_novelty: bool = False, context_stride: int = 2, chunk: int = 16, gpu: Optional[Gpu] = None,
    progress: bool = False,
) -> Tuple[List[str], Columns]: ...
def read_stats(path: _Path) -> Columns: ...
def synth_generate(
    out: _Path, size: str = "small", seed: int = 1, frames: Optional[int] = None, scenes: Optional[int] = None,
    image_size: Optional[Tuple[int, int]] = None, splits: Optional[List[str]] = None, gpu: Optional[Gpu] = None,
    progress: bool = False,
) -> Tuple[str, int, int, int, int, int]: ...
def synth_room_model(seed: int) -> Model: ...
def synth_simulate(
    data: _Path, kind: str, split: Optional[str] = None, sequences: Optional[List[str]] = None, seed: int = 1
) -> Tuple[List[str], npt.NDArray[np.float64]]: ...
def relocalize(
    data: _Path, out: _Path, split: str = "val", gpu: Optional[Gpu] = None
) -> Tuple[List[str], int, List[int], str]: ...
def read_poses(
    path: str, format: Optional[str] = None, lenient: bool = False
) -> Tuple[str, str, List[str], npt.NDArray[np.float64], List[Optional[float]], List[Optional[float]], List[int]]: ...
def score_protocols(
    method: str, protocols: List[str], ground_truth: npt.NDArray[np.float64], estimates: npt.NDArray[np.float64],
    scenes: List[str], confidence: Optional[List[float]], intrinsics: Optional[List[Tuple[float, float, float, float, int, int]]],
    options: Any,
) -> str: ...
def set_log_level(level: str) -> None:
    """Which crate messages reach stderr: ``"off"``, ``"error"``, ``"warn"`` (default), ``"info"``, ``"debug"``."""
