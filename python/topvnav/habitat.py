"""Evaluate topvnav on habitat-lab's ObjectNav (HM3D, MP3D, or the built-in houses through
habitat-lab), writing the same ``episodes.jsonl`` and ``summary.json`` as ``topvnav eval``, so
``topvnav report`` reads both.

    python -m topvnav.habitat --config benchmark/nav/objectnav/objectnav_hm3d.yaml \
        --override habitat.simulator.type=TopvnavSim-v0 --override habitat.dataset.split=val-mini \
        --override habitat.dataset.data_path=data/topvnav/val-mini/val-mini.json.gz --out runs/hm
    python -m topvnav.habitat --config benchmark/nav/objectnav/objectnav_hm3d.yaml --out runs/hm3d
    python -m topvnav.habitat --simulator topvnav-sim --split val-mini --out runs/sim

The first runs habitat-lab's own Env, task and measures over the built-in simulator
(``TopvnavSim-v0``, :mod:`topvnav.habitat_backend`; the dataset comes from ``topvnav
episodes --habitat-dataset``); the second needs habitat-sim for HM3D's scenes; the third
needs no habitat-lab. Tested with habitat-lab 0.3.320260507 (PyPI); see docs/habitat.md.
Interrupted runs resume: finished episodes are skipped and never run twice. ``--shard I/N``
runs every N-th episode for a batch array job; ``topvnav merge`` joins the shards.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
from typing import Any, Callable, Dict, Iterable, List, Optional, Tuple

from . import ACTIONS, Agent, _native

__all__ = ["habitat_episode_id", "main", "run_episodes", "shard_of"]

#: Names in HM3D / MP3D semantic annotations that mean one of topvnav's categories.
SEMANTIC_ALIASES: Dict[str, str] = {
    "tv": "tv_monitor",
    "television": "tv_monitor",
    "monitor": "tv_monitor",
    "couch": "sofa",
    "potted plant": "plant",
    "plant": "plant",
    "chest of drawers": "chest_of_drawers",
    "gym equipment": "gym_equipment",
}


def shard_of(text: Optional[str]) -> Optional[Tuple[int, int]]:
    """Parses ``I/N`` with 0 <= I < N."""
    if text is None:
        return None
    try:
        i, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise SystemExit(f"--shard takes I/N, e.g. 0/4, not {text!r}")
    if n <= 0 or not 0 <= i < n:
        raise SystemExit(f"--shard {text}: need 0 <= I < N")
    return i, n


def _select(ids: List[str], limit: Optional[int], shard: Optional[Tuple[int, int]]) -> List[str]:
    if limit is not None:
        ids = ids[:limit]
    if shard is not None:
        i, n = shard
        ids = [e for k, e in enumerate(ids) if k % n == i]
    return ids


def _progress(done: int, total: int, started: float) -> None:
    if not sys.stderr.isatty():
        return
    rate = (time.time() - started) / max(done, 1)
    sys.stderr.write(f"\r{done}/{total} episodes, {rate:.1f} s each")
    sys.stderr.flush()


def run_episodes(
    env: Any,
    agent: Agent,
    count: int,
    out: str,
    split: str,
    record_of: Callable[[Any, Agent, dict], dict],
    semantic_of: Optional[Callable[[Any], Optional[dict]]] = None,
    after_step: Optional[Callable[[Any, dict], None]] = None,
    episode_of: Optional[Callable[[Any], str]] = None,
    after_reset: Optional[Callable[[Any, dict], None]] = None,
) -> dict:
    """Runs ``count`` episodes of a habitat-lab-like ``env`` (``reset``, ``step``,
    ``episode_over``, ``get_metrics``, ``current_episode``) with ``agent``, appending one
    record per episode to ``out/episodes.jsonl`` (``episode_of`` names each episode for the
    simulated detector's draws) (flushed and synced, so a killed run loses
    only the episode it was in) and its actions, by name, to ``out/actions.jsonl``, and
    writing ``out/summary.json``; returns the summary."""
    os.makedirs(out, exist_ok=True)
    jsonl = os.path.join(out, "episodes.jsonl")
    with open(os.path.join(out, "config.toml"), "w", encoding="utf-8") as f:
        f.write(agent.config_toml())
    started = time.time()
    with open(jsonl, "a", encoding="utf-8") as sink, open(os.path.join(out, "actions.jsonl"), "a", encoding="utf-8") as acts:
        for k in range(count):
            t0 = time.time()
            obs = env.reset()
            agent.reset(
                semantic_categories=semantic_of(env) if semantic_of else None,
                episode_id=episode_of(env) if episode_of else None,
            )
            t_agent = t_sim = 0.0
            timing: Dict[str, Any] = {"actions": []}
            if after_reset is not None:
                after_reset(env, timing)
            while not env.episode_over:
                t = time.time()
                action = agent.act(obs)
                t_agent += time.time() - t
                timing["actions"].append(action)
                t = time.time()
                obs = env.step(action)
                t_sim += time.time() - t
                if after_step is not None:
                    after_step(env, timing)
            timing.update(seconds_agent=t_agent, seconds_sim=t_sim, seconds=time.time() - t0)
            record = record_of(env, agent, timing)
            names = [ACTIONS[int(a)] for a in timing["actions"]]
            acts.write(json.dumps({"episode_id": record["episode_id"], "actions": names}) + "\n")
            acts.flush()
            sink.write(_native.record_line(json.dumps(record)))
            sink.flush()
            os.fsync(sink.fileno())
            _progress(k + 1, count, started)
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    return json.loads(_native.write_summary(jsonl, split, agent.label))


def _agent_fields(agent: Agent, timing: dict) -> dict:
    s = agent.stats()
    fields = {
        "decisions": s["decisions"],
        "reasoner_calls": s["reasoner_calls"],
        "fallbacks": s["fallbacks"],
        "detector_failures": s["detector_failures"],
        "seconds_sim": timing["seconds_sim"],
        "seconds_agent": max(0.0, timing["seconds_agent"] - s.get("seconds_model", 0.0)),
        "seconds_model": s.get("seconds_model", 0.0),
        "seconds": timing["seconds"],
    }
    if s.get("legibility") is not None:
        fields["legibility"] = s["legibility"]
    return fields


def _sim_record(env: Any, agent: Agent, timing: dict) -> dict:
    line = _native.sim_record(env._native, agent._native, timing["seconds_sim"], timing["seconds_agent"], timing["seconds"])
    return json.loads(line)


def _freeze_start_up() -> None:
    """Keeps everything made so far (habitat-lab, its config and dataset, numpy, scipy),
    which lives as long as the command, out of the cycle collector's passes: they would walk
    it again and again as the episodes' objects come and go (0.28 s of ten episodes). Only
    for the command's own process, never inside :func:`run_episodes` (a library call must
    not freeze its caller's objects)."""
    gc.freeze()


