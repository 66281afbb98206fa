"""The agent's cost per step through the Python package, on frames as habitat-lab gives them.

Records the first STEPS steps of EPISODES episodes of the built-in simulator
(`topvnav.sim.Env`, normalised depth, int32 semantic ids as habitat-lab's sensor casts them,
no colour), then replays those frames to fresh agents ROUNDS times and prints the best
round's mean `Agent.act` time. The frames do not depend on what the agent does in the
replay, so only the agent's step is timed: the hand-over of numpy arrays and the method.
Run it once per build of the extension, alternately, to compare two builds (`PYTHONPATH`
naming a folder that holds the other build first).

Usage (from the repository root; the topvnav package installed):

  python bench/habitat/act.py [--episodes 2] [--steps 150] [--rounds 8]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import topvnav
import topvnav.sim


def started(semantic: dict, episode: str) -> topvnav.Agent:
    """A fresh agent at the start of `episode` (normalised depth, as habitat-lab's)."""
    agent = topvnav.Agent(depth="normalized")
    agent.reset(semantic_categories=semantic, episode_id=episode)
    return agent


def record(episodes: int, steps: int) -> list:
    """(semantic categories, episode id, frames) of the first `steps` steps of each episode."""
    env = topvnav.sim.Env("val-mini", depth="normalized")
    out = []
    for _ in range(episodes):
        obs = env.reset()
        semantic = env.semantic_categories()
        episode = env.current_episode["episode_id"]
        agent = started(semantic, episode)
        frames = []
        while not env.episode_over and len(frames) < steps:
            frame = {k: np.array(v, copy=True) for k, v in obs.items() if k != "rgb"}
            frame["semantic"] = frame["semantic"].astype(np.int32)
            frames.append(frame)
            obs = env.step(agent.act(obs))
        out.append((semantic, episode, frames))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=2, help="episodes of val-mini to record (default 2)")
    p.add_argument("--steps", type=int, default=150, help="steps recorded per episode at most (default 150)")
    p.add_argument("--rounds", type=int, default=8, help="replays; the best one's mean counts (default 8)")
    args = p.parse_args()
    recorded = record(args.episodes, args.steps)
    steps = sum(len(frames) for _, _, frames in recorded)
    best = float("inf")
    for _ in range(args.rounds):
        spent = 0.0
        for semantic, episode, frames in recorded:
            agent = started(semantic, episode)
            for frame in frames:
                t = time.perf_counter()
                agent.act(frame)
                spent += time.perf_counter() - t
        best = min(best, spent / steps)
    print(f"Agent.act: {best * 1e3:.3f} ms a step (best of {args.rounds} replays of {steps} frames)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
