"""A synthetic changing-scene dataset in the RIO10 layout, rooms in memory, simulated re-localizers."""

from __future__ import annotations

import dataclasses
import os
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from . import Gpu, Model, _gpu_arg, _selection
from . import _relocbench as _n

__all__ = ["SynthSummary", "generate", "room_model", "simulate", "SIMULATED"]

#: The simulated re-localizers :func:`simulate` knows.
SIMULATED = ("accurate", "noisy", "failing", "outliers", "object", "drift")


@dataclasses.dataclass(frozen=True)
class SynthSummary:
    """What :func:`generate` wrote."""

    root: str
    scenes: int
    sequences: int
    frames: int
    rigid_motions: int
    removed: int


def _positive(name: str, v: Optional[int], least: int) -> Optional[int]:
    if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < least):
        raise ValueError(f"{name}: expected an integer of at least {least}, got {v!r}")
    return v


def generate(
    out: "os.PathLike[str] | str",
    size: str = "small",
    seed: int = 1,
    frames: Optional[int] = None,
    scenes: Optional[int] = None,
    image_size: Optional[Tuple[int, int]] = None,
    splits: Optional[Sequence[str]] = None,
    gpu: Optional[Gpu] = None,
    progress: bool = False,
) -> SynthSummary:
    """Writes a synthetic dataset into ``out`` (as ``relocbench synth``): ``size`` ``"small"`` (2
    scenes, 7 sequences of 64 frames), ``"medium"`` or ``"full"``; ``frames`` per sequence,
    ``scenes`` (the first n), ``image_size`` ``(width, height)`` (intrinsics scaled from RIO10's
    540×960) and ``splits`` override the preset. Same arguments, same bytes (on one device)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
        raise ValueError(f"seed: expected an integer in 0..2**64-1, got {seed!r}")
    _positive("frames", frames, 2)
    _positive("scenes", scenes, 1)
    if image_size is not None:
        w, h = image_size
        _positive("image width", w, 1)
        _positive("image height", h, 1)
        image_size = (int(w), int(h))
    if isinstance(splits, str):
        splits = [splits]
    s = _n.synth_generate(
        os.fspath(out), size, seed, frames, scenes, image_size,
        None if splits is None else [str(x) for x in splits], _gpu_arg(gpu), bool(progress),
    )
    return SynthSummary(os.fspath(s[0]), *s[1:])


def room_model(seed: int = 1) -> Model:
    """One furnished room built on the CPU (no GPU, no files): the reference scan ``seq01_01`` of
    the dataset of ``seed``. z up, metres; textured, with instance ids (floor 1, ceiling 2, walls
    3–6, objects from 10)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64:
        raise ValueError(f"seed: expected an integer in 0..2**64-1, got {seed!r}")
    return Model(_n.synth_room_model(seed))


def simulate(
    data: "os.PathLike[str] | str",
    kind: str = "noisy",
    split: str = "val",
    sequences: Optional[Sequence[str]] = None,
    seed: int = 1,
) -> Dict[str, Optional[np.ndarray]]:
    """Predictions of a simulated re-localizer (one of :data:`SIMULATED`) on every ground-truth
    frame of a selection: frame id → 4×4 camera-to-world pose, or None (no prediction). Ready for
    :func:`relocbench.evaluate`."""
    sp, seqs = _selection(split, sequences)
    frames, poses = _n.synth_simulate(os.fspath(data), kind, split=sp, sequences=seqs, seed=seed)
    return {f: (None if np.isnan(p).any() else p) for f, p in zip(frames, poses)}