def _topvnav_sim(args: argparse.Namespace, agent_config: Any) -> dict:
    from .sim import Env

    everything = Env(args.split, config=agent_config, depth="metres")
    ids = _select([e["episode_id"] for e in everything.episodes], args.limit, shard_of(args.shard))
    done = set(_finished(args))
    todo = [e for e in ids if e not in done]
    if done & set(ids):
        print(f"resuming: {len(done & set(ids))} of {len(ids)} episodes already in {args.out}", file=sys.stderr)
    agent = _agent(args, agent_config, everything.categories, "metres")
    if not todo:
        return json.loads(_native.write_summary(os.path.join(args.out, "episodes.jsonl"), args.split, agent.label))
    env = Env(args.split, episode_ids=todo, config=agent_config, depth="metres")
    _freeze_start_up()
    return run_episodes(
        env,
        agent,
        len(todo),
        args.out,
        args.split,
        _sim_record,
        lambda e: e.semantic_categories(),
        episode_of=lambda e: e.current_episode["episode_id"],
    )


def _finished(args: argparse.Namespace) -> List[str]:
    jsonl = os.path.join(args.out, "episodes.jsonl")
    if args.fresh and os.path.exists(jsonl):
        os.remove(jsonl)
    return list(_native.finished_ids(jsonl)) if os.path.exists(jsonl) else []


def _agent(args: argparse.Namespace, config: Any, categories: List[str], depth: str) -> Agent:
    return Agent(config=config, preset=args.preset, categories=categories, depth=depth, out=args.out)


def _merge_config(args: argparse.Namespace, sensors: Optional[dict] = None) -> dict:
    """The agent's configuration: ``--topvnav-config`` (a TOML file), then the flags, then
    the sensors read off the habitat config (they must match what the agent is fed)."""
    cfg: dict = {}
    if args.topvnav_config:
        import tomllib  # Python 3.11+; on older Pythons pass the settings as flags

        with open(args.topvnav_config, "rb") as f:
            cfg = tomllib.load(f)
    reasoner = cfg.setdefault("reasoner", {})
    if args.reasoner:
        reasoner["kind"] = args.reasoner
    if args.base_url:
        reasoner.setdefault("openai", {})["base_url"] = args.base_url
    if args.model:
        reasoner.setdefault("openai", {})["model"] = args.model
    detector = cfg.setdefault("detector", {})
    if args.detector:
        detector["kind"] = args.detector
    if args.detector_url:
        detector.setdefault("http", {})["url"] = args.detector_url
    if sensors:
        cfg.setdefault("sim", {}).setdefault("sensors", {}).update(sensors)
    return cfg


