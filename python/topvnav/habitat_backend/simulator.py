"""``TopvnavSim-v0``: habitat-lab's ``Simulator`` interface over the built-in simulator.

What habitat-lab 0.3's ObjectNav path calls, and what each does here:

* ``reconfigure(config, episode)`` loads the episode's house (``config.scene``) and keeps
  the start state habitat-lab's task wrote into the agent config; ``reset()`` puts the
  agent there, camera level.
* ``step(action)`` moves with ``topvnav eval``'s dynamics (``move_forward``,
  ``turn_left``, ``turn_right``); ``step(None)`` (after ``stop``, ``look_up`` and
  ``look_down``, which habitat-lab performs by rotating every sensor's node about x) tilts
  the camera by the angle the sensor nodes turned.
* the sensor suite is habitat-lab's RGB, depth and semantic sensor configs
  (``HabitatSimRGBSensor`` …) read for resolution, HFOV, position, min/max depth and
  ``normalize_depth``, observations made exactly as habitat-lab's sensor classes make them;
* ``get_agent_state`` (position, ``np.quaternion`` rotation), ``set_agent_state``,
  ``get_observations_at``, ``geodesic_distance`` (to a point or to the nearest of many
  view points, on our 5 cm grid), ``sample_navigable_point``, ``is_navigable``,
  ``previous_step_collided``, ``semantic_annotations``, ``seed``, ``close``, ``render``;
* habitat-sim's path finding: ``pathfinder`` (``is_navigable``, ``snap_point``,
  ``get_random_navigable_point``, ``find_path`` of a ``ShortestPath`` or
  ``MultiGoalShortestPath``, ``island_radius``, ``navigable_area``, ``get_bounds``,
  ``seed``) and ``make_greedy_follower``, as habitat-lab's ``ShortestPathFollower`` uses it.

Every frame conversion happens in the Rust core (``topvnav_core::habitat``,
``topvnav_sim::habitat_dataset``).
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence

import numpy as np
import quaternion  # numpy-quaternion, a habitat-lab dependency
from gym import spaces

import habitat
from habitat.config.default import get_agent_config
from habitat.core.registry import registry
from habitat.core.simulator import (
    AgentState,
    DepthSensor,
    RGBSensor,
    SemanticSensor,
    Sensor,
    SensorSuite,
    Simulator,
)

from .. import _native, config_text
from ..habitat_config import body_of
from . import SIMULATOR

try:  # real magnum with a real habitat-sim; the stand-in's otherwise
    import magnum as mn
except ImportError:  # pragma: no cover - habitat-lab itself needs magnum to import
    mn = None

__all__ = ["TopvnavSim"]


class _Node:
    """A sensor's scene node: habitat-lab tilts cameras by setting ``rotation``."""

    def __init__(self) -> None:
        self.rotation = mn.Quaternion.identity_init() if mn is not None else None

    def pitch(self) -> float:
        """The node's rotation about x, radians (positive up)."""
        q = self.rotation
        if q is None:
            return 0.0
        return 2.0 * math.atan2(float(q.vector.x), float(q.scalar))


class _SensorHandle:
    def __init__(self) -> None:
        self.node = _Node()


class _Agent:
    """``sim.agents[0]``: its ``sensors`` by uuid, each with a ``node``."""

    def __init__(self, uuids: Sequence[str]) -> None:
        self.sensors: Dict[str, _SensorHandle] = {u: _SensorHandle() for u in uuids}

    def level(self) -> None:
        for s in self.sensors.values():
            s.node = _Node()

    def pitch(self) -> float:
        return next(iter(self.sensors.values())).node.pitch() if self.sensors else 0.0


class _Category:
    def __init__(self, name: str) -> None:
        self._name = name

    def name(self, mapping: str = "") -> str:
        return self._name

    def index(self, mapping: str = "") -> int:
        return 0


class _Box:
    def __init__(self, center: Sequence[float], sizes: Sequence[float]) -> None:
        self.center = np.array(center, dtype=np.float64)
        self.sizes = np.array(sizes, dtype=np.float64)


class _Object:
    """One object of ``semantic_annotations().objects``, as habitat-sim's ``SemanticObject``."""

    def __init__(self, instance: int, category: str, center: Sequence[float], sizes: Sequence[float]) -> None:
        self.id = f"0_0_{instance}"
        self.semantic_id = instance
        self.category = _Category(category)
        self.aabb = _Box(center, sizes)
        self.obb = self.aabb
        self.region = None


class _SemanticScene:
    def __init__(self, objects: List[_Object]) -> None:
        self.objects = objects
        self.categories = sorted({o.category.name() for o in objects})
        self.levels: List[Any] = []
        self.regions: List[Any] = []


