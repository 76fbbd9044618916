#!/usr/bin/env python3
"""Times texture-feature extraction (PCA normals + grey variance over radius neighbourhoods) with
Open3D, a scipy per-point loop in the paper's style, and `tactile extract --json`, on the same
files in one run, and prints a table of times and ratios.

    python3 -m venv .venv && .venv/bin/pip install -r bench/requirements.txt
    cargo build --release -p tactile-core
    .venv/bin/python bench/compare.py [--runs 3] [--skip-scipy]

On Debian, Open3D also needs the libusb-1.0-0 package. Medians of --runs runs.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SEED = os.path.join(ROOT, "..", "shared", "data", "seed-clouds")
TACTILE = os.path.join(ROOT, "target", "release", "tactile")
CASES = [("cup_1.pcd", 0.05), ("cup0226_raw.pcd", 0.01), ("cup0226_raw.pcd", 0.02), ("cup0226_raw.pcd", 0.05)]


def median_time(fn, runs):
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2]


def load(path):
    import open3d as o3d
    pcd = o3d.io.read_point_cloud(path)
    pts = np.asarray(pcd.points, dtype=np.float64)
    col = np.asarray(pcd.colors, dtype=np.float64)
    grey = col @ np.array([0.299, 0.587, 0.114]) if len(col) else np.zeros(len(pts))
    return pcd, pts, grey


def open3d_fast(pcd, pts, grey, r):
    """estimate_normals (hybrid radius search) + o3d.core.nns fixed-radius variance."""
    import open3d as o3d
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamRadius(r))
    nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(pts))
    nns.fixed_radius_index(r)
    idx, _, splits = nns.fixed_radius_search(o3d.core.Tensor(pts), r)
    idx = idx.numpy()
    splits = splits.numpy()
    g = grey[idx]
    starts = splits[:-1]
    counts = np.diff(splits)
    s1 = np.add.reduceat(g, starts)
    s2 = np.add.reduceat(g * g, starts)
    return s2 / counts - (s1 / counts) ** 2


def scipy_loop(pts, grey, r):
    """The paper's style: a KD tree, then a Python loop with numpy per point."""
    from scipy.spatial import cKDTree
    tree = cKDTree(pts, leafsize=32)
    out = np.empty(len(pts))
    for i, p in enumerate(pts):
        nb = tree.query_ball_point(p, r)
        q = pts[nb]
        c = np.cov(q.T, bias=True)
        w, v = np.linalg.eigh(c)
        out[i] = abs(v[1, 0])
        np.var(grey[nb])
    return out


def tactile(path, r):
    out = subprocess.run([TACTILE, "extract", path, "--radius", str(r), "--json"], check=True, capture_output=True, text=True)
    s = json.loads(out.stdout)["seconds"]
    return s["tree"] + s["features"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--skip-scipy", action="store_true")
    a = ap.parse_args()
    import open3d as o3d
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, Open3D {o3d.__version__}")
    print(f"{'cloud':<18} {'radius':>6} {'Open3D s':>9} {'scipy loop s':>12} {'tactile s':>9} {'vs Open3D':>9} {'vs scipy':>9}")
    for name, r in CASES:
        path = os.path.join(SEED, name)
        if not os.path.exists(path):
            print(f"skipped {name}: not found")
            continue
        pcd, pts, grey = load(path)
        o = median_time(lambda: open3d_fast(pcd, pts, grey, r), a.runs)
        s = None if a.skip_scipy else median_time(lambda: scipy_loop(pts, grey, r), 1)
        # The whole extraction as reported by the CLI (tree + features; load excluded, as above).
        t = sorted(tactile(path, r) for _ in range(a.runs))[a.runs // 2]
        s_txt = f"{s:12.2f}" if s is not None else f"{'-':>12}"
        vs_s = f"{s / t:8.0f}x" if s is not None else f"{'-':>9}"
        print(f"{name:<18} {r:>6} {o:9.3f} {s_txt} {t:9.3f} {o / t:8.1f}x {vs_s}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
