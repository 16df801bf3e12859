"""The pseudo-ground-truth study's DCRE (`compute_error_dcre` in tsattler/visloc_pseudo_gt_limitations
`evaluation_util.py`), transcribed to vectorised float64 numpy (the public code's whole-image array
operations, with numpy in place of torch), timed on 640x480 depth already in memory (file reading
excluded), as the peer of `relocbench::protocols::pgt_dcre` (`cargo bench --bench protocols -- dcre`).

Run: python3 python/bench/pgt_dcre.py [--frames N]
Prints frames per second for dcre_max and the values for one frame (to compare with the Rust bench's).
"""
import argparse
import time

import numpy as np


def dcre(depth_mm, pgt_pose, est_pose, rgb_focal_length, rgb_image_width, use_max=True):
    depth = depth_mm.astype(np.float64) / 1000
    d_h, d_w = depth.shape
    rgb_to_d_scale = d_w / rgb_image_width
    d_focal_length = rgb_focal_length * rgb_to_d_scale
    eye = np.zeros((4, d_h, d_w))
    eye[0] = np.dstack([np.arange(0, d_w)] * d_h)[0].T
    eye[1] = np.dstack([np.arange(0, d_h)] * d_w)[0]
    eye = eye.reshape(4, -1)
    depth = depth.reshape(-1)
    mask = (depth > 0.3) & (depth < 10)
    eye = eye[:, mask]
    depth = depth[mask]
    pixel = eye[0:2].copy()
    eye[0] -= d_w / 2
    eye[1] -= d_h / 2
    eye[0:2] *= depth / d_focal_length
    eye[2] = depth
    eye[3] = 1
    scene = pgt_pose @ eye
    eye = np.linalg.inv(est_pose) @ scene
    depth = eye[2]
    eye = eye[0:2]
    eye *= d_focal_length / depth
    eye[0] += d_w / 2
    eye[1] += d_h / 2
    err = np.linalg.norm(eye - pixel, ord=2, axis=0)
    return (err.max() if use_max else err.mean()) / rgb_to_d_scale


def inputs():
    """The inputs of the Rust bench: a tilted plane 1-4 m ahead with a hole, two poses."""
    r, c = np.mgrid[0:480, 0:640]
    depth = (1000 + 3 * c + 2 * r).astype(np.uint16)
    depth[100:140, 200:260] = 0
    gt = np.eye(4)
    a = 0.3
    gt[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    gt[:3, 3] = [0.5, -0.2, 1.0]
    est = gt.copy()
    b = 0.02
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    est[:3, :3] = gt[:3, :3] @ rx
    est[:3, 3] += [0.03, 0.01, -0.02]
    return depth, gt, est


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=50)
    args = ap.parse_args()
    depth, gt, est = inputs()
    print(f"dcre_max {dcre(depth, gt, est, 525.0, 640.0):.9f} px, dcre_mean {dcre(depth, gt, est, 525.0, 640.0, False):.9f} px")
    dcre(depth, gt, est, 525.0, 640.0)
    t = time.perf_counter()
    for _ in range(args.frames):
        dcre(depth, gt, est, 525.0, 640.0)
    dt = time.perf_counter() - t
    print(f"numpy float64: {args.frames / dt:.1f} frames/s ({dt / args.frames * 1000:.2f} ms/frame, 640x480)")


if __name__ == "__main__":
    main()