class _Camera(Sensor):
    """A camera of the suite; ``get_observation`` reads the simulator's latest frame."""

    kind = ""

    def __init__(self, sim: "TopvnavSim", uuid: str, config: Any) -> None:
        self._sim = sim
        self._uuid = uuid
        super().__init__(config=config)

    def _get_uuid(self, *args: Any, **kwargs: Any) -> str:
        return self._uuid


class _RGB(_Camera, RGBSensor):
    def _get_observation_space(self, *args: Any, **kwargs: Any) -> spaces.Box:
        return spaces.Box(low=0, high=255, shape=(self.config.height, self.config.width, 3), dtype=np.uint8)

    def get_observation(self, *args: Any, **kwargs: Any) -> np.ndarray:
        rgb = self._sim._frame()[0]
        if rgb is None:  # pragma: no cover - the suite has an RGB sensor whenever this runs
            raise RuntimeError(f"{SIMULATOR}: no colour was rendered")
        return rgb


class _Depth(_Camera, DepthSensor):
    def __init__(self, sim: "TopvnavSim", uuid: str, config: Any) -> None:
        self.min_depth_value = float(config.min_depth)
        self.max_depth_value = float(config.max_depth)
        self.normalize_depth = bool(config.normalize_depth)
        super().__init__(sim, uuid, config)

    def _get_observation_space(self, *args: Any, **kwargs: Any) -> spaces.Box:
        shape = (self.config.height, self.config.width, 1)
        if self.normalize_depth:
            return spaces.Box(low=0, high=1, shape=shape, dtype=np.float32)
        return spaces.Box(low=self.min_depth_value, high=self.max_depth_value, shape=shape, dtype=np.float32)

    def get_observation(self, *args: Any, **kwargs: Any) -> np.ndarray:
        # As habitat-lab's HabitatSimDepthSensor makes it (clipped to the range, a channel
        # added, normalised to [0, 1] when asked): the Rust side does the same float32
        # operations in one pass.
        return self._sim._frame()[1]


class _Semantic(_Camera, SemanticSensor):
    def _get_observation_space(self, *args: Any, **kwargs: Any) -> spaces.Box:
        return spaces.Box(
            low=np.iinfo(np.uint32).min,
            high=np.iinfo(np.uint32).max,
            shape=(self.config.height, self.config.width, 1),
            dtype=np.int32,
        )

    def get_observation(self, *args: Any, **kwargs: Any) -> np.ndarray:
        # habitat-lab's HabitatSimSemanticSensor casts habitat-sim's uint32 ids to int32;
        # ids are small, so the same bits are viewed as int32 (no copy).
        return self._sim._frame()[2].view(np.int32)


#: habitat-lab's sensor config types and the cameras that play them.
_CAMERAS = {
    "HabitatSimRGBSensor": _RGB,
    "HabitatSimDepthSensor": _Depth,
    "HabitatSimSemanticSensor": _Semantic,
}


def _sim_toml(config: Any, sensors: Dict[str, Any], depth: Optional[Any]) -> str:
    """The ``[sim]`` settings of a topvnav configuration that habitat-lab's simulator
    config stands for. All cameras must share resolution, HFOV and position (the
    renderer draws the three images from one camera); min/max depth come from the depth
    sensor ``depth``, where there is one."""
    cams = list(sensors.values())
    if not cams:
        raise ValueError(f"{SIMULATOR}: the agent has no RGB, depth or semantic sensor")
    first_key, first = next(iter(sensors.items()))
    for key, c in sensors.items():
        for field in ("width", "height", "hfov", "position"):
            if list(np.ravel(c[field])) != list(np.ravel(first[field])):
                raise ValueError(
                    f"{SIMULATOR}: sim_sensors.{key}.{field} = {c[field]} differs from "
                    f"sim_sensors.{first_key}.{field} = {first[field]}; the built-in renderer draws every "
                    "image from one camera, so they must agree"
                )
        if any(float(v) != 0.0 for v in c.get("orientation", [0.0, 0.0, 0.0])):
            raise ValueError(f"{SIMULATOR}: sim_sensors.{key}.orientation must be [0, 0, 0] (tilt with look_up/look_down)")
    cfg: Dict[str, Any] = {
        "sim": {
            "sensors": {
                "width": int(first["width"]),
                "height": int(first["height"]),
                "hfov_deg": float(first["hfov"]),
                "camera_height": float(first["position"][1]),
            },
            "body": body_of(config),
        }
    }
    if depth is not None:
        cfg["sim"]["sensors"].update(min_depth=float(depth["min_depth"]), max_depth=float(depth["max_depth"]))
    return config_text(cfg)[0]