def _wants_backend(overrides: Optional[List[str]]) -> bool:
    """Whether the overrides choose topvnav's habitat-lab simulator."""
    from .habitat_backend import SIMULATOR

    return any(o.replace(" ", "") == f"habitat.simulator.type={SIMULATOR}" for o in overrides or [])


def _import_habitat(overrides: Optional[List[str]]) -> Any:
    """Imports habitat-lab; with ``TopvnavSim-v0`` chosen and no habitat-sim installed, on
    the import stand-ins (the one explicit opt-in, announced on stderr), and registers the
    backend."""
    backend = _wants_backend(overrides)
    if backend:
        from .habitat_backend import standins

        standins.install()
    try:
        import habitat
    except ImportError as e:
        hint = (
            "" if backend else "; without habitat-sim, run on topvnav's backend: "
            "--override habitat.simulator.type=TopvnavSim-v0 (docs/habitat.md)"
        )
        raise SystemExit(f"cannot import habitat-lab: {e}{hint}")
    if backend:
        from .habitat_backend import register

        register()
    return habitat


def habitat_episode_id(e: Any) -> str:
    """The id a record names a habitat-lab episode by: ours where the dataset keeps it
    (``info["episode_id"]``, as ``topvnav episodes --habitat-dataset`` writes), else
    ``SCENE/ID``."""
    info = getattr(e, "info", None) or {}
    if "episode_id" in info:
        return str(info["episode_id"])
    return f"{os.path.splitext(os.path.basename(e.scene_id))[0]}/{e.episode_id}"


