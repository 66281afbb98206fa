"""What a habitat-lab configuration says about the agent, in topvnav's terms: the body and
its actions (``[sim.body]``), the depth camera (``[sim.sensors]``) and the success rule
(``[sim.success]``). The runner hands these to the agent, so that it plans with the body
habitat-lab moves and reads the frames habitat-lab renders; the simulator backend builds its
body from the same function.

Read here (habitat-lab 0.3 names): ``habitat.simulator.turn_angle``,
``forward_step_size``, ``habitat_sim_v0.allow_sliding``, ``agents.main_agent.radius`` and
``height``, the depth sensor's ``width``, ``height``, ``hfov``, ``position``, ``min_depth``,
``max_depth``; ``habitat.task.actions.look_up.tilt_angle`` (and ``look_down``'s, which must
agree); ``habitat.environment.max_episode_steps``;
``habitat.task.measurements.success.success_distance``.
"""

from __future__ import annotations

from typing import Any, Dict, Optional


def body_of(simulator: Any, tilt: Optional[Any] = None, max_steps: Optional[Any] = None) -> Dict[str, Any]:
    """``[sim.body]`` of habitat-lab's simulator config (``habitat.simulator``), with the
    look actions' ``tilt`` and the environment's step limit where given."""
    from habitat.config.default import get_agent_config

    agent = get_agent_config(simulator)
    body: Dict[str, Any] = {
        "radius": float(agent.radius),
        "height": float(agent.height),
        "forward_step": float(simulator.forward_step_size),
        "turn_deg": float(simulator.turn_angle),
        "allow_sliding": bool(simulator.habitat_sim_v0.allow_sliding),
    }
    if tilt is not None:
        body["tilt_deg"] = float(tilt)
    if max_steps is not None:
        body["max_steps"] = int(max_steps)
    return body


def tilt_of(config: Any) -> Optional[float]:
    """The look actions' tilt, degrees (None without look actions); refuses look_up and
    look_down that disagree, naming both."""
    actions = config.habitat.task.actions
    tilts = {name: float(actions[name].tilt_angle) for name in ("look_up", "look_down") if name in actions}
    if len(set(tilts.values())) > 1:
        raise ValueError(
            f"habitat.task.actions.look_up.tilt_angle = {tilts['look_up']} and look_down.tilt_angle = "
            f"{tilts['look_down']} differ; topvnav's body tilts by one angle both ways"
        )
    return next(iter(tilts.values()), None)


def agent_settings(config: Any) -> Dict[str, Any]:
    """The ``[sim]`` settings of topvnav's agent configuration that habitat-lab's
    configuration (the whole one, ``habitat.…``) stands for, and the depth sensor's
    encoding under ``"depth_encoding"`` (``"normalized"`` or ``"metres"``)."""
    from habitat.config.default import get_agent_config

    h = config.habitat
    depth = get_agent_config(h.simulator).sim_sensors.depth_sensor
    sensors = {
        "width": int(depth.width),
        "height": int(depth.height),
        "hfov_deg": float(depth.hfov),
        "camera_height": float(depth.position[1]),
        "min_depth": float(depth.min_depth),
        "max_depth": float(depth.max_depth),
    }
    # habitat-lab's ObjectNav rule: a stop within success_distance (geodesic) of a view
    # point, no visibility check, the step limit's forced stop never a success.
    success = {
        "view_distance": 1.0,
        "tolerance": float(h.task.measurements.success.success_distance),
        "require_visible": False,
        "min_visible_pixels": 1,
        "forced_stop_counts": False,
    }
    body = body_of(h.simulator, tilt_of(config), h.environment.max_episode_steps)
    return {
        "sim": {"sensors": sensors, "body": body, "success": success},
        "depth_encoding": "normalized" if depth.normalize_depth else "metres",
    }
