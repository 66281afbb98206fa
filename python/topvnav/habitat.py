"""Evaluate topvnav on habitat-lab's ObjectNav (HM3D, MP3D, or the built-in houses through
habitat-lab) through the same evaluation loop as ``topvnav eval`` (the lock, the resume, the
configuration check, the records, the summary, the warnings and the progress bar are the
Rust crate ``topvnav-eval``'s), so ``topvnav report`` and ``topvnav merge`` read both.

    python -m topvnav.habitat --config benchmark/nav/objectnav/objectnav_hm3d.yaml \\
        --override habitat.simulator.type=TopvnavSim-v0 --override habitat.dataset.split=val-mini \\
        --override habitat.dataset.data_path=data/topvnav/val-mini/val-mini.json.gz --out runs/hm
    python -m topvnav.habitat --benchmark hm3d-v1 --out runs/hm3d --limit 20
    python -m topvnav.habitat --simulator topvnav-sim --split val-mini --out runs/sim

The first runs habitat-lab's own Env, task and measures over the built-in simulator
(``TopvnavSim-v0``, :mod:`topvnav.habitat_backend`; the dataset comes from ``topvnav
episodes --habitat-dataset``); the second needs habitat-sim and HM3D's scenes
(``--list-benchmarks`` names the three benchmarks, their overrides and their data,
:mod:`topvnav.benchmarks`); the third needs no habitat-lab. Tested with habitat-lab 0.3.320260507 (PyPI); see docs/habitat.md.

The agent's body, depth camera and success rule are read from habitat-lab's configuration
(:mod:`topvnav.habitat_config`) and written to ``OUT/config.toml``; habitat-lab's measures
give success, the distance to the goal and the start's geodesic distance, from which SPL
and soft SPL are computed with the walked path as ``topvnav eval`` computes them.
Interrupted runs resume: finished episodes are skipped and never run twice. ``--shard I/N``
runs every N-th episode for a batch array job; ``topvnav merge`` joins the shards.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
from typing import Any, Dict, Iterable, List, Optional, Tuple

from . import _frame, _native, config_text
from .benchmarks import BENCHMARKS, describe
from .semantics import check_loaded, load_aliases, scene_instances

__all__ = ["HabitatEpisodes", "habitat_episode_id", "main", "shard_of"]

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


def habitat_episode_id(e: Any) -> str:
    """The id a record names a habitat-lab episode by: ours where the dataset keeps it
    (``info["episode_id"]``, as ``topvnav episodes --habitat-dataset`` writes), else
    ``SCENE/ID``."""
    info = getattr(e, "info", None) or {}
    if "episode_id" in info:
        return str(info["episode_id"])
    return f"{os.path.splitext(os.path.basename(e.scene_id))[0]}/{e.episode_id}"


class HabitatEpisodes:
    """habitat-lab's ``Env`` as the evaluation loop reads it (``topvnav._native.Evaluation``
    calls these): each ``reset()`` starts the next episode and returns its first frame and
    what the loop must know of it; ``step(action)`` returns the next frame and what the step
    did; ``metrics()`` habitat-lab's measures at the end."""

    def __init__(self, env: Any, use_semantic: bool, aliases: Optional[Dict[str, str]] = None,
                 scene_dataset: str = "default", check_semantics: bool = True) -> None:
        self.env = env
        self.use_semantic = use_semantic
        #: Whether a scene without semantic objects is refused (not when replaying actions:
        #: no detector looks).
        self.check_semantics = check_semantics
        self.aliases = load_aliases() if aliases is None else aliases
        self.scene_dataset = scene_dataset
        #: The current scene's id and its instances (a scene's annotation is read once).
        self._scene: Optional[Tuple[str, List[Tuple[int, str]]]] = None

    def _semantic(self, scene_id: str) -> Optional[List[Tuple[int, str]]]:
        """The scene's semantic instances as (id, name), names read as topvnav's categories
        through the alias table (:mod:`topvnav.semantics`); a scene without semantic objects
        is refused with the fix."""
        if not self.use_semantic:
            return None
        if self._scene is None or self._scene[0] != scene_id:
            annotations = self.env.sim.semantic_annotations()
            if self.check_semantics:
                check_loaded(annotations, scene_id, self.scene_dataset)
            self._scene = (scene_id, scene_instances(annotations, self.aliases))
        return self._scene[1]

    def reset(self) -> Tuple[tuple, Dict[str, Any]]:
        obs = self.env.reset()
        ep = self.env.current_episode
        info = ep.info or {}
        goal_ids = [int(g.object_id) for g in ep.goals if getattr(g, "object_id", None) is not None]
        heading = info.get("start_heading")
        return _frame(obs), {
            "episode_id": habitat_episode_id(ep),
            "scene_id": ep.scene_id,
            "goal": ep.object_category,
            "start_position": [float(v) for v in ep.start_position],
            "start_rotation": [float(v) for v in ep.start_rotation],
            "start_heading": None if heading is None else float(heading),
            "goal_ids": goal_ids,
            "semantic": self._semantic(ep.scene_id),
            "distance_to_goal": float(self.env.get_metrics().get("distance_to_goal", 0.0)),
        }

    def step(self, action: int) -> Tuple[tuple, List[float], bool, bool]:
        """One action: the next frame, the agent's position, whether the step collided and
        whether the episode is over (one call a step)."""
        frame = _frame(self.env.step(int(action)))
        sim = self.env.sim
        position = [float(v) for v in sim.get_agent_state().position]
        return frame, position, bool(sim.previous_step_collided), bool(self.env.episode_over)

    def metrics(self) -> Tuple[float, float]:
        """habitat-lab's ``success`` and ``distance_to_goal`` now."""
        m = self.env.get_metrics()
        return float(m.get("success", 0.0)), float(m.get("distance_to_goal", 0.0))