def _quaternion(coeffs: Sequence[float]) -> quaternion.quaternion:
    x, y, z, w = (float(v) for v in coeffs)
    return quaternion.quaternion(w, x, y, z)


def _coeffs(rotation: Any) -> List[float]:
    """[x, y, z, w] of a numpy-quaternion, a magnum quaternion or a sequence."""
    if isinstance(rotation, quaternion.quaternion):
        return [rotation.x, rotation.y, rotation.z, rotation.w]
    if hasattr(rotation, "vector") and hasattr(rotation, "scalar"):
        v = rotation.vector
        return [float(v[0]), float(v[1]), float(v[2]), float(rotation.scalar)]
    c = [float(v) for v in rotation]
    if len(c) != 4:
        raise ValueError(f"a rotation is a quaternion [x, y, z, w], not {rotation!r}")
    return c


@registry.register_simulator(name=SIMULATOR)
class TopvnavSim(Simulator):
    """The built-in simulator behind habitat-lab's ``Simulator`` interface."""

    def __init__(self, config: Any, *args: Any, **kwargs: Any) -> None:
        self.habitat_config = config
        agent = get_agent_config(config)
        specs: Dict[str, Any] = {}
        for key, spec in agent.sim_sensors.items():
            if spec.type not in _CAMERAS:
                raise ValueError(
                    f"{SIMULATOR}: sim_sensors.{key} has type {spec.type}; the built-in simulator renders "
                    f"{', '.join(_CAMERAS)}"
                )
            specs[key] = spec
        depth = next((c for c in specs.values() if c.type == "HabitatSimDepthSensor"), None)
        colour = any(c.type == "HabitatSimRGBSensor" for c in specs.values())
        encoding = "normalized" if depth is not None and depth.normalize_depth else "metres"
        self._native = _native.NativeSim(_sim_toml(config, specs, depth), "habitat-lab simulator config", colour, encoding)
        cams = []
        for key, spec in specs.items():
            uuid = spec.uuid if "uuid" in spec and spec.uuid else key.replace("_sensor", "")
            cams.append(_CAMERAS[spec.type](self, uuid, spec))
        self._sensor_suite = SensorSuite(cams)
        self.agents = [_Agent([c.uuid for c in cams])]
        self._action_space = spaces.Discrete(6)
        self._scene: Optional[str] = None
        self._start: Optional[tuple] = None
        self._heading: Optional[float] = None
        self._pitch_seen = 0.0
        self._collided = False
        self._cached: Optional[tuple] = None
        self._targets: Optional[tuple] = None
        self._pathfinder = _PathFinder(self)
        self.reconfigure(config)

    # --- configuration and episodes ---------------------------------------------------

    @property
    def sensor_suite(self) -> SensorSuite:
        return self._sensor_suite

    @property
    def action_space(self) -> spaces.Space:
        return self._action_space

    def reconfigure(self, habitat_config: Any, ep_info: Any = None, should_close_on_new_scene: bool = True) -> None:
        """Loads ``habitat_config.scene`` (when it changed) and keeps the agent's start state
        (without one, ``reset`` draws a navigable point of this scene); ``ep_info``'s
        ``info["start_heading"]`` (our datasets write it) gives the exact heading."""
        self.habitat_config = habitat_config
        if habitat_config.scene != self._scene:
            self._native.load(str(habitat_config.scene))
            self._scene = habitat_config.scene
            self._targets = None
            self._pathfinder.scene_changed()
        agent = get_agent_config(habitat_config)
        if agent.is_set_start_state:
            self._start = (list(agent.start_position), list(agent.start_rotation))
        else:
            self._start = None
        self._heading = None
        info = getattr(ep_info, "info", None) or {}
        if self._start is not None and "start_heading" in info:
            heading = float(info["start_heading"])
            # Only the heading the quaternion stands for (either sign of it).
            x, y, z, w = _coeffs(self._start[1])
            yaw = heading - math.pi / 2
            q = (0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2))
            if min(max(abs(a - b) for a, b in zip(q, (x, y, z, w))), max(abs(a + b) for a, b in zip(q, (x, y, z, w)))) < 1e-6:
                self._heading = heading

    def reset(self) -> Any:
        if self._start is None:
            self._start = (self.sample_navigable_point(), [0.0, 0.0, 0.0, 1.0])
        position, rotation = self._start
        self._native.set_pose([float(v) for v in position], _coeffs(rotation), self._heading)
        self._cached = None
        self.agents[0].level()
        self._pitch_seen = 0.0
        self._collided = False
        return self._observations()

    def step(self, action: Any, *args: Any, **kwargs: Any) -> Any:
        """``None`` (after stop and the look actions): apply the sensor nodes' tilt; an
        action index or name: move."""
        if action is None:
            pitch = self.agents[0].pitch()
            turned = pitch - self._pitch_seen
            self._pitch_seen = pitch
            self._collided = False
            if abs(turned) > 1e-9:
                self._native.tilt(math.degrees(turned))
                self._cached = None
        else:
            if isinstance(action, str):
                names = ("stop", "move_forward", "turn_left", "turn_right", "look_up", "look_down")
                action = names.index(action)
            self._collided = self._native.step(int(action))
            self._cached = None
        return self._observations()

    def step_physics(self, dt: float) -> None:
        """No physics: nothing moves but the agent."""

    def seed(self, seed: int) -> None:
        self._native.seed(int(seed) & 0xFFFFFFFFFFFFFFFF)

    def close(self, destroy: bool = True) -> None:
        """Nothing to release: houses are cached and freed with the simulator."""

    def render(self, mode: str = "rgb") -> Optional[np.ndarray]:
        return self._frame()[0]

    # --- state ------------------------------------------------------------------------

    def get_agent_state(self, agent_id: int = 0) -> AgentState:
        position, rotation = self._native.pose()
        return AgentState(position=np.array(position, dtype=np.float64), rotation=_quaternion(rotation))

    def get_agent(self, agent_id: int = 0) -> Any:
        return self.agents[agent_id]

    def set_agent_state(
        self, position: Sequence[float], rotation: Any, agent_id: int = 0, reset_sensors: bool = True
    ) -> bool:
        self._native.set_pose([float(v) for v in position], _coeffs(rotation), None)
        if reset_sensors:
            self.agents[0].level()
            self._pitch_seen = 0.0
        self._cached = None
        return True

    def get_observations_at(
        self, position: Optional[Sequence[float]] = None, rotation: Any = None, keep_agent_at_new_pose: bool = False
    ) -> Optional[Any]:
        if position is None and rotation is None:
            return self._observations()
        here = self._native.pose()
        saved = self._native.world_state()
        self._native.set_pose(
            [float(v) for v in (position if position is not None else here[0])],
            _coeffs(rotation if rotation is not None else here[1]),
            None,
        )
        self._cached = None
        obs = self._observations()
        if not keep_agent_at_new_pose:
            self._native.set_world_state(*saved)
            self._cached = None
        return obs

    @property
    def previous_step_collided(self) -> bool:
        return self._collided

    # --- geometry ---------------------------------------------------------------------

    def geodesic_distance(self, position_a: Sequence[float], position_b: Any, episode: Any = None) -> float:
        """Metres from ``position_a`` to ``position_b`` (a point) or to the nearest of
        several points, on the built-in simulator's navigation grid. The distance field of
        the latest targets is kept: habitat-lab's ``distance_to_goal`` passes the same list
        of view points every step (recognised by identity, length and end points), so only
        a new list costs a field."""
        if not self._same_targets(position_b):
            b = np.asarray(position_b, dtype=np.float64)
            targets = b.reshape(-1, 3) if b.ndim > 1 else b.reshape(1, 3)
            self._native.set_targets(targets.tolist())
            self._targets = (position_b, len(position_b), self._ends(position_b))
        return float(self._native.geodesic_distance([float(v) for v in position_a]))

    @staticmethod
    def _ends(points: Any) -> tuple:
        if len(points) == 0 or not isinstance(points[0], (Sequence, np.ndarray)):
            return (tuple(np.ravel(points)),)
        return (tuple(np.ravel(points[0])), tuple(np.ravel(points[-1])))

    def _same_targets(self, points: Any) -> bool:
        t = self._targets
        return t is not None and t[0] is points and t[1] == len(points) and t[2] == self._ends(points)

    def sample_navigable_point(self) -> List[float]:
        return list(self._native.sample_navigable_point())

    def is_navigable(self, point: Sequence[float]) -> bool:
        return bool(self._native.is_navigable([float(v) for v in point]))

    @property
    def pathfinder(self) -> "_PathFinder":
        """habitat-sim's ``sim.pathfinder``: one object for the simulator's life, answering
        for the house loaded now (as habitat-sim's reloads its navmesh with the scene)."""
        return self._pathfinder

    def make_greedy_follower(
        self,
        agent_id: int = 0,
        goal_radius: Optional[float] = None,
        *,
        stop_key: Any = None,
        forward_key: Any = None,
        left_key: Any = None,
        right_key: Any = None,
        fix_thrashing: bool = True,
        thrashing_threshold: int = 16,
    ) -> "_GreedyFollower":
        """habitat-sim's ``make_greedy_follower``, as habitat-lab's
        ``ShortestPathFollower`` calls it: a follower whose ``next_action_along(goal)``
        gives the key of the next action towards ``goal``."""
        radius = 0.1 if goal_radius is None else float(goal_radius)
        keys = {0: stop_key, 1: forward_key, 2: left_key, 3: right_key}
        return _GreedyFollower(self, radius, keys)

    def semantic_annotations(self) -> _SemanticScene:
        return _SemanticScene([_Object(i, c, ctr, size) for i, c, ctr, size in self._native.objects()])

    @property
    def up_vector(self) -> np.ndarray:
        return np.array([0.0, 1.0, 0.0])

    @property
    def forward_vector(self) -> np.ndarray:
        return np.array([0.0, 0.0, -1.0])

    # --- frames -----------------------------------------------------------------------

    def _frame(self) -> tuple:
        if self._cached is None:
            self._cached = self._native.take_frame()
        return self._cached

    def _observations(self) -> Any:
        """The sensors' readings of the latest frame (rendered by whatever moved the agent
        or its camera last; a stop renders nothing and reads the same frame)."""
        return self._sensor_suite.get_observations()


