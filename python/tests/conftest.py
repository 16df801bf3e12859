"""Shared fixtures: one lavapipe/GPU device, a small generated dataset, the CLI binary."""

import os
import shutil
import subprocess
import tempfile
import zlib
from pathlib import Path

import numpy as np
import pytest

import relocbench as rb

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def gpu():
    # RELOCBENCH_ADAPTER (cpu/gpu) picks the adapter, as for the CLI; the tests default to auto.
    return rb.Gpu()


@pytest.fixture(scope="session")
def renderer(gpu):
    return rb.Renderer(gpu)


@pytest.fixture(scope="session")
def room(renderer):
    model = rb.synth.room_model(3)
    return model, renderer.upload(model)


@pytest.fixture(scope="session")
def cli():
    """The relocbench CLI built by `cargo build --release` (CI builds it before pytest)."""
    exe = os.environ.get("RELOCBENCH_CLI") or str(REPO / "target" / "release" / "relocbench")
    if not Path(exe).exists():
        if os.environ.get("CI"):
            pytest.fail(f"the CLI {exe} is missing (run `cargo build --release` first)")
        pytest.skip(f"the CLI {exe} is not built")
    return exe


@pytest.fixture(scope="session")
def dataset(gpu):
    """A small synthetic dataset (one scene: train + val sequences, 6 frames, 135×240)."""
    d = Path(tempfile.mkdtemp(prefix="relocbench-pytest-"))
    summary = rb.synth.generate(d / "data", seed=5, frames=6, scenes=1, image_size=(135, 240), splits=["train", "val"], gpu=gpu)
    yield Path(summary.root)
    shutil.rmtree(d, ignore_errors=True)


def look_at(eye, target, up=(0.0, 0.0, 1.0)):
    """Camera-to-world pose (OpenCV frame: x right, y down, z forward) at `eye` looking at `target`."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(-up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    p = np.eye(4)
    p[:3, 0], p[:3, 1], p[:3, 2], p[:3, 3] = x, y, z, eye
    return p


def K_of(fx, fy, cx, cy):
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def read_png16(path):
    """A 16-bit grayscale PNG as a (H, W) uint16 array (all five row filters; no interlace)."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n = int.from_bytes(data[pos : pos + 4], "big")
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            w, h = int.from_bytes(body[0:4], "big"), int.from_bytes(body[4:8], "big")
            assert body[8] == 16 and body[9] == 0 and body[12] == 0, "16-bit grayscale, not interlaced"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    bpp, stride = 2, 2 * w
    out = np.zeros((h, stride), np.uint8)
    prev = np.zeros(stride, np.int32)
    for r in range(h):
        f = raw[r * (stride + 1)]
        line = np.frombuffer(raw[r * (stride + 1) + 1 : (r + 1) * (stride + 1)], np.uint8).astype(np.int32)
        if f in (0, 2):
            cur = line if f == 0 else (line + prev) & 0xFF
            out[r] = cur
            prev = cur
            continue
        cur = np.zeros(stride, np.int32)
        for i in range(stride):
            a = cur[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 0:
                p = 0
            elif f == 1:
                p = a
            elif f == 2:
                p = b
            elif f == 3:
                p = (a + b) // 2
            else:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[i] = (line[i] + p) & 0xFF
        out[r] = cur
        prev = cur
    return out.view(">u2").astype(np.uint16).reshape(h, w)


def read_pose_txt(path):
    return np.loadtxt(path).reshape(4, 4)


def read_intrinsics(root, seq):
    for line in (Path(root) / "intrinsics.txt").read_text().splitlines():
        parts = line.split()
        if parts and parts[0] == seq:
            return K_of(*map(float, parts[1:5]))
    raise KeyError(seq)


def run_cli(exe, *args):
    r = subprocess.run([exe, "--quiet", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r
