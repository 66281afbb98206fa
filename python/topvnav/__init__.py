"""TopV-Nav from Python: the agent behind habitat-lab's Agent interface.

    import topvnav
    agent = topvnav.Agent(preset="full", categories="hm3d", depth="normalized")
    agent.reset()                      # the goal is read from observations["objectgoal"]
    action = agent.act(observations)   # 0 stop, 1 move_forward, 2 turn_left, 3 turn_right,
                                       # 4 look_up, 5 look_down

Observations are habitat-lab's ObjectNav dictionaries: ``rgb`` (H, W, 3) uint8, ``depth``
(H, W, 1) float32 (normalised to [0, 1] between the sensor's min and max depth, as
habitat-lab's ``normalize_depth: True`` gives it, or metres with ``depth="metres"``), ``gps``
([forward, right] of the episode's start), ``compass`` (radians turned since the start),
``objectgoal`` (an index into ``categories``) and, for the ground-truth detector,
``semantic`` (H, W, 1) instance ids. The one place Habitat's frames are converted to
topvnav's is ``topvnav_core::habitat`` in the Rust core.

``topvnav.sim.Env`` is the built-in simulator with habitat-lab's interface;
``python -m topvnav.habitat`` runs an evaluation on habitat-lab (or on ``topvnav.sim``).
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native

__all__ = [
    "ACTIONS",
    "Agent",
    "config_text",
    "dataset_categories",
    "habitat_to_world",
    "presets",
]

#: Action names in habitat-lab's ObjectNav index order.
ACTIONS: Tuple[str, ...] = ("stop", "move_forward", "turn_left", "turn_right", "look_up", "look_down")

ConfigLike = Union[None, str, "os.PathLike[str]", Mapping[str, Any]]


def _toml_value(key: str, v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"config: {key}: {v} is not a finite number")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(key, x) for x in v) + "]"
    raise ValueError(f"config: {key}: cannot write a {type(v).__name__} to TOML")


def _to_toml(d: Mapping[str, Any], prefix: str = "") -> str:
    lines = []
    tables = []
    for k, v in d.items():
        name = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping):
            tables.append((name, v))
        elif v is not None:
            lines.append(f"{k} = {_toml_value(name, v)}")
    out = "".join(line + "\n" for line in lines)
    for name, v in tables:
        out += f"\n[{name}]\n" + _to_toml(v, name)
    return out


def config_text(config: ConfigLike) -> Tuple[str, str]:
    """The TOML text of a configuration given as None (the paper's defaults), a dict
    (nested like the TOML file), a path to a TOML file, or TOML text; and its source name
    for error messages."""
    if config is None:
        return "", "config"
    if isinstance(config, Mapping):
        return _to_toml(config), "config"
    if isinstance(config, os.PathLike) or (isinstance(config, str) and "\n" not in config and config.endswith(".toml")):
        path = os.fspath(config)
        try:
            with open(path, encoding="utf-8") as f:
                return f.read(), path
        except OSError as e:
            raise ValueError(f"cannot read {path}: {e}") from e
    if isinstance(config, str):
        return config, "config"
    raise TypeError(f"config must be None, a dict, a TOML path or TOML text, not {type(config).__name__}")


def dataset_categories(name: str) -> list:
    """The goal category names of ``"hm3d"`` (6) or ``"mp3d"`` (21), in objectgoal order."""
    return list(_native.dataset_categories(name))


def presets() -> list:
    """The ablation presets as (name, description) pairs."""
    return list(_native.presets())


def habitat_to_world(position: Sequence[float], rotation: Any) -> Tuple[float, float, float]:
    """A Habitat pose in topvnav's world frame: ``(east, north, heading)`` with the heading
    in radians counter-clockwise from east. ``position`` is Habitat's [x, y, z] (y up);
    ``rotation`` a quaternion as [x, y, z, w] or an object with x, y, z, w attributes
    (numpy-quaternion, magnum)."""
    if all(hasattr(rotation, a) for a in ("x", "y", "z", "w")):
        q = [float(rotation.x), float(rotation.y), float(rotation.z), float(rotation.w)]
    else:
        q = [float(v) for v in rotation]
    if len(q) != 4:
        raise ValueError(f"rotation must be a quaternion [x, y, z, w], got {rotation!r}")
    p = [float(v) for v in position]
    if len(p) != 3:
        raise ValueError(f"position must be [x, y, z], got {position!r}")
    return _native.habitat_to_world(p, q)


def _categories(categories: Union[str, Iterable[str]]) -> list:
    if isinstance(categories, str):
        return dataset_categories(categories)
    return [str(c) for c in categories]


def _scalar(x: Any, name: str) -> float:
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    if a.size != 1:
        raise ValueError(f"{name} must hold one number, got shape {np.shape(x)}")
    return float(a[0])


def _frame(observations: Mapping[str, Any]) -> tuple:
    """habitat-lab's observation dictionary as the arrays the native side reads: ``(rgb or
    None, depth, (gps forward, gps right), compass, semantic or None)``, each contiguous and
    of the dtype it expects (habitat-lab's int32 semantic ids viewed as uint32, no copy)."""
    for key in ("depth", "gps", "compass"):
        if key not in observations:
            raise ValueError(f"observations lack {key!r} (have {sorted(observations)})")
    rgb = observations.get("rgb")
    if rgb is not None:
        rgb = np.asarray(rgb)
        if rgb.ndim == 3 and rgb.shape[-1] == 4:
            rgb = rgb[..., :3]
        rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    depth = np.ascontiguousarray(observations["depth"], dtype=np.float32)
    gps = np.asarray(observations["gps"], dtype=np.float32).reshape(-1)
    if gps.size != 2:
        raise ValueError(f"gps must be [forward, right], got shape {np.shape(observations['gps'])}")
    compass = _scalar(np.asarray(observations["compass"], dtype=np.float32), "compass")
    semantic = observations.get("semantic")
    if semantic is not None:
        semantic = np.asarray(semantic)
        if semantic.dtype == np.int32 and semantic.flags.c_contiguous:
            # habitat-lab's int32 ids, read in place (ids are never negative; one that
            # were would read as an id no category has)
            semantic = semantic.view(np.uint32)
        else:
            semantic = np.ascontiguousarray(semantic, dtype=np.uint32)
    return rgb, depth, (float(gps[0]), float(gps[1])), compass, semantic


class Agent:
    """The TopV-Nav agent (or, with ``config={"reasoner": {"kind": "frontier"}}``, the
    frontier baseline), with habitat-lab's ``reset()`` / ``act(observations)``.

    ``config``: the configuration of ``topvnav eval --config`` as a dict, a TOML path or
    TOML text (None: the paper's defaults); ``preset``: an ablation preset (see
    :func:`presets`); ``categories``: ``"hm3d"``, ``"mp3d"`` or the dataset's names in
    objectgoal order; ``depth``: ``"normalized"`` or ``"metres"``; ``out``: where a model
    reasoner keeps its reply cache.
    """

    def __init__(
        self,
        config: ConfigLike = None,
        preset: Optional[str] = None,
        categories: Union[str, Iterable[str]] = "hm3d",
        depth: str = "normalized",
        out: Union[str, "os.PathLike[str]"] = ".",
    ) -> None:
        text, source = config_text(config)
        self.categories = _categories(categories)
        self._native = _native.NativeAgent(text, source, preset, self.categories, depth, os.fspath(out))
        self._goal: Optional[str] = None
        self._semantic: Optional[list] = None
        self._episode: Optional[str] = None
        self._started = False

    def reset(
        self,
        goal: Union[None, int, str] = None,
        semantic_categories: Optional[Mapping[int, str]] = None,
        episode_id: Optional[str] = None,
    ) -> None:
        """Starts an episode. ``goal`` is a category name or objectgoal index; without it the
        goal is read from the first observation's ``objectgoal`` (habitat-lab's Agent
        interface). ``semantic_categories`` maps the scene's semantic ids to category names
        (needed by the detectors that read semantics on Habitat). ``episode_id`` keys the
        simulated detector's random draws, so an episode sees the same detections as under
        ``topvnav eval``."""
        self._episode = None if episode_id is None else str(episode_id)
        self._semantic = None if semantic_categories is None else [(int(k), str(v)) for k, v in semantic_categories.items()]
        self._goal = None if goal is None else self._goal_name(goal)
        self._started = False
        if self._goal is not None:
            self._native.reset(self._goal, self._semantic, self._episode)
            self._started = True

    def _goal_name(self, goal: Any) -> str:
        if isinstance(goal, str):
            return goal
        return self._native.category_of_index(int(_scalar(goal, "objectgoal")))

    def act(self, observations: Mapping[str, Any]) -> int:
        """The next action index for habitat-lab's observation dictionary (``rgb`` may be
        absent unless the detector is the HTTP one: the built-in detectors read depth and
        semantics)."""
        if not self._started:
            if "objectgoal" not in observations:
                raise ValueError("no goal: call reset(goal) or give observations['objectgoal']")
            self._goal = self._goal_name(observations["objectgoal"])
            self._native.reset(self._goal, self._semantic, self._episode)
            self._started = True
        return self._native.act(*_frame(observations))

    def last_decision(self) -> Optional[dict]:
        """The latest decision: ``step``, ``layout``, ``zoom``, ``markers``, the reasoner's
        answers (``region``, ``target``, ``scores``), ``goal`` (map metres), ``fallback``,
        and the pictures ``avpg``, ``dms``, ``value_map`` as (H, W, 3) uint8 arrays and
        ``values`` as (N, 3) [x, y, P]. None before the first decision."""
        text = self._native.last_decision_json()
        if text is None:
            return None
        d = json.loads(text)
        images = self._native.last_decision_images()
        if images is not None:
            d["avpg"], d["dms"], d["value_map"], d["values"] = images
        return d

    def stats(self) -> dict:
        """Decisions, reasoner calls, fallbacks and detector failures of this episode."""
        return json.loads(self._native.stats_json())

    def map_cells(self) -> Optional[dict]:
        """How many cells of the top-view map are explored, free and obstacles so far (None
        before the first step): what the frames' depth has marked."""
        cells = self._native.map_cells()
        return None if cells is None else dict(zip(("explored", "free", "obstacle"), cells))

    def config_toml(self) -> str:
        """The resolved configuration as TOML (what ``topvnav eval --print-config`` prints)."""
        return self._native.config_toml()

    @property
    def label(self) -> str:
        """A short name of the agent: ``prior``, ``frontier`` or ``openai:MODEL``."""
        return self._native.label()
