#!/usr/bin/env python3
"""Times texture-feature extraction (PCA normals + grey variance over radius neighbourhoods) with
Open3D, a scipy per-point loop in the paper's style, and `tactile extract --json`, on the same
files in one run, and prints a table of times and ratios.

    python3 -m venv .venv && .venv/bin/pip install -r bench/requirements.txt
    cargo build --release -p tactile-core
    .venv/bin/python bench/compare.py [--runs 3] [--skip-scipy]

On Debian, Open3D also needs the libusb-1.0-0 package. Two ratios:

- "best": Open3D's fastest of --runs consecutive runs in this process against tactile's
  fastest of --runs runs in one process (`tactile extract --repeat`): the script's measure
  since it was written. tactile's best of a few runs of tens of milliseconds is what a
  neighbour's burst of load on a shared machine moves: one burst over its ~70 ms spoils it,
  while Open3D's runs of seconds average every burst in.
- "paired": then --runs rounds, each one more Open3D run and right after it tactile in one
  process for about as long (`--repeat N`, N the runs that fit in that Open3D run's time):
  the median over the rounds of Open3D's run divided by tactile's mean run. Both are then
  averages over equal stretches of the machine's time, so a burst costs both the same share.

Beside them, the less favourable figures: Open3D's median run, and tactile's median of --runs
fresh processes (each paying its page faults and thread start). The scipy loop runs once. The
last column is the share of CPU time the hypervisor gave to other machines during the row
(steal, from /proc/stat): where it is high, the row's ratios say more about the neighbours
than about either tool.

After each case's timings the script checks that the tools computed the same thing: it runs
`tactile extract --out` once more (untimed), reads the labelled PLY, and compares it point by
point with the peer's last paired run: neighbour counts, |n_y| (points tactile flags degenerate,
which have no normal, left out), variances, and the texture labels both give under the default
thresholds. It prints one line per case, and exits with status 1 (after the table) where more
than 0.1 % of the labels differ: a ratio for a build that computes something else is no ratio.

numpy's transparent huge pages are turned off (NUMPY_MADVISE_HUGEPAGE=0, unless set otherwise)
before numpy is imported: on this project's virtual machines, faulting in huge pages for the
peer's ~1 GB of fresh temporaries (the grey values of ~38 million neighbour indices at r = 0.02)
made its numpy step take anywhere from 0.2 to 9.3 s (over 1.3 s in 9 of 18 runs), against
0.27-0.45 s in every run without them: a cost of the machine, not of the peer's method.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")

import numpy as np  # noqa: E402 (after the environment it reads at import)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SEED = os.path.join(ROOT, "..", "shared", "data", "seed-clouds")
TACTILE = os.path.join(ROOT, "target", "release", "tactile")
CASES = [("cup_1.pcd", 0.05), ("cup0226_raw.pcd", 0.01), ("cup0226_raw.pcd", 0.02), ("cup0226_raw.pcd", 0.05)]


def run_times(fn, runs):
    """The times of `runs` consecutive runs of fn, sorted."""
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return sorted(times)


def cpu_ticks():
    """(steal, total) clock ticks of all CPUs so far, from /proc/stat; None elsewhere. Steal is
    time the hypervisor gave this machine's vCPUs to others: one of the things on a shared
    virtual machine that move short runs (tactile's are tens of milliseconds) more than long
    ones (shared caches and memory bandwidth, which it does not show, are others)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (fields[7] if len(fields) > 7 else 0), sum(fields)


def steal_percent(before, after):
    """Steal as a percentage of all CPU time between two cpu_ticks() readings; None if unknown."""
    if before is None or after is None or after[1] == before[1]:
        return None
    return 100.0 * (after[0] - before[0]) / (after[1] - before[1])


def median(times):
    return sorted(times)[len(times) // 2]


def load(path):
    import open3d as o3d
    pcd = o3d.io.read_point_cloud(path)
    pts = np.asarray(pcd.points, dtype=np.float64)
    col = np.asarray(pcd.colors, dtype=np.float64)
    grey = col @ np.array([0.299, 0.587, 0.114]) if len(col) else np.zeros(len(pts))
    return pcd, pts, grey


# Queries per fixed-radius search call of the peer's variance. One call for all points returns
# every neighbour index at once (212 million at r = 0.05, 3.4 GB with the distances), and on
# these machines faulting in that much fresh memory took 33-39 s of the search's time; in
# chunks the same results come in 8.4-10.3 s (1.5-1.8 s against 1.8-4.2 s at r = 0.02) for any
# chunk from 2,500 to 40,000 queries.
CHUNK = 8192


def open3d_fast(pcd, pts, grey, r):
    """estimate_normals (radius search) + o3d.core.nns fixed-radius variance, in chunks: the
    variances and the neighbour counts (the normals are in `pcd.normals`)."""
    import open3d as o3d
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamRadius(r))
    nns = o3d.core.nns.NearestNeighborSearch(o3d.core.Tensor(pts))
    nns.fixed_radius_index(r)
    variance = np.empty(len(pts))
    neighbours = np.empty(len(pts), dtype=np.int64)
    for a in range(0, len(pts), CHUNK):
        idx, _, splits = nns.fixed_radius_search(o3d.core.Tensor(pts[a:a + CHUNK]), r)
        idx = idx.numpy()
        splits = splits.numpy()
        g = grey[idx]
        starts = splits[:-1]
        counts = np.diff(splits)
        s1 = np.add.reduceat(g, starts)
        s2 = np.add.reduceat(g * g, starts)
        variance[a:a + CHUNK] = s2 / counts - (s1 / counts) ** 2
        neighbours[a:a + CHUNK] = counts
    return variance, neighbours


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


def tactile_summary(path, r, repeat=1):
    """`tactile extract --json` over `repeat` extractions in one process: its summary."""
    args = [TACTILE, "extract", path, "--radius", str(r), "--json", "--repeat", str(repeat)]
    out = subprocess.run(args, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def tactile(path, r, repeat=1):
    """The whole extraction as the CLI reports it (tree + features; load excluded, as above): the
    fastest of `repeat` runs in one process."""
    s = tactile_summary(path, r, repeat)["seconds"]
    return s["tree"] + s["features"]


# The thresholds that label both tools' results for the agreement check: the paper's for cup_1
# and cup0226_raw (../shared/data/reference/cases.csv), also `tactile extract`'s defaults.
NORMAL_THRESHOLD = 0.15
VARIANCE_THRESHOLD = 0.002
# The most points whose label may differ between the tools before the check fails: points whose
# |n_y| or variance lies within rounding of a threshold may fall either side in two correct
# implementations; a build that computes something else differs at thousands.
MAX_LABELS_DIFFERING = 0.001

PLY_TYPES = {"float": "<f4", "double": "<f8", "uchar": "u1", "uint": "<u4", "int": "<i4"}


def read_tactile_ply(path):
    """The vertex table of a binary PLY that `tactile extract --out` wrote, as a numpy record array."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii").splitlines()
    if "format binary_little_endian 1.0" not in header:
        raise ValueError(f"{path}: not a binary little-endian PLY")
    fields, count = [], None
    for words in map(str.split, header):
        if words[:2] == ["element", "vertex"]:
            count = int(words[2])
        elif words[:1] == ["property"]:
            fields.append((words[2], PLY_TYPES[words[1]]))
    if count is None:
        raise ValueError(f"{path}: no vertex element")
    return np.frombuffer(data, dtype=np.dtype(fields), count=count, offset=end)


def agreement(path, r, pts, normals, variance, neighbours):
    """Runs `tactile extract --out` (untimed) and compares its per-point results with the peer's:
    the same points, neighbour counts, |n_y| and variances, and the texture labels that both give
    under the default thresholds. Returns (labels differing, summary text)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "labelled.ply")
        subprocess.run([TACTILE, "extract", path, "--radius", str(r), "--out", out,
                        "--normal-threshold", str(NORMAL_THRESHOLD),
                        "--variance-threshold", str(VARIANCE_THRESHOLD)],
                       check=True, capture_output=True)
        t = read_tactile_ply(out)
    if len(t) != len(pts) or not all(np.array_equal(t[a], pts[:, i].astype(np.float32))
                                     for i, a in enumerate("xyz")):
        return len(pts), f"the point sets differ ({len(t)} points against the peer's {len(pts)})"
    # Where a neighbourhood has no normal (fewer than three points, or all on a line or in one
    # point: tactile flags it degenerate and labels it no texture point), the peer returns a unit
    # vector anyway; those points are counted, not compared.
    normal = t["degenerate"] == 0
    abs_ny = np.abs(normals[:, 1])
    peer_label = (abs_ny >= NORMAL_THRESHOLD) & (variance >= VARIANCE_THRESHOLD) & normal
    ours_label = t["texture"] != 0
    labels = int(np.count_nonzero(peer_label != ours_label))
    counts = int(np.count_nonzero(neighbours != t["neighbors"]))
    dn = float(np.max(np.abs(abs_ny - t["abs_ny"])[normal], initial=0.0))
    dv = float(np.max(np.abs(variance - t["variance"]), initial=0.0))
    return labels, (f"neighbour counts differ at {counts} points, texture labels at {labels} "
                    f"(tactile {int(np.count_nonzero(ours_label))}, Open3D "
                    f"{int(np.count_nonzero(peer_label))}); max |d abs_ny| {dn:.1e} "
                    f"({len(t) - int(np.count_nonzero(normal))} degenerate points left out), "
                    f"max |d variance| {dv:.1e}")


# The most tactile runs in one window (the r = 0.05 window fits ~400).
MAX_WINDOW_RUNS = 5000


def tactile_window(path, r, seconds, estimate):
    """tactile's mean extraction (tree + features) over about `seconds` of runs in one process,
    `estimate` being one run's time: at least three runs."""
    n = min(MAX_WINDOW_RUNS, max(3, round(seconds / max(estimate, 1e-6))))
    return tactile_summary(path, r, n)["extraction_mean_s"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--skip-scipy", action="store_true")
    a = ap.parse_args()
    if a.runs < 1:
        ap.error("--runs must be at least 1")
    import open3d as o3d
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, Open3D {o3d.__version__}")
    print(f"{'cloud':<18} {'radius':>6} {'Open3D s':>9} {'(median)':>9} {'scipy loop s':>12} {'tactile s':>9} {'(fresh)':>9} {'(mean)':>9} {'best':>8} {'paired':>8} {'vs scipy':>9} {'steal %':>6}")
    checks = []
    for name, r in CASES:
        path = os.path.join(SEED, name)
        if not os.path.exists(path):
            print(f"skipped {name}: not found")
            continue
        pcd, pts, grey = load(path)
        ticks = cpu_ticks()
        o_times = run_times(lambda: open3d_fast(pcd, pts, grey, r), a.runs)
        o, o_median = o_times[0], median(o_times)
        s = None if a.skip_scipy else run_times(lambda: scipy_loop(pts, grey, r), 1)[0]
        t = tactile(path, r, a.runs)
        t_fresh = median([tactile(path, r) for _ in range(a.runs)])
        # The paired rounds, after the measures above (which they leave as they were).
        ratios, windows = [], []
        for _ in range(a.runs):
            t0 = time.perf_counter()
            open3d_last = open3d_fast(pcd, pts, grey, r)
            o_run = time.perf_counter() - t0
            windows.append(tactile_window(path, r, o_run, t))
            ratios.append(o_run / windows[-1])
        paired = median(ratios)
        steal = steal_percent(ticks, cpu_ticks())
        # Checked after every timing, on the last paired run's results, so that no ratio stands for
        # a tool that computed something else.
        variance, neighbours = open3d_last
        labels, text = agreement(path, r, pts, np.asarray(pcd.normals), variance, neighbours)
        checks.append((name, r, labels, len(pts), text))
        s_txt = f"{s:12.2f}" if s is not None else f"{'-':>12}"
        vs_s = f"{s / t:8.0f}x" if s is not None else f"{'-':>9}"
        steal_txt = f"{steal:6.1f}" if steal is not None else f"{'-':>6}"
        print(f"{name:<18} {r:>6} {o:9.3f} {o_median:9.3f} {s_txt} {t:9.3f} {t_fresh:9.3f} {median(windows):9.4f} {o / t:7.1f}x {paired:7.1f}x {vs_s} {steal_txt}")
        sys.stdout.flush()
    print("agreement (tactile's labelled PLY against the peer's last paired run):")
    failed = False
    for name, r, labels, n, text in checks:
        bad = labels > MAX_LABELS_DIFFERING * n
        failed |= bad
        print(f"  {name} r = {r}: {text}{'  <- TOO MANY: the tools do not compute the same thing' if bad else ''}")
    if failed:
        sys.exit(1)


if __name__ == "__main__":
    main()
