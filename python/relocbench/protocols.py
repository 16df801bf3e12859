"""The other benchmarks' pose files and scoring protocols (the crate's docs/protocols.md).

:func:`read_poses` reads any pose file the crate reads (RIO10, hloc / long-term visual
localization, the pseudo-ground-truth study's files, ACE / DSAC* logs, kapture, map-free,
Cambridge, COLMAP) into camera-to-world arrays, whatever the file's convention.
:func:`score_protocols` scores one method's estimates with each benchmark's own protocol (``pgt``,
``ace``, ``hloc``, ``mapfree``, ``ltvl``): numpy in, the crate's ``summary.json`` scores out as a
``dict`` (∞ and NaN as ``None``). The pgt DCRE needs depth images: use the command line
(``relocbench eval --protocol pgt --pgt-error dcre_max``) for it.
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from . import PathLike, _real_array
from . import _relocbench as _n

__all__ = ["PoseFile", "read_poses", "score_protocols", "PROTOCOLS", "FORMATS"]

#: The protocols :func:`score_protocols` knows.
PROTOCOLS = ("pgt", "ace", "hloc", "mapfree", "ltvl")
#: The formats :func:`read_poses` reads.
FORMATS = ("rio10", "hloc", "pgt", "ace", "kapture", "mapfree", "cambridge", "colmap")


class PoseFile(NamedTuple):
    """A parsed pose file. ``poses`` are camera-to-world ``(N, 4, 4)`` float64, NaN where the file
    says "no pose" (NaN, infinite values, a zero quaternion); ``convention`` is the file's own
    (``"world-to-camera"`` for hloc, pgt, ACE, map-free, ...), already undone in ``poses``."""

    format: str
    convention: str
    names: List[str]
    poses: np.ndarray
    confidence: Optional[np.ndarray]
    focal: Optional[np.ndarray]
    lines: List[int]


def _column(values: Sequence[Optional[float]]) -> Optional[np.ndarray]:
    if all(v is None for v in values):
        return None
    return np.array([np.nan if v is None else v for v in values], dtype=np.float64)


def read_poses(path: PathLike, format: Optional[str] = None, lenient: bool = False) -> PoseFile:
    """Reads a pose file; ``format=None`` detects it where unambiguous (else ``ValueError``).
    A malformed line raises ``ValueError`` naming the file and the line (with ``lenient``, it is
    skipped). ``confidence`` is map-free's ninth field, ``focal`` the pgt files' ninth field."""
    if format is not None and format not in FORMATS:
        raise ValueError(f"format {format!r}: expected one of {', '.join(FORMATS)}")
    fmt, conv, names, poses, conf, focal, lines = _n.read_poses(str(path), format, bool(lenient))
    return PoseFile(fmt, conv, list(names), poses, _column(conf), _column(focal), list(lines))


def _estimates(x: Any, n: int, convention: str) -> np.ndarray:
    a = _real_array(x, "estimates", np.float64)
    if a.shape != (n, 4, 4):
        raise ValueError(f"estimates: expected shape ({n}, 4, 4), got {a.shape}")
    a = a.copy()
    missing = ~np.isfinite(a).all(axis=(1, 2))
    a[missing] = np.nan
    ok = ~missing
    last = np.abs(a[ok, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=1) > 1e-9 if ok.any() else np.array([])
    if last.any():
        i = int(np.flatnonzero(ok)[int(np.argmax(last))])
        raise ValueError(f"estimates: matrix {i} is not a rigid transform (last row must be 0 0 0 1)")
    if convention == "world-to-camera" and ok.any():
        a[ok] = np.linalg.inv(a[ok])
    return np.ascontiguousarray(a)


def score_protocols(
    ground_truth: Any,
    estimates: Any,
    protocols: Sequence[str] = ("pgt", "ace", "hloc", "ltvl"),
    *,
    scenes: Optional[Sequence[str]] = None,
    confidence: Optional[Any] = None,
    intrinsics: Optional[Any] = None,
    convention: str = "camera-to-world",
    method: str = "method",
    pgt_threshold: float = 5.0,
    hloc_only_localized: bool = False,
    ltvl_thresholds: Sequence[Tuple[float, float]] = ((0.25, 2.0), (0.5, 5.0), (5.0, 10.0)),
    mapfree_subsample: int = 5,
    median_all: bool = False,
) -> Dict[str, Any]:
    """Scores a method's estimates with each of ``protocols`` (docs/protocols.md gives each
    definition, its units and its missing-frame policy).

    * ``ground_truth``: ``(N, 4, 4)`` poses, finite;
    * ``estimates``: ``(N, 4, 4)``, frame ``i``'s estimate; a matrix with any non-finite entry means
      "no estimate" (each protocol's own policy applies);
    * ``convention``: ``"camera-to-world"`` (the crate's) or ``"world-to-camera"`` (hloc, ACE,
      map-free files), for both arrays;
    * ``scenes``: the scene of each frame (default: one scene ``"scene"``); a scene's frames are
      taken in array order (map-free's subsampling keeps every ``mapfree_subsample``-th of them);
    * ``confidence``: ``(N,)``, map-free's AUC; ``intrinsics``: ``(N, 6)`` rows
      ``fx, fy, cx, cy, W, H``, or one such row for every frame, map-free's VCRE.

    Returns the scores as the crate's ``summary.json`` writes one method: ``{"method": …, "pgt":
    {…}, "ace": {…}, …}`` with per-scene entries and the averages; ∞ and NaN are ``None``."""
    unknown = [p for p in protocols if p not in PROTOCOLS]
    if unknown:
        raise ValueError(f"protocol {unknown[0]!r}: expected one of {', '.join(PROTOCOLS)}")
    if convention not in ("camera-to-world", "world-to-camera"):
        raise ValueError(f"convention {convention!r}: expected 'camera-to-world' or 'world-to-camera'")
    gt = _real_array(ground_truth, "ground_truth", np.float64)
    if gt.ndim != 3 or gt.shape[1:] != (4, 4):
        raise ValueError(f"ground_truth: expected shape (N, 4, 4), got {gt.shape}")
    n = len(gt)
    if not np.isfinite(gt).all():
        raise ValueError("ground_truth: non-finite entries (every ground-truth frame needs a pose)")
    if convention == "world-to-camera" and n:
        gt = np.linalg.inv(gt)
    gt = np.ascontiguousarray(gt)
    est = _estimates(estimates, n, convention)
    scene_list = ["scene"] * n if scenes is None else [str(s) for s in scenes]
    conf = None
    if confidence is not None:
        c = _real_array(confidence, "confidence", np.float64)
        if c.shape != (n,):
            raise ValueError(f"confidence: expected shape ({n},), got {c.shape}")
        conf = [float(v) for v in c]
    ks = None
    if intrinsics is not None:
        k = _real_array(intrinsics, "intrinsics", np.float64)
        if k.shape == (6,):
            k = np.broadcast_to(k, (n, 6))
        if k.shape != (n, 6):
            raise ValueError(f"intrinsics: expected shape ({n}, 6) or (6,), got {k.shape}")
        ks = [(float(r[0]), float(r[1]), float(r[2]), float(r[3]), int(r[4]), int(r[5])) for r in k]
    if isinstance(mapfree_subsample, bool) or int(mapfree_subsample) < 1:
        raise ValueError("mapfree_subsample: expected a positive integer")
    options = {
        "pgt_threshold": float(pgt_threshold),
        "hloc_only_localized": bool(hloc_only_localized),
        "ltvl_thresholds": [(float(m), float(d)) for m, d in ltvl_thresholds],
        "mapfree_subsample": int(mapfree_subsample),
        "median_all": bool(median_all),
    }
    text = _n.score_protocols(str(method), list(protocols), gt, est, scene_list, conf, ks, _Options(options))
    return json.loads(text)


class _Options:
    """The keyword options as attributes, for the native layer."""

    def __init__(self, values: Dict[str, Any]) -> None:
        self.__dict__.update(values)