def _freeze_start_up() -> None:
    """Keeps everything made so far (habitat-lab, its config and dataset, numpy, scipy),
    which lives as long as the command, out of the cycle collector's passes: they would walk
    it again and again as the episodes' objects come and go (0.28 s of ten episodes). Only
    for the command's own process."""
    gc.freeze()


def _merge_config(args: argparse.Namespace, habitat_settings: Optional[dict] = None) -> dict:
    """The agent's configuration: ``--topvnav-config`` (a TOML file), then the flags, then
    what habitat-lab's configuration says of the body, the camera and the success rule (the
    agent must plan with the body habitat-lab moves; a file that says otherwise is refused,
    naming both values)."""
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
    # A flag that only matters with another is refused where that other is not in force.
    kind = reasoner.get("kind", "prior")
    for flag, given in (("--base-url", args.base_url), ("--model", args.model)):
        if given and kind != "openai":
            raise SystemExit(
                f"{flag} is for a model server, but the reasoner is {kind}: add --reasoner openai, or leave {flag} out"
            )
    if args.detector_url and detector.get("kind") != "http":
        raise SystemExit(
            f"--detector-url is for a detection server, but the detector is {detector.get('kind', 'the default')}: "
            "add --detector http, or leave --detector-url out"
        )
    if habitat_settings:
        sim = cfg.setdefault("sim", {})
        for section, values in habitat_settings["sim"].items():
            given = sim.setdefault(section, {})
            for key, value in values.items():
                if key in given and given[key] != value:
                    raise SystemExit(
                        f"--topvnav-config sets sim.{section}.{key} = {given[key]!r} but habitat-lab's "
                        f"configuration says {value!r}; the agent must plan with what habitat-lab simulates: "
                        "change one of them"
                    )
                given[key] = value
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


def _evaluation(args: argparse.Namespace, agent_config: dict, split: str, ids: List[str], depth: str) -> Any:
    text, source = config_text(agent_config)
    return _native.Evaluation(text, source, args.preset, split, None, ids, args.out, args.fresh, args.quiet, depth)


def _topvnav_sim(args: argparse.Namespace) -> dict:
    from .sim import Env

    agent_config = _merge_config(args)
    everything = Env(args.split, config=agent_config, depth="metres")
    ids = _select([e["episode_id"] for e in everything.episodes], args.limit, shard_of(args.shard))
    text, source = config_text(agent_config)
    return json.loads(_native.run_builtin(text, source, args.preset, args.split, ids, args.out, args.fresh, args.quiet))


