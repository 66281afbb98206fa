"""What habitat-lab's own Python costs on the ObjectNav path, with no simulator and no agent.

Runs `python -m topvnav.habitat` exactly as a user would (habitat-lab's config, dataset,
`habitat.Env`, task, sensors and measures, and the runner's records), but with the two
parts that do the work replaced by nothing:

  * the simulator's native core by `NullSim`: every step returns at once with the same
    preallocated depth and semantic arrays, the agent never moves, every geodesic distance
    is 1 m (so habitat-lab's `distance_to_goal` even skips its update: this undercounts
    habitat-lab's cost, never overcounts it);
  * the agent by a replay of the actions of an earlier run (`--replay RUN` of
    `python -m topvnav.habitat`: each episode's `RUN/maps/EPISODE/trajectory.json`), so the
    episodes take the same number of steps.

What is left is habitat-lab (importing it, composing its Hydra config, loading the dataset,
`Env.reset` / `Env.step` with the task's sensors and measures) plus the backend's and the
runner's thin Python. If that alone exceeds a share of `topvnav eval`'s wall time on the same
episodes, no backend can add less than that share.

Usage (from the repository root, Python 3.11+, habitat-lab installed, the topvnav package built):

  python bench/habitat/alone.py --replay RUN [--eval-split ten.json] -- \\
      --config benchmark/nav/objectnav/objectnav_hm3d.yaml \\
      --override habitat.simulator.type=TopvnavSim-v0 --override habitat.dataset.split=ten \\
      --override habitat.dataset.data_path=DIR/ten/ten.json.gz --out /tmp/alone

With `--eval-split S` it also times `topvnav eval --split S --jobs 1` (the binary from
`--topvnav`, default target/release/topvnav) and prints habitat-lab's share of it.
"""

from __future__ import annotations

import time

STARTED = time.perf_counter()

import argparse  # noqa: E402
import os  # noqa: E402
import sys  # noqa: E402
import tomllib  # noqa: E402  (Python 3.11+)
from typing import Any, List, Optional  # noqa: E402

import numpy as np  # noqa: E402

import topvnav  # noqa: E402
import topvnav.habitat as runner  # noqa: E402
from versus import time_eval  # noqa: E402  (this folder's other script: one way to time eval)

class NullSim:
    """`topvnav._native.NativeSim`'s interface, doing nothing: same frame every step, the
    agent where it was put, every distance 1 m."""

    def __init__(self, sim_toml: str, source: str, colour: bool, encoding: str) -> None:
        sensors = tomllib.loads(sim_toml).get("sim", {}).get("sensors", {})
        h, w = int(sensors.get("height", 480)), int(sensors.get("width", 640))
        self._frame = (
            np.zeros((h, w, 3), dtype=np.uint8) if colour else None,
            np.full((h, w, 1), 0.5, dtype=np.float32),
            np.zeros((h, w, 1), dtype=np.uint32),
        )
        self._pose = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])

    def load(self, scene: str) -> None:
        pass

    def set_pose(self, position: List[float], rotation: List[float], heading: Optional[float]) -> None:
        self._pose = (list(position), list(rotation))

    def pose(self) -> tuple:
        return self._pose

    def world_state(self) -> tuple:
        return (self._pose,)

    def set_world_state(self, pose: tuple) -> None:
        self._pose = pose

    def tilt(self, degrees: float) -> None:
        pass

    def step(self, action: int) -> bool:
        return False

    def take_frame(self) -> tuple:
        return self._frame

    def set_targets(self, targets: List[List[float]]) -> int:
        return len(targets)

    def geodesic_distance(self, position: List[float]) -> float:
        return 1.0

    def sample_navigable_point(self) -> List[float]:
        return [0.0, 0.0, 0.0]

    def is_navigable(self, point: List[float]) -> bool:
        return True

    def objects(self) -> list:
        return []

    def seed(self, seed: int) -> None:
        pass


class NullNative:
    """The native module with `NativeSim` replaced by `NullSim` (everything else real: the
    runner's records and summary)."""

    NativeSim = NullSim

    def __getattr__(self, name: str) -> Any:
        return getattr(REAL_NATIVE, name)


REAL_NATIVE = topvnav._native


class Timed(runner.HabitatEpisodes):
    """The runner's adapter of habitat-lab's Env, noting when the first episode starts and
    counting the steps."""

    first_reset: Optional[float] = None
    steps = 0

    def reset(self) -> Any:
        if Timed.first_reset is None:
            Timed.first_reset = time.perf_counter()
        return super().reset()

    def step(self, action: int) -> Any:
        Timed.steps += 1
        return super().step(action)


def main() -> int:
    argv = sys.argv[1:]
    rest = argv[argv.index("--") + 1:] if "--" in argv else []
    own = argv[: argv.index("--")] if "--" in argv else argv
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--replay", required=True, help="an earlier run of the runner on the same dataset (its folder)")
    p.add_argument("--eval-split", help="also time `topvnav eval --split S --jobs 1` and print the share")
    p.add_argument("--topvnav", default="target/release/topvnav", help="the topvnav binary for --eval-split")
    args = p.parse_args(own)
    topvnav._native = NullNative()  # what habitat_backend.simulator binds when it is imported
    runner.HabitatEpisodes = Timed
    code = runner.main(rest + ["--fresh", "--quiet", "--replay", args.replay])
    done = time.perf_counter()
    if code != 0 or Timed.first_reset is None:
        print("the runner ran no episode", file=sys.stderr)
        return code or 1
    startup, loop = Timed.first_reset - STARTED, done - Timed.first_reset
    total = done - STARTED
    print(f"habitat-lab alone: {total:.2f} s = start-up {startup:.2f} s (import, Hydra config, dataset, Env) "
          f"+ {Timed.steps} steps in {loop:.2f} s ({1000 * loop / max(Timed.steps, 1):.2f} ms a step)")
    if args.eval_split:
        if not os.path.exists(args.topvnav):
            raise SystemExit(f"--topvnav {args.topvnav}: no such binary (cargo build --release -p topvnav-cli)")
        t, _ = time_eval(args.topvnav, args.eval_split)
        print(f"topvnav eval --split {args.eval_split} --jobs 1: {t:.2f} s; habitat-lab alone is "
              f"{100 * total / t:.0f}% of it (start-up {100 * startup / t:.0f}%, steps {100 * loop / t:.0f}%)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
