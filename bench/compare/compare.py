"""topvnav against the Python code the same work is usually done with, side by side.

Runs topvnav's divan benches and the Python references on inputs of the same size and
distribution, and prints each pair's medians and their ratio:

  DBSCAN, eps 1.3 m, min_samples 2, 2,000 points uniform over 30 x 30 m
      topvnav: `cargo bench -p topvnav-core --bench key_areas` (2000, 30.0), clustering and merging
      Python:  sklearn.cluster.DBSCAN(eps=1.3, min_samples=2).fit(points)
  depth to map points, one 640 x 480 frame, every pixel (VLFM's point-cloud stage)
      topvnav: `cargo bench -p topvnav-sim --bench mapping -- map_update_full_resolution` (the
               whole map update from every pixel: stride 1, equal work)
      Python:  numpy back-projection of all 307,200 pixels and a transform to the map frame
  distance field on a 1000 x 1000 grid of free cells from its centre
      topvnav: `cargo bench -p topvnav-sim --bench mapping -- planner_distance_field_1000x1000`
      Python:  skfmm.distance (fast marching)

Usage (from the repository root): python3 bench/compare/compare.py [--quick]
Optional dependencies: numpy, scikit-learn, scikit-fmm; a reference whose package is missing
is skipped with a note. Timings are medians; run on an otherwise idle machine.
"""

import re
import subprocess
import sys
import time

UNITS = {"ns": 1e-6, "µs": 1e-3, "us": 1e-3, "ms": 1.0, "s": 1e3}


def divan_median(cmd, row):
    """The median (ms) of the divan row whose name contains `row`."""
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        if row in line:
            cells = [c.strip() for c in line.split("│")]
            if len(cells) >= 3:
                m = re.match(r"([0-9.]+)\s*(ns|µs|us|ms|s)", cells[2])
                if m:
                    return float(m.group(1)) * UNITS[m.group(2)]
    raise RuntimeError(f"no row {row!r} in the output of {' '.join(cmd)}")


def median_ms(f, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append((time.perf_counter() - t) * 1e3)
    times.sort()
    return times[len(times) // 2]


def python_dbscan(repeat):
    import numpy as np
    from sklearn.cluster import DBSCAN

    pts = np.random.default_rng(7).uniform(0.0, 30.0, size=(2000, 2))
    return median_ms(lambda: DBSCAN(eps=1.3, min_samples=2).fit(pts), repeat)


def python_point_cloud(repeat):
    import numpy as np

    h, w, hfov = 480, 640, np.deg2rad(79.0)
    fx = (w / 2) / np.tan(hfov / 2)
    depth = np.random.default_rng(7).uniform(0.5, 5.0, size=(h, w)).astype(np.float32)
    tf = np.eye(4)

    def cloud():
        v, u = np.indices((h, w))
        z = depth
        x = (u - w / 2 + 0.5) * z / fx
        y = (v - h / 2 + 0.5) * z / fx
        keep = (z > 0.5) & (z < 5.0)
        pts = np.stack([x[keep], y[keep], z[keep], np.ones(keep.sum())], axis=0)
        world = tf @ pts
        cells = np.floor(world[[0, 2]] * 20.0).astype(np.int64)
        return cells

    return median_ms(cloud, repeat)


def python_fmm(repeat):
    import numpy as np
    import skfmm

    phi = np.ones((1000, 1000))
    phi[500, 500] = -1.0
    return median_ms(lambda: skfmm.distance(phi, dx=0.05), repeat)


def main():
    quick = "--quick" in sys.argv
    repeat = 5 if quick else 20
    pairs = [
        ("DBSCAN, 2,000 points", ["cargo", "bench", "-q", "-p", "topvnav-core", "--bench", "key_areas"], "(2000, 30.0)", python_dbscan,
         "scikit-learn"),
        ("depth frame to map points", ["cargo", "bench", "-q", "-p", "topvnav-sim", "--bench", "mapping", "--", "map_update_full_resolution"],
         "map_update_full_resolution", python_point_cloud, "numpy (VLFM's stage; topvnav: the whole update, every pixel)"),
        ("distance field 1000 x 1000", ["cargo", "bench", "-q", "-p", "topvnav-sim", "--bench", "mapping", "--", "planner_distance_field"],
         "planner_distance_field", python_fmm, "scikit-fmm"),
    ]
    print(f"{'work':<28} {'topvnav (ms)':>13} {'Python (ms)':>12} {'ratio':>7}  reference")
    for name, cmd, row, ref, what in pairs:
        ours = divan_median(cmd, row)
        try:
            theirs = ref(repeat)
        except ImportError as e:
            print(f"{name:<28} {ours:>13.3f} {'–':>12} {'–':>7}  {what}: skipped ({e})")
            continue
        print(f"{name:<28} {ours:>13.3f} {theirs:>12.3f} {theirs / ours:>6.1f}x  {what}")


if __name__ == "__main__":
    main()