class _PathFinder:
    """The subset of habitat-sim's ``habitat_sim.nav.PathFinder`` that habitat-lab and its
    users call, over the built-in simulator's grid (``NativePathFinder``)."""

    is_loaded = True

    def __init__(self, sim: "TopvnavSim") -> None:
        self._sim = sim
        self._house: Any = None
        self._seed: Optional[int] = None

    def scene_changed(self) -> None:
        """The simulator loaded another house: answer for that one from now on."""
        self._house = None

    @property
    def _native(self) -> Any:
        if self._house is None:
            self._house = self._sim._native.pathfinder()
            if self._seed is not None:
                self._house.seed(self._seed)
        return self._house

    def is_navigable(self, pt: Sequence[float], max_y_delta: float = 0.5) -> bool:
        return bool(self._native.is_navigable([float(v) for v in pt]))

    def snap_point(self, point: Sequence[float], island_index: int = -1) -> np.ndarray:
        snapped = self._native.snap_point([float(v) for v in point])
        return np.array(snapped if snapped is not None else [math.nan] * 3, dtype=np.float32)

    def get_random_navigable_point(self, max_tries: int = 10, island_index: int = -1) -> np.ndarray:
        return np.array(self._native.random_navigable_point(), dtype=np.float32)

    def seed(self, new_seed: int) -> None:
        self._seed = int(new_seed)
        self._native.seed(self._seed)

    def find_path(self, path: Any) -> bool:
        """Fills ``path.points`` and ``path.geodesic_distance`` of a ``ShortestPath``
        (``requested_end``) or ``MultiGoalShortestPath`` (``requested_ends``); whether a
        path was found."""
        ends = getattr(path, "requested_ends", None)
        if ends is None:
            ends = [path.requested_end]
        points, distance = self._native.find_path(
            [float(v) for v in path.requested_start], [[float(v) for v in e] for e in ends]
        )
        path.points = [np.array(p, dtype=np.float32) for p in points]
        path.geodesic_distance = float(distance)
        return math.isfinite(distance)

    def island_radius(self, pt: Sequence[float]) -> float:
        return float(self._native.island_radius([float(v) for v in pt]))

    @property
    def navigable_area(self) -> float:
        return float(self._native.navigable_area())

    def get_bounds(self) -> tuple:
        lo, hi = self._native.bounds()
        return np.array(lo, dtype=np.float32), np.array(hi, dtype=np.float32)


class _GreedyFollower:
    """habitat-sim's ``GreedyGeodesicFollower`` over the built-in simulator: the next
    action towards a goal point, chosen on the true dynamics (``NativeSim.greedy_action``,
    the oracle's own step)."""

    def __init__(self, sim: "TopvnavSim", goal_radius: float, keys: Dict[int, Any]) -> None:
        self._sim = sim
        self._radius = goal_radius
        self._keys = keys

    def next_action_along(self, goal_pos: Sequence[float]) -> Any:
        action = self._sim._native.greedy_action([float(v) for v in goal_pos], self._radius)
        if action is None:
            import habitat_sim

            raise habitat_sim.errors.GreedyFollowerError("no action gets closer to the goal")
        return self._keys[int(action)]


_ = habitat  # habitat-lab is imported for its registry before the class registers