def _habitat(args: argparse.Namespace) -> dict:
    aliases = load_aliases(args.aliases)
    habitat = _import_habitat(args.override)
    from habitat.config import read_write
    from habitat.config.default import get_config

    from .habitat_config import agent_settings

    config = get_config(args.config, args.override or [])
    settings = agent_settings(config)
    agent_config = _merge_config(args, settings)
    sensors_cfg = config.habitat.simulator.agents.main_agent.sim_sensors
    depth = sensors_cfg.depth_sensor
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
    ids = _select([habitat_episode_id(e) for e in dataset.episodes], args.limit, shard_of(args.shard))
    split = args.split or config.habitat.dataset.split
    evaluation = _evaluation(args, agent_config, split, ids, settings["depth_encoding"])
    todo = set(evaluation.todo())
    dataset.episodes = [e for e in dataset.episodes if habitat_episode_id(e) in todo]
    if not dataset.episodes:
        return json.loads(evaluation.finish())
    env = habitat.Env(config=config, dataset=dataset)
    _freeze_start_up()
    try:
        episodes = HabitatEpisodes(env, use_semantic, aliases, str(config.habitat.simulator.scene_dataset),
                                   check_semantics=not args.replay)
        return json.loads(evaluation.run(episodes, args.replay))
    finally:
        env.close()


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m topvnav.habitat",
        description="Run topvnav on habitat-lab ObjectNav (or on the built-in simulator) through the evaluation "
        "loop of `topvnav eval`: the same episodes.jsonl, summary.json, config.toml and maps/. Without habitat-sim, "
        "choose the built-in simulator as habitat-lab's: --override habitat.simulator.type=TopvnavSim-v0 with a "
        "dataset from `topvnav episodes --habitat-dataset DIR` (docs/habitat.md).",
    )
    p.add_argument("--benchmark", choices=sorted(BENCHMARKS),
                   help="one of the paper's benchmarks: its habitat-lab config and overrides (--list-benchmarks "
                   "shows them and where the data comes from); --override adds to them")
    p.add_argument("--list-benchmarks", action="store_true", help="print the benchmarks, their commands and data")
    p.add_argument("--config", help="habitat-lab task config, e.g. benchmark/nav/objectnav/objectnav_hm3d.yaml")
    p.add_argument("--override", action="append",
                   help="a habitat config override, e.g. habitat.dataset.split=val or "
                   "habitat.simulator.type=TopvnavSim-v0 (repeat for several)")
    p.add_argument("--simulator", choices=["habitat", "topvnav-sim"], default="habitat")
    p.add_argument("--split", default=None, help="with --simulator topvnav-sim: val-mini, val, val-mp3d or a split file")
    p.add_argument("--out", help="output folder (resumed if it holds results)")
    p.add_argument("--limit", type=int, help="only the first N episodes")
    p.add_argument("--shard", help="only shard I of N, e.g. 3/8")
    p.add_argument("--fresh", action="store_true", help="discard earlier results in OUT")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--preset", help="an ablation preset (topvnav eval --list-presets)")
    p.add_argument("--reasoner", choices=["prior", "frontier", "openai", "reader"])
    p.add_argument("--base-url", help="OpenAI-compatible API root (with --reasoner openai)")
    p.add_argument("--model", help="model name (with --reasoner openai)")
    p.add_argument("--detector", choices=["simulated", "ground_truth", "http"])
    p.add_argument("--detector-url", help="detection server endpoint (docs/detector-protocol.md)")
    p.add_argument("--topvnav-config", help="a topvnav TOML configuration file")
    p.add_argument("--aliases", metavar="FILE",
                   help="the table that reads semantic annotations' names as topvnav's categories (default: the "
                   "package's semantic_aliases.json; docs/habitat.md)")
    p.add_argument("--replay", metavar="RUN",
                   help="play back the actions of an earlier run's episodes (RUN/maps/*/trajectory.json) instead "
                   "of asking the agent: the same walks, measured again by habitat-lab")
    return p


def main(argv: Optional[Iterable[str]] = None) -> int:
    args = parser().parse_args(None if argv is None else list(argv))
    if args.list_benchmarks:
        print(describe())
        return 0
    if not args.out:
        raise SystemExit("--out is required: the folder the records go to")
    if args.benchmark:
        if args.config:
            raise SystemExit(f"--benchmark {args.benchmark} names its config; give --config or --benchmark, not both")
        given = BENCHMARKS[args.benchmark].arguments()
        args.config = given[1]
        args.override = given[3::2] + (args.override or [])
    try:
        if args.simulator == "topvnav-sim":
            args.split = args.split or "val-mini"
            summary = _topvnav_sim(args)
        else:
            if not args.config:
                raise SystemExit("--config or --benchmark is required with --simulator habitat")
            summary = _habitat(args)
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"{summary['agent']} on {summary['split']} ({summary['episodes']} episodes): "
          f"SR {100 * summary['sr']:.1f}%  SPL {summary['spl']:.3f}  soft SPL {summary['soft_spl']:.3f}")
    print(f"results: {os.path.join(args.out, 'episodes.jsonl')} and {os.path.join(args.out, 'summary.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
