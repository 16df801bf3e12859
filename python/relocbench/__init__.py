"""relocbench: the RIO10 re-localization benchmark with numpy in and out.

Headless renders of textured, instance-labelled scans (colour ``R_C``, depth ``R_D``, instance ids
``R_S``) on any Vulkan device or on lavapipe (Mesa's software Vulkan), and the benchmark's measures
(DCRE, pose errors, scene change, frame difficulty) and evaluation (Table 3), from the Rust crate
``relocbench``.

Conventions (the crate's docs/conventions.md):

* poses are **camera-to-world** 4×4 ``float64`` matrices, metres, OpenCV camera frame (x right,
  y down, z forward);
* ``K`` is the 3×3 pinhole matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels, pixel
  ``(c, r)`` has its centre at ``(c, r)`` (integers), no skew;
* depth is **z-depth** (not ray length) in metres, ``float32``, 0 = no surface;
* colour is RGBA ``uint8``; instance ids are ``uint32``, 0 = none;
* images are indexed ``[row, column]`` (shape ``(H, W)``).

Errors: invalid arguments raise ``ValueError``; unreadable input files raise ``FileNotFoundError``
/ ``OSError`` (or ``ValueError`` for a malformed file) with the crate's message naming the file and
line; device failures raise :class:`RelocbenchError`. Long work runs with the GIL released.
Progress output is off unless ``progress=True``; the crate's warnings go to stderr
(:func:`set_log_level` silences them).
"""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any, Dict, Iterable, List, Mapping, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from . import _relocbench as _n
from ._relocbench import Gpu, RelocbenchError, set_log_level

__version__ = _n.__version__

__all__ = [
    "Gpu",
    "Model",
    "Renderer",
    "Scene",
    "Images",
    "ChangeMeasures",
    "Summary",
    "MethodResult",
    "Evaluation",
    "RelocbenchError",
    "RIO10_K",
    "RIO10_SIZE",
    "dcre",
    "dcre_many",
    "dcre_map",
    "dcre_batch",
    "pose_errors",
    "change_measures",
    "variance_of_laplacian",
    "context_volume",
    "pose_novelty",
    "evaluate",
    "statistics",
    "read_stats",
    "relocalize",
    "set_log_level",
    "synth",
    "protocols",
]

#: Typical RIO10 intrinsics (portrait 540×960): ``fx=756.0 fy=756.8 cx=270.4 cy=492.9``.
RIO10_K = np.array([[756.0, 0.0, 270.4], [0.0, 756.8, 492.9], [0.0, 0.0, 1.0]])
#: ``(width, height)`` of RIO10's images.
RIO10_SIZE = (540, 960)

PathLike = Union[str, "os.PathLike[str]"]

# ---------------------------------------------------------------------------------------------
# Argument checks: every public function converts and checks here, so the native layer gets
# C-contiguous arrays of the exact dtype it takes.


def _real_array(x: Any, what: str, dtype: Any) -> np.ndarray:
    a = np.asarray(x)
    if a.dtype.kind not in "fiu" or a.dtype == np.bool_:
        raise ValueError(f"{what}: expected a real numeric array, got dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=dtype)


def _poses(x: Any, what: str = "pose", batched: Optional[bool] = None) -> np.ndarray:
    """(4,4) or (N,4,4) camera-to-world float64, finite, last row (0,0,0,1)."""
    a = _real_array(x, what, np.float64)
    if a.ndim == 2 and batched is not True:
        a = a[None]
    elif not (a.ndim == 3 and batched is not False):
        want = "(4, 4)" if batched is False else "(N, 4, 4)" if batched else "(4, 4) or (N, 4, 4)"
        raise ValueError(f"{what}: expected shape {want}, got {a.shape}")
    if a.shape[1:] != (4, 4):
        raise ValueError(f"{what}: expected 4×4 matrices, got shape {a.shape}")
    bad = ~np.isfinite(a).all(axis=(1, 2))
    if bad.any():
        raise ValueError(f"{what}: matrix {int(np.argmax(bad))} has non-finite entries")
    last = np.abs(a[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1) > 1e-9
    if last.any():
        raise ValueError(f"{what}: matrix {int(np.argmax(last))} is not a rigid transform (last row must be 0 0 0 1)")
    return np.ascontiguousarray(a)


def _intrinsics(K: Any, width: int, height: int) -> Tuple[float, float, float, float, int, int]:
    k = _real_array(K, "K", np.float64)
    if k.shape != (3, 3):
        raise ValueError(f"K: expected a 3×3 matrix, got shape {k.shape}")
    if not np.isfinite(k).all():
        raise ValueError("K: non-finite entries")
    if k[0, 1] != 0 or k[1, 0] != 0 or k[2, 0] != 0 or k[2, 1] != 0 or k[2, 2] != 1:
        raise ValueError("K: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew)")
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name}: expected a positive integer, got {v!r}")
    return (float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]), int(width), int(height))


