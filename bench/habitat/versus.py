"""The habitat-lab backend's wall time against `topvnav eval`'s on the same episodes.

Runs, alternately and ROUNDS times, `python -m topvnav.habitat` over habitat-lab's HM3D
ObjectNav config with `TopvnavSim-v0` and the dataset `topvnav episodes --split S
--habitat-dataset DIR` wrote, and `topvnav eval --split S --jobs 1` (both single-threaded),
and prints each pair's wall times, the episodes' own seconds and the backend's extra time
in percent, then the median. Alternating matters: on a shared machine the speed drifts
within minutes, so only neighbouring runs are compared.

Usage (from the repository root; habitat-lab and the topvnav package installed):

  topvnav episodes --split ten.json --habitat-dataset DIR
  python bench/habitat/versus.py --split ten.json --dataset DIR/ten/ten.json.gz [--rounds 4]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from typing import List, Tuple

CONFIG = "benchmark/nav/objectnav/objectnav_hm3d.yaml"


def timed(cmd: List[str], out: str) -> Tuple[float, float]:
    """Wall seconds of `cmd` and the summed `seconds` of the episodes it wrote to `out`."""
    t = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stderr[-2000:]}")
    with open(os.path.join(out, "episodes.jsonl"), encoding="utf-8") as f:
        episodes = sum(json.loads(line)["seconds"] for line in f if line.strip())
    return wall, episodes


def time_eval(binary: str, split: str) -> Tuple[float, float]:
    """`timed` for `topvnav eval --split SPLIT --jobs 1` (single-threaded, as the runner),
    in a folder of its own that is removed afterwards."""
    out = tempfile.mkdtemp(prefix="eval-")
    try:
        return timed([binary, "eval", "--split", split, "--jobs", "1", "--quiet", "--out", out], out)
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--split", required=True, help="the split file both run (e.g. the first ten val-mini episodes)")
    p.add_argument("--dataset", required=True, help="its habitat-lab dataset, DIR/NAME/NAME.json.gz")
    p.add_argument("--rounds", type=int, default=4, help="pairs of runs (default 4)")
    p.add_argument("--topvnav", default="target/release/topvnav", help="the topvnav binary")
    args = p.parse_args()
    for path, what in [(args.split, "--split"), (args.dataset, "--dataset"), (args.topvnav, "--topvnav")]:
        if not os.path.exists(path):
            raise SystemExit(f"{what} {path}: no such file")
    name = os.path.basename(args.dataset).split(".")[0]
    root = tempfile.mkdtemp(prefix="versus-")
    extra = []
    try:
        for r in range(args.rounds):
            hab = os.path.join(root, f"habitat-{r}")
            h = timed([sys.executable, "-m", "topvnav.habitat", "--config", CONFIG,
                       "--override", "habitat.simulator.type=TopvnavSim-v0",
                       "--override", f"habitat.dataset.split={name}",
                       "--override", f"habitat.dataset.data_path={args.dataset}", "--out", hab], hab)
            e = time_eval(args.topvnav, args.split)
            extra.append(100 * (h[0] / e[0] - 1))
            print(f"pair {r + 1}: habitat-lab backend {h[0]:.2f} s (episodes {h[1]:.2f} s), "
                  f"topvnav eval {e[0]:.2f} s (episodes {e[1]:.2f} s): {extra[-1]:+.0f}%", flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f"median over {len(extra)} pairs: {statistics.median(extra):+.0f}% "
          f"(from {min(extra):+.0f}% to {max(extra):+.0f}%)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