def _habitat(args: argparse.Namespace) -> dict:
    habitat = _import_habitat(args.override)
    from habitat.config import read_write
    from habitat.config.default import get_config

    config = get_config(args.config, args.override or [])
    sensors_cfg = config.habitat.simulator.agents.main_agent.sim_sensors
    depth = sensors_cfg.depth_sensor
    sensors = {
        "width": int(depth.width),
        "height": int(depth.height),
        "hfov_deg": float(depth.hfov),
        "camera_height": float(depth.position[1]),
        "min_depth": float(depth.min_depth),
        "max_depth": float(depth.max_depth),
    }
    encoding = "normalized" if depth.normalize_depth else "metres"
    agent_config = _merge_config(args, sensors)
    # The built-in detectors (simulated, the default, and ground_truth) read the semantic
    # image; only the HTTP detector reads colour.
    use_semantic = agent_config.get("detector", {}).get("kind", "simulated") != "http"
    with read_write(config):
        if use_semantic and "rgb_sensor" in sensors_cfg:
            # Nothing reads colour (as `topvnav eval` then skips shading): no RGB sensor.
            del sensors_cfg["rgb_sensor"]
        if use_semantic and "semantic_sensor" not in sensors_cfg:
            from habitat.config.default_structured_configs import HabitatSimSemanticSensorConfig

            sensors_cfg.semantic_sensor = HabitatSimSemanticSensorConfig(
                width=int(depth.width), height=int(depth.height), hfov=depth.hfov, position=list(depth.position)
            )
        # Every episode exactly once, in the dataset's order: no shuffling, no forced scene
        # switches that would skip episodes of a scene.
        it = config.habitat.environment.iterator_options
        it.shuffle = False
        it.max_scene_repeat_steps = -1
        it.max_scene_repeat_episodes = -1
    dataset = habitat.make_dataset(config.habitat.dataset.type, config=config.habitat.dataset)
    names = sorted(dataset.category_to_task_category_id, key=dataset.category_to_task_category_id.get)
    ids = _select([habitat_episode_id(e) for e in dataset.episodes], args.limit, shard_of(args.shard))
    done = set(_finished(args))
    wanted = set(ids) - done
    if done & set(ids):
        print(f"resuming: {len(done & set(ids))} of {len(ids)} episodes already in {args.out}", file=sys.stderr)
    dataset.episodes = [e for e in dataset.episodes if habitat_episode_id(e) in wanted]
    agent = _agent(args, agent_config, names, encoding)
    split = args.split or config.habitat.dataset.split
    if not dataset.episodes:
        return json.loads(_native.write_summary(os.path.join(args.out, "episodes.jsonl"), split, agent.label))
    env = habitat.Env(config=config, dataset=dataset)

    def semantic_of(e: Any) -> Optional[dict]:
        if not use_semantic:
            return None
        out = {}
        for obj in e.sim.semantic_annotations().objects:
            if obj is None or obj.category is None:
                continue
            name = obj.category.name().lower().strip()
            name = SEMANTIC_ALIASES.get(name, name.replace(" ", "_"))
            sid = getattr(obj, "semantic_id", None)
            out[int(sid) if sid is not None else int(obj.id.split("_")[-1])] = name
        return out

    def record_of(e: Any, a: Agent, timing: dict) -> dict:
        m = e.get_metrics()
        ep = e.current_episode
        record = {
            "episode_id": habitat_episode_id(ep),
            "scene": ep.scene_id,
            "goal_category": ep.object_category,
            "success": bool(m.get("success", 0.0) > 0.5),
            "spl": float(m.get("spl", 0.0)),
            "soft_spl": float(m.get("soft_spl", m.get("softspl", 0.0))),
            "distance_to_goal": float(m.get("distance_to_goal", 0.0)),
            "steps": len(timing["actions"]),
            "path_length": float(timing.get("path_length", 0.0)),
            # habitat-lab's own start distance (what its SPL divides by).
            "geodesic_distance": float(timing.get("start_distance", (ep.info or {}).get("geodesic_distance", 0.0))),
            "collisions": int(timing.get("collisions", 0)),
            "end_reason": "stop" if timing["actions"] and timing["actions"][-1] == 0 else "step_limit",
            "goal_seen_step": None,
        }
        record.update(_agent_fields(a, timing))
        return record

    def after_reset(e: Any, timing: dict) -> None:
        timing["start_distance"] = float(e.get_metrics().get("distance_to_goal", 0.0))

    def after_step(e: Any, timing: dict) -> None:
        # Metres walked: habitat-lab has no such metric, so sum the agent's displacements.
        p = [float(v) for v in e.sim.get_agent_state().position]
        prev = timing.get("position", [float(v) for v in e.current_episode.start_position])
        timing["path_length"] = timing.get("path_length", 0.0) + sum((a - b) ** 2 for a, b in zip(p, prev)) ** 0.5
        timing["position"] = p
        timing["collisions"] = timing.get("collisions", 0) + int(bool(e.sim.previous_step_collided))

    _freeze_start_up()
    return run_episodes(
        env,
        agent,
        len(dataset.episodes),
        args.out,
        split,
        record_of,
        semantic_of,
        after_step,
        episode_of=lambda e: habitat_episode_id(e.current_episode),
        after_reset=after_reset,
    )


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m topvnav.habitat",
        description="Run topvnav on habitat-lab ObjectNav (or on the built-in simulator) and write "
        "episodes.jsonl and summary.json as `topvnav eval` does. Without habitat-sim, choose the "
        "built-in simulator as habitat-lab's: --override habitat.simulator.type=TopvnavSim-v0 with a "
        "dataset from `topvnav episodes --habitat-dataset DIR` (docs/habitat.md).",
    )
    p.add_argument("--config", help="habitat-lab task config, e.g. benchmark/nav/objectnav/objectnav_hm3d.yaml")
    p.add_argument("--override", action="append",
                   help="a habitat config override, e.g. habitat.dataset.split=val or "
                   "habitat.simulator.type=TopvnavSim-v0 (repeat for several)")
    p.add_argument("--simulator", choices=["habitat", "topvnav-sim"], default="habitat")
    p.add_argument("--split", default=None, help="with --simulator topvnav-sim: val-mini, val, val-mp3d or a split file")
    p.add_argument("--out", required=True, help="output folder (resumed if it holds results)")
    p.add_argument("--limit", type=int, help="only the first N episodes")
    p.add_argument("--shard", help="only shard I of N, e.g. 3/8")
    p.add_argument("--fresh", action="store_true", help="discard earlier results in OUT")
    p.add_argument("--preset", help="an ablation preset (topvnav eval --list-presets)")
    p.add_argument("--reasoner", choices=["prior", "frontier", "openai", "reader"])
    p.add_argument("--base-url", help="OpenAI-compatible API root (with --reasoner openai)")
    p.add_argument("--model", help="model name (with --reasoner openai)")
    p.add_argument("--detector", choices=["ground_truth", "http"])
    p.add_argument("--detector-url", help="detection server endpoint (docs/detector-protocol.md)")
    p.add_argument("--topvnav-config", help="a topvnav TOML configuration file")
    return p


def main(argv: Optional[Iterable[str]] = None) -> int:
    args = parser().parse_args(None if argv is None else list(argv))
    try:
        if args.simulator == "topvnav-sim":
            args.split = args.split or "val-mini"
            summary = _topvnav_sim(args, _merge_config(args))
        else:
            if not args.config:
                raise SystemExit("--config is required with --simulator habitat")
            summary = _habitat(args)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{summary['agent']} on {summary['split']} ({summary['episodes']} episodes): "
          f"SR {100 * summary['sr']:.1f}%  SPL {summary['spl']:.3f}  soft SPL {summary['soft_spl']:.3f}")
    print(f"results: {os.path.join(args.out, 'episodes.jsonl')} and {os.path.join(args.out, 'summary.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