def _depth(x: Any, what: str = "depth", ndim: int = 2) -> np.ndarray:
    a = np.asarray(x)
    if a.dtype.kind != "f":
        raise ValueError(f"{what}: expected a float array of metres, got dtype {a.dtype}")
    if a.ndim != ndim:
        raise ValueError(f"{what}: expected {ndim} dimensions, got shape {a.shape}")
    a = np.ascontiguousarray(a, dtype=np.float32)
    if not np.isfinite(a).all():
        raise ValueError(f"{what}: contains non-finite values (use 0 for no depth)")
    if (a < 0).any():
        raise ValueError(f"{what}: contains negative depths")
    return a


def _rgba(x: Any, what: str) -> np.ndarray:
    a = np.asarray(x)
    if a.dtype != np.uint8:
        raise ValueError(f"{what}: expected dtype uint8, got {a.dtype}")
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise ValueError(f"{what}: expected shape (H, W, 3) or (H, W, 4), got {a.shape}")
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"{what}: empty image")
    if a.shape[2] == 3:
        a = np.concatenate([a, np.full(a.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return np.ascontiguousarray(a)


def _gpu_arg(gpu: Optional[Gpu]) -> Optional[Gpu]:
    if gpu is not None and not isinstance(gpu, Gpu):
        raise ValueError(f"gpu: expected a relocbench.Gpu, got {type(gpu).__name__}")
    return gpu


# ---------------------------------------------------------------------------------------------
# Models and rendering


class Model:
    """A triangle mesh on the CPU: positions (metres, world frame), triangles, and optionally UVs
    with a texture, per-vertex RGBA colours and per-vertex instance ids (a triangle takes the id
    of its first vertex).

    Build with :meth:`load` or :meth:`from_arrays`; upload with :meth:`Renderer.upload`.
    """

    __slots__ = ("_m", "warnings")

    def __init__(self, native: Any, warnings: Sequence[str] = ()) -> None:
        self._m = native
        #: Problems the loader worked around (each also went to stderr as a warning).
        self.warnings: List[str] = list(warnings)

    @staticmethod
    def load(path: PathLike) -> "Model":
        """Loads ``.obj`` (with its MTL, texture, and ``labels.ply`` beside it for instance ids),
        ``.ply`` or ``.gltf``/``.glb``. Raises ``FileNotFoundError``/``ValueError`` naming the file
        (and line) on unreadable or malformed input."""
        native, warnings = _n.Model.load(os.fspath(path))
        return Model(native, warnings)

    @staticmethod
    def from_arrays(
        vertices: Any,
        faces: Any,
        uv: Any = None,
        texture: Any = None,
        instance_ids: Any = None,
        colors: Any = None,
        name: str = "arrays",
    ) -> "Model":
        """A model from arrays.

        ``vertices`` (N, 3) metres (stored as float32); ``faces`` (M, 3) integer vertex indices;
        ``uv`` (N, 2) texture coordinates with ``(0, 0)`` at the **top-left** of the texture
        (image convention; flip ``v`` of OpenGL-style UVs: ``v' = 1 - v``), with ``texture``
        (H, W, 3 or 4) uint8; ``instance_ids`` (N,) non-negative integers (0 = none);
        ``colors`` (N, 3 or 4) uint8 per-vertex colours (used where there is no texture).
        """
        v = _real_array(vertices, "vertices", np.float32)
        if v.ndim != 2 or v.shape[1] != 3:
            raise ValueError(f"vertices: expected shape (N, 3), got {v.shape}")
        if not np.isfinite(v).all():
            raise ValueError("vertices: contains non-finite values")
        f = np.asarray(faces)
        if f.dtype.kind not in "iu":
            raise ValueError(f"faces: expected an integer array, got dtype {f.dtype}")
        if f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"faces: expected shape (M, 3), got {f.shape}")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(f"faces: indices must be in 0..{len(v) - 1}")
        f = np.ascontiguousarray(f, dtype=np.uint32)
        uv_a = tex_a = ids_a = col_a = None
        if uv is not None:
            uv_a = _real_array(uv, "uv", np.float32)
            if uv_a.shape != (len(v), 2):
                raise ValueError(f"uv: expected shape ({len(v)}, 2), got {uv_a.shape}")
            if not np.isfinite(uv_a).all():
                raise ValueError("uv: contains non-finite values")
        if texture is not None:
            tex_a = _rgba(texture, "texture")
        if (uv_a is None) != (tex_a is None):
            raise ValueError("uv and texture go together: give both or neither")
        if instance_ids is not None:
            ids = np.asarray(instance_ids)
            if ids.dtype.kind not in "iu" or ids.shape != (len(v),):
                raise ValueError(f"instance_ids: expected ({len(v)},) integers, got {ids.dtype} {ids.shape}")
            if ids.size and (ids.min() < 0 or ids.max() > 0xFFFFFFFF):
                raise ValueError("instance_ids: must be in 0..2**32-1")
            ids_a = np.ascontiguousarray(ids, dtype=np.uint32)
        if colors is not None:
            c = np.asarray(colors)
            if c.dtype != np.uint8 or c.ndim != 2 or c.shape[0] != len(v) or c.shape[1] not in (3, 4):
                raise ValueError(f"colors: expected ({len(v)}, 3 or 4) uint8, got {c.dtype} {c.shape}")
            if c.shape[1] == 3:
                c = np.concatenate([c, np.full((len(v), 1), 255, np.uint8)], axis=1)
            col_a = np.ascontiguousarray(c)
        return Model(_n.Model.from_arrays(v, f, uv_a, tex_a, col_a, ids_a, str(name)))

    @property
    def name(self) -> str:
        """A name for messages (the path for loaded models)."""
        return self._m.name

    @property
    def vertex_count(self) -> int:
        return self._m.vertex_count

    @property
    def triangle_count(self) -> int:
        return self._m.triangle_count

    @property
    def vertices(self) -> np.ndarray:
        """(N, 3) float32 positions, metres (a copy)."""
        return self._m.vertices

    @property
    def faces(self) -> np.ndarray:
        """(M, 3) uint32 vertex indices (a copy)."""
        return self._m.faces

    @property
    def uv(self) -> Optional[np.ndarray]:
        """(N, 2) float32 texture coordinates, top-left origin, or None."""
        return self._m.uv

    @property
    def texture(self) -> Optional[np.ndarray]:
        """(H, W, 4) uint8 RGBA texture, or None."""
        return self._m.texture

    @property
    def colors(self) -> Optional[np.ndarray]:
        """(N, 4) uint8 per-vertex colours, or None."""
        return self._m.colors

    @property
    def instance_ids(self) -> Optional[np.ndarray]:
        """(N,) uint32 per-vertex instance ids, or None."""
        return self._m.instance_ids

    def __repr__(self) -> str:
        return repr(self._m)


class Images(NamedTuple):
    """What a render returns; a field is None when its target was not requested.

    ``color`` (H, W, 4) uint8 RGBA; ``depth`` (H, W) float32 z-depth in metres, 0 = no surface;
    ``ids`` (H, W) uint32 instance ids, 0 = none. :meth:`Scene.render_many` adds a leading N axis.
    """

    color: Optional[np.ndarray]
    depth: Optional[np.ndarray]
    ids: Optional[np.ndarray]


_TARGETS = ("color", "depth", "ids")


def _targets(targets: Union[str, Iterable[str]]) -> Tuple[bool, bool, bool]:
    if isinstance(targets, str):
        targets = _TARGETS if targets == "all" else (targets,)
    ts = set(targets)
    unknown = ts - set(_TARGETS)
    if unknown or not ts:
        raise ValueError(f"targets: expected 'all' or a subset of {_TARGETS}, got {sorted(ts)}")
    return ("color" in ts, "depth" in ts, "ids" in ts)


class Scene:
    """A model uploaded to the GPU of a :class:`Renderer`, ready to render from many poses."""

    __slots__ = ("_s", "renderer")

    def __init__(self, native: Any, renderer: "Renderer") -> None:
        self._s = native
        self.renderer = renderer

    @property
    def triangle_count(self) -> int:
        return self._s.triangle_count

    def render(
        self, pose: Any, K: Any, width: int, height: int, targets: Union[str, Iterable[str]] = "all"
    ) -> Images:
        """Renders one camera-to-world ``pose`` (4×4) with intrinsics ``K`` (3×3) at
        ``width × height``; ``targets`` is ``"all"`` or a subset of ``("color", "depth", "ids")``.
        Returns :class:`Images` of shape (H, W[, 4])."""
        k = _intrinsics(K, width, height)
        p = _poses(pose, "pose", batched=False)
        return Images(*self._s.render(p, k, *_targets(targets), False))

    def render_many(
        self, poses: Any, K: Any, width: int, height: int, targets: Union[str, Iterable[str]] = "all"
    ) -> Images:
        """Renders ``poses`` (N, 4, 4) in batches (one submission per 8 frames); arrays have shape
        (N, H, W[, 4])."""
        k = _intrinsics(K, width, height)
        p = _poses(poses, "poses", batched=True)
        return Images(*self._s.render(p, k, *_targets(targets), True))

    def __repr__(self) -> str:
        return repr(self._s)


class Renderer:
    """Renders uploaded models on ``gpu`` (near/far clip planes in metres). Build once, reuse;
    usable from several threads at once."""

    __slots__ = ("_r", "gpu")

    def __init__(self, gpu: Gpu, near: float = 0.05, far: float = 100.0) -> None:
        _gpu_arg(gpu)
        if gpu is None:
            raise ValueError("gpu: a relocbench.Gpu is required")
        self.gpu = gpu
        self._r = _n.Renderer(gpu, float(near), float(far))

    def upload(self, model: Model) -> Scene:
        """Uploads ``model``; raises ``ValueError`` if it is unusable (empty, bad indices, …)."""
        if not isinstance(model, Model):
            raise ValueError(f"model: expected a relocbench.Model, got {type(model).__name__}")
        return Scene(self._r.upload(model._m), self)

    def render(
        self, scene: Scene, pose: Any, K: Any, width: int, height: int, targets: Union[str, Iterable[str]] = "all"
    ) -> Images:
        """Same as ``scene.render(pose, K, width, height, targets)``."""
        return scene.render(pose, K, width, height, targets)

    def render_many(
        self, scene: Scene, poses: Any, K: Any, width: int, height: int, targets: Union[str, Iterable[str]] = "all"
    ) -> Images:
        """Same as ``scene.render_many(poses, K, width, height, targets)``."""
        return scene.render_many(poses, K, width, height, targets)


# ---------------------------------------------------------------------------------------------
# Measures

_BACKENDS = ("auto", "reference", "fast", "gpu")


def _backend(b: str) -> str:
    if b not in _BACKENDS:
        raise ValueError(f"backend: expected one of {_BACKENDS}, got {b!r}")
    return b


def _nan_to_none(v: float) -> Optional[float]:
    return None if np.isnan(v) else float(v)


def dcre(
    depth: Any, K: Any, gt: Any, pred: Any, backend: str = "auto", gpu: Optional[Gpu] = None, strict: bool = False
) -> Optional[float]:
    """DCRE (fraction of the image diagonal) of prediction ``pred`` for the depth ``depth``
    (H, W) metres rendered or measured at the ground-truth pose ``gt``: the mean over pixels with
    depth of the reprojection distance between the two poses, divided by ``√(W² + H²)``.

    ``backend``: ``"reference"`` (f64 CPU), ``"fast"`` (f32 CPU kernel, the public evaluation's
    arithmetic), ``"gpu"`` (WGSL shader, needs ``gpu``), ``"auto"`` (the shader on a real GPU,
    the CPU kernel on lavapipe or without ``gpu``). ``strict``: points behind the predicted camera
    count as error 1. Returns None when no pixel has depth.
    """
    d = _depth(depth)
    k = _intrinsics(K, d.shape[1], d.shape[0])
    g = _poses(gt, "gt", batched=False)[0]
    p = _poses(pred, "pred", batched=False)
    return _nan_to_none(_n.dcre_many(d, k, g, p, _backend(backend), _gpu_arg(gpu), bool(strict))[0])


def dcre_many(
    depth: Any, K: Any, gt: Any, preds: Any, backend: str = "auto", gpu: Optional[Gpu] = None, strict: bool = False
) -> np.ndarray:
    """:func:`dcre` of one depth at ``gt`` against every pose of ``preds`` (N, 4, 4): (N,) float64,
    NaN where undefined."""
    d = _depth(depth)
    k = _intrinsics(K, d.shape[1], d.shape[0])
    g = _poses(gt, "gt", batched=False)[0]
    p = _poses(preds, "preds", batched=True)
    return _n.dcre_many(d, k, g, p, _backend(backend), _gpu_arg(gpu), bool(strict))


def dcre_map(
    depth: Any, K: Any, gt: Any, pred: Any, backend: str = "auto", gpu: Optional[Gpu] = None, strict: bool = False
) -> np.ndarray:
    """Per-pixel DCRE map of prediction ``pred``: (H, W) float32, each pixel's reprojection
    distance between ``gt`` and ``pred`` divided by ``√(W² + H²)`` and capped at 1 (the summand of
    :func:`dcre`), NaN where ``depth`` is 0. ``np.nanmean`` of it is :func:`dcre`. Backends as for
    :func:`dcre`."""
    d = _depth(depth)
    k = _intrinsics(K, d.shape[1], d.shape[0])
    g = _poses(gt, "gt", batched=False)[0]
    p = _poses(pred, "pred", batched=False)[0]
    return _n.dcre_map(d, k, g, p, _backend(backend), _gpu_arg(gpu), bool(strict))


def dcre_batch(
    depths: Any, K: Any, gts: Any, preds: Any, backend: str = "auto", gpu: Optional[Gpu] = None, strict: bool = False
) -> np.ndarray:
    """:func:`dcre` of N frames: ``depths`` (N, H, W) metres with ground truths ``gts`` (N, 4, 4)
    and predictions ``preds`` (N, 4, 4), one intrinsics ``K``. (N,) float64, NaN where undefined."""
    d = _depth(depths, "depths", ndim=3)
    k = _intrinsics(K, d.shape[2], d.shape[1])
    g = _poses(gts, "gts", batched=True)
    p = _poses(preds, "preds", batched=True)
    if not (len(d) == len(g) == len(p)):
        raise ValueError(f"{len(d)} depths, {len(g)} ground-truth poses, {len(p)} predictions: need one each")
    return _n.dcre_batch(d, k, g, p, _backend(backend), _gpu_arg(gpu), bool(strict))


def _check_rotation(a: np.ndarray, what: str) -> None:
    r = a[:, :3, :3]
    err = np.abs(np.einsum("nji,njk->nik", r, r) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(r)
    bad = (err > 1e-3) | (det < 0)
    if bad.any():
        raise ValueError(f"{what}: matrix {int(np.argmax(bad))} has no rotation in its upper-left 3×3")


def pose_errors(gt: Any, pred: Any) -> Tuple[Any, Any]:
    """``(Δt, Δθ)``: distance between the camera centres in metres and rotation angle
    ``2·acos(|q·q̂|)`` in degrees. Poses (4, 4) give two floats; (N, 4, 4) give two (N,) arrays."""
    one = np.ndim(gt) == 2 and np.ndim(pred) == 2
    g, p = _poses(gt, "gt"), _poses(pred, "pred")
    _check_rotation(g, "gt")
    _check_rotation(p, "pred")
    if len(g) != len(p):
        raise ValueError(f"{len(g)} ground-truth poses but {len(p)} predictions")
    t, r = _n.pose_errors(g, p)
    return (float(t[0]), float(r[0])) if one else (t, r)


class ChangeMeasures(NamedTuple):
    """The scene-change measures of two models at one pose (docs/measures.md, scene change).

    ``rho_v`` (NCCOEFF, −1..1, 1 = same image up to brightness/contrast), ``zeta_v`` (NSSD, 0..1,
    0 = identical), ``zeta_s`` (fraction of co-labelled pixels whose ids differ; None when no pixel
    has ids in both), ``zeta_g_mm`` (mean |depth difference| in millimetres over pixels with depth in
    both; None when there is none)."""

    rho_v: float
    zeta_v: float
    zeta_s: Optional[float]
    zeta_g_mm: Optional[float]


def change_measures(rescan: Scene, reference: Scene, pose: Any, K: Any, width: int, height: int) -> ChangeMeasures:
    """Renders ``rescan`` (``M``) and ``reference`` (``M'``), uploaded with the same renderer, at
    ``pose`` and reduces them on the GPU."""
    if not (isinstance(rescan, Scene) and isinstance(reference, Scene)):
        raise ValueError("rescan and reference must be Scenes (Renderer.upload)")
    k = _intrinsics(K, width, height)
    p = _poses(pose, "pose", batched=False)[0]
    return ChangeMeasures(*_n.change_measures(rescan._s, reference._s, p, k))


def variance_of_laplacian(image: Any, gpu: Optional[Gpu] = None) -> float:
    """σ: variance of the 3×3 Laplacian of the grayscale of ``image`` (H, W, 3 or 4) uint8 (OpenCV's
    ``Laplacian(gray, CV_64F).var()``); on ``gpu`` when given, else the f64 CPU reference."""
    return _n.variance_of_laplacian(_rgba(image, "image"), _gpu_arg(gpu))


def context_volume(depth: Any, K: Any, stride: int = 2) -> float:
    """ν: volume in m³ of the convex hull of the back-projected depth pixels (every ``stride``-th
    row and column) and the camera centre."""
    d = _depth(depth)
    if isinstance(stride, bool) or not isinstance(stride, (int, np.integer)) or stride < 1:
        raise ValueError(f"stride: expected a positive integer, got {stride!r}")
    return _n.context_volume(d, _intrinsics(K, d.shape[1], d.shape[0]), int(stride))


def pose_novelty(depth: Any, K: Any, gt: Any, train: Any, backend: str = "auto", gpu: Optional[Gpu] = None) -> float:
    """η: the smallest DCRE **in pixels** (not normalised) of ``depth`` at ``gt`` against every
    training pose ``train`` (N, 4, 4), exact, on the chosen DCRE backend."""
    d = _depth(depth)
    k = _intrinsics(K, d.shape[1], d.shape[0])
    g = _poses(gt, "gt", batched=False)[0]
    t = _poses(train, "train", batched=True)
    if len(t) == 0:
        raise ValueError("train: at least one training pose is needed")
    return _n.pose_novelty(d, k, g, t, _backend(backend), _gpu_arg(gpu))


# ---------------------------------------------------------------------------------------------
# Evaluation


@dataclasses.dataclass(frozen=True)
class Summary:
    """Table 3 of the paper for one method. ``frames`` = p, the ground-truth frames evaluated;
    every fraction divides by p. Metres, degrees, DCRE as a fraction of the image diagonal."""

    method: str
    frames: int
    predicted: int
    e_a: float
    median_translation_m: Optional[float]
    median_rotation_deg: Optional[float]
    e_f_005: float
    e_f_015: float
    na: float
    outliers_a: float
    outliers_f: float
    obj: Optional[float]
    failed: int
    object_relocalized: int
    problems: Dict[str, int]


@dataclasses.dataclass(frozen=True)
class MethodResult:
    """One method's evaluation: its :class:`Summary`, per predicted frame (frame-id order) the
    errors as numpy arrays, and its input problems (kind → ``{"count", "examples"}``)."""

    summary: Summary
    frames: List[str]
    translation_m: np.ndarray
    rotation_deg: np.ndarray
    dcre: np.ndarray
    object_relocalized: np.ndarray
    problems: Dict[str, Dict[str, Any]]


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """The result of :func:`evaluate`."""

    methods: List[MethodResult]
    sequences: List[str]
    frames: int
    with_objects: bool
    depth_source: str
    dcre_backend: str
    dataset_problems: List[str]
    _report: Any = dataclasses.field(repr=False, compare=False)

    @property
    def summary(self) -> Summary:
        """The summary of the only method (``ValueError`` if there are several)."""
        if len(self.methods) != 1:
            raise ValueError(f"{len(self.methods)} methods: use .methods[i].summary")
        return self.methods[0].summary

    def table(self) -> str:
        """Table 3 as the CLI prints it."""
        return self._report.table_text()

    def problems_text(self) -> str:
        """The input problems as the CLI prints them (empty when there are none)."""
        return self._report.problems_text()

    def to_json(self) -> Dict[str, Any]:
        """The report as ``relocbench eval`` writes it to ``summary.json`` (per-frame errors are
        in :attr:`methods`, as they are in ``errors.txt``)."""
        j = json.loads(self._report.json())
        for m in j["methods"]:
            m.pop("errors", None)
        return j

    def write(self, out: PathLike, stats: Optional[PathLike] = None) -> List[str]:
        """Writes every file ``relocbench eval --out`` writes (``summary.json``, ``errors.txt``,
        plots, and the filter table with ``stats``) into ``out``; returns the plot files."""
        return [os.fspath(p) for p in self._report.write_to(os.fspath(out), None if stats is None else os.fspath(stats))]


Predictions = Union[PathLike, Mapping[str, Any], Sequence[Any]]


def _is_pose_dict(d: Mapping[str, Any]) -> bool:
    return all(v is None or np.ndim(v) == 2 for v in d.values())


def _pred_specs(predictions: Predictions) -> List[Tuple[str, Optional[str], Optional[List[str]], Optional[np.ndarray]]]:
    def from_dict(method: str, d: Mapping[str, Any]) -> Tuple[str, None, List[str], np.ndarray]:
        frames = [str(f) for f in d.keys()]
        poses = np.full((len(frames), 4, 4), np.nan)
        for i, (f, p) in enumerate(d.items()):
            if p is None:
                continue
            a = _real_array(p, f"prediction for {f}", np.float64)
            if a.shape != (4, 4):
                raise ValueError(f"prediction for {f}: expected shape (4, 4), got {a.shape}")
            if np.isfinite(a).all():
                _poses(a, f"prediction for {f}", batched=False)
            poses[i] = a
        return (method, None, frames, poses)

    if isinstance(predictions, (str, os.PathLike)):
        return [("", os.fspath(predictions), None, None)]
    if isinstance(predictions, Mapping):
        if _is_pose_dict(predictions):
            return [from_dict("predictions", predictions)]
        out = []
        for method, v in predictions.items():
            if isinstance(v, (str, os.PathLike)):
                raise ValueError("a dict of methods maps names to dicts of frame → 4×4; give file paths as a list")
            if not isinstance(v, Mapping):
                raise ValueError(f"{method}: expected a dict of frame id → 4×4 pose")
            out.append(from_dict(str(method), v))
        return out
    specs = []
    for p in predictions:
        if not isinstance(p, (str, os.PathLike)):
            raise ValueError(f"predictions: expected file paths, got {type(p).__name__}")
        specs.append(("", os.fspath(p), None, None))
    if not specs:
        raise ValueError("predictions: nothing to evaluate")
    return specs


def _selection(split: Optional[str], sequences: Optional[Sequence[str]]) -> Tuple[Optional[str], Optional[List[str]]]:
    if sequences is not None:
        if isinstance(sequences, str):
            sequences = [sequences]
        return None, [str(s) for s in sequences]
    if split not in ("train", "val", "test"):
        raise ValueError(f"split: expected 'train', 'val' or 'test', got {split!r}")
    return split, None


def evaluate(
    data: PathLike,
    predictions: Predictions,
    split: str = "val",
    sequences: Optional[Sequence[str]] = None,
    depth: str = "auto",
    strict_dcre: bool = False,
    lenient: bool = False,
    gpu: Optional[Gpu] = None,
    threads: Optional[int] = None,
    backend: Optional[str] = None,
    scan_ids: Optional[PathLike] = None,
    progress: bool = False,
) -> Evaluation:
    """Scores predictions against the ground truth of a RIO10-layout dataset (as ``relocbench eval``).

    ``predictions``: a prediction file path (RIO10 format: ``seqXX_YY/frame-NNNNNN qw qx qy qz tx ty tz``),
    a list of paths (one method per file, named by the file stem), a dict frame id → 4×4
    camera-to-world pose (None or NaN = no prediction, counted as ``nan_predictions`` like a
    file's NaN line; method name ``"predictions"``), or a dict
    method name → such a dict. ``split`` (``"val"`` by default) or ``sequences`` selects the
    ground-truth frames; ``depth``: ``"auto"`` (the dataset's depth PNGs, else rendered), ``"png"``
    or ``"render"``; ``backend``: the DCRE implementation (see :func:`dcre`, default auto).
    """
    sp, seqs = _selection(split, sequences)
    if depth not in ("auto", "png", "render"):
        raise ValueError(f"depth: expected 'auto', 'png' or 'render', got {depth!r}")
    if backend is not None:
        _backend(backend)
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ValueError(f"threads: expected a positive integer, got {threads!r}")
    report, problems = _n.evaluate(
        os.fspath(data),
        _pred_specs(predictions),
        split=sp,
        sequences=seqs,
        depth=depth,
        strict_dcre=bool(strict_dcre),
        lenient=bool(lenient),
        gpu=_gpu_arg(gpu),
        threads=threads,
        backend=backend,
        progress=bool(progress),
        scan_ids=None if scan_ids is None else os.fspath(scan_ids),
    )
    j = json.loads(report.json())
    methods = []
    for i, m in enumerate(j["methods"]):
        s = dict(m["summary"])
        frames, t, r, d, o = report.errors(i)
        methods.append(
            MethodResult(
                summary=Summary(**s),
                frames=frames,
                translation_m=t,
                rotation_deg=r,
                dcre=d,
                object_relocalized=o,
                problems={kind: lst for kind, lst in m["problems"]},
            )
        )
    return Evaluation(
        methods=methods,
        sequences=j["sequences"],
        frames=j["frames"],
        with_objects=j["with_objects"],
        depth_source=j["depth_source"],
        dcre_backend=report.dcre_backend,
        dataset_problems=list(j["dataset_problems"]) + [p for p in problems],
        _report=report,
    )


# ---------------------------------------------------------------------------------------------
# Statistics

STATS_COLUMNS = ("nssd", "nccoeff", "semantic_change", "geometric_change", "vol", "context", "pose_novelty")


def _stats_dict(cols: Tuple[List[str], List[List[float]]]) -> Dict[str, np.ndarray]:
    frames, values = cols
    out: Dict[str, np.ndarray] = {"frame": np.array(frames, dtype=object)}
    for name, v in zip(STATS_COLUMNS, values):
        out[name] = np.asarray(v, dtype=np.float64)
    return out


def statistics(
    data: PathLike,
    split: str = "val",
    sequences: Optional[Sequence[str]] = None,
    out: Optional[PathLike] = None,
    approx_novelty: bool = False,
    context_stride: int = 2,
    chunk: int = 16,
    gpu: Optional[Gpu] = None,
    progress: bool = False,
) -> Dict[str, np.ndarray]:
    """Per-frame scene-change and difficulty statistics (RIO10 ``stats.txt``) of a selection, as
    ``relocbench stats``. Returns a dict of arrays, one entry per ground-truth frame: ``frame``
    (ids), ``nssd`` (ζ_v), ``nccoeff`` (ρ_v), ``semantic_change`` (ζ_s), ``geometric_change`` (ζ_g,
    **millimetres**), ``vol`` (σ), ``context`` (ν, m³), ``pose_novelty`` (η, pixels); NaN =
    undefined. With ``out``, also writes ``stats.txt`` there and returns the values as written."""
    sp, seqs = _selection(split, sequences)
    for name, v in (("context_stride", context_stride), ("chunk", chunk)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name}: expected a positive integer, got {v!r}")
    problems, cols = _n.statistics(
        os.fspath(data),
        split=sp,
        sequences=seqs,
        out=None if out is None else os.fspath(out),
        approx_novelty=bool(approx_novelty),
        context_stride=context_stride,
        chunk=chunk,
        gpu=_gpu_arg(gpu),
        progress=bool(progress),
    )
    return _stats_dict(cols)


def read_stats(path: PathLike) -> Dict[str, np.ndarray]:
    """Reads a ``stats.txt`` into the dict of arrays :func:`statistics` returns."""
    return _stats_dict(_n.read_stats(os.fspath(path)))


def relocalize(
    data: PathLike, out: PathLike, split: str = "val", gpu: Optional[Gpu] = None
) -> Dict[str, Any]:
    """The random-ferns + ICP baseline re-localizer (docs/baseline.md) on a split, as
    ``relocbench relocalize``: writes ``out/ferns.txt`` and ``out/ferns_icp.txt`` and returns
    ``{"files": [...], "frames": n, "predicted": {"ferns": k, "ferns_icp": k}, "report": str}``
    (the report: milliseconds per frame of each stage). The files go to :func:`evaluate`."""
    if split not in ("train", "val", "test"):
        raise ValueError(f"split: expected 'train', 'val' or 'test', got {split!r}")
    files, frames, predicted, report = _n.relocalize(os.fspath(data), os.fspath(out), split=split, gpu=_gpu_arg(gpu))
    return {
        "files": files,
        "frames": frames,
        "predicted": dict(zip(("ferns", "ferns_icp"), predicted)),
        "report": report,
    }


from . import synth  # noqa: E402  (uses the names above)
from . import protocols  # noqa: E402
