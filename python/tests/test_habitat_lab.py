"""habitat-lab itself over topvnav's simulator: its dataset loader, ``habitat.Env``, ObjectNav
task, sensors and measures, with ``TopvnavSim-v0`` underneath and habitat-sim absent (the
import stand-ins of ``topvnav.habitat_backend.standins``).

Needs habitat-lab from PyPI (crates/topvnav-cli/tests/python.rs installs it) and
TOPVNAV_BIN (the CLI: it writes the dataset and runs ``topvnav eval`` to compare with).
"""

import gzip
import json
import math
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from topvnav.habitat_backend import standins

standins.install(quiet=True)
habitat = pytest.importorskip("habitat")

import habitat.utils.geometry_utils  # noqa: E402
import topvnav  # noqa: E402
import topvnav.habitat  # noqa: E402
import topvnav.habitat_backend  # noqa: E402
import topvnav.sim  # noqa: E402

topvnav.habitat_backend.register()

BIN = os.environ.get("TOPVNAV_BIN")
pytestmark = pytest.mark.skipif(not BIN, reason="TOPVNAV_BIN is not set")

CONFIG = "benchmark/nav/objectnav/objectnav_hm3d.yaml"
EPISODES = 10

#: habitat-lab's ObjectNav success rule in topvnav's terms (stop within 0.1 m, geodesic, of
#: a view point; no visibility check), for the `topvnav eval` runs compared with it.
HABITAT_RULE = """[sim.success]
view_distance = 1.0
tolerance = 0.1
require_visible = false
min_visible_pixels = 1
"""


def overrides(data: dict, *extra: str) -> list:
    return [
        "habitat.simulator.type=TopvnavSim-v0",
        f"habitat.dataset.split={data['split']}",
        f"habitat.dataset.data_path={data['path']}",
        *extra,
    ]


def records(out) -> dict:
    return {r["episode_id"]: r for r in map(json.loads, (out / "episodes.jsonl").read_text().splitlines())}


def cli_eval(split: str, out, *extra: str) -> dict:
    subprocess.run([BIN, "eval", "--split", split, "--out", str(out), "--quiet", "--fresh", *extra], check=True,
                   capture_output=True)
    return records(out)


def cli_actions(out, episode_id: str) -> list:
    t = json.loads((out / "maps" / episode_id.replace("/", "_") / "trajectory.json").read_text())
    return t["actions"]


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """The first ten val-mini episodes as a split file and as a habitat-lab dataset."""
    root = tmp_path_factory.mktemp("habitat")
    full = root / "val-mini.json"
    subprocess.run([BIN, "episodes", "--split", "val-mini", "--out", str(full)], check=True, capture_output=True)
    split = json.loads(full.read_text())
    split["name"] = "ten"
    split["episodes"] = split["episodes"][:EPISODES]
    path = root / "ten.json"
    path.write_text(json.dumps(split))
    written = subprocess.run([BIN, "episodes", "--split", str(path), "--habitat-dataset", str(root / "dataset")],
                             check=True, capture_output=True, text=True)
    assert f"{EPISODES} episodes" in written.stdout, written.stdout
    rule = root / "habitat-rule.toml"
    rule.write_text(HABITAT_RULE)
    return {
        "root": root,
        "split_file": str(path),
        "split": "ten",
        "episodes": split["episodes"],
        "path": str(root / "dataset" / "ten" / "ten.json.gz"),
        "rule": str(rule),
    }


@pytest.fixture(scope="module")
def runs(data):
    """habitat-lab's run (the runner: habitat.Env + TopvnavSim-v0 + our agent, habitat-lab's
    HM3D config as it ships, normalised depth included) and `topvnav eval` under habitat-lab's
    success rule and under the paper's."""
    root = data["root"]
    out = root / "habitat-run"
    cmd = [sys.executable, "-m", "topvnav.habitat", "--config", CONFIG, "--out", str(out)]
    for o in overrides(data):
        cmd += ["--override", o]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return {
        "habitat": records(out),
        "habitat_lines": (out / "episodes.jsonl").read_text().splitlines(),
        "habitat_actions": {eid: cli_actions(out, eid) for eid in records(out)},
        "habitat_out": out,
        "eval": cli_eval(data["split_file"], root / "eval-habitat-rule", "--config", data["rule"]),
        "eval_out": root / "eval-habitat-rule",
        "paper": cli_eval(data["split_file"], root / "eval-paper-rule"),
        "paper_out": root / "eval-paper-rule",
    }


def test_the_dataset_round_trips_through_habitat_labs_loader(data):
    config = habitat.get_config(CONFIG, overrides(data))
    dataset = habitat.make_dataset(config.habitat.dataset.type, config=config.habitat.dataset)
    assert len(dataset.episodes) == EPISODES
    ours = {e["id"]: e for e in data["episodes"]}
    assert dataset.category_to_task_category_id == {n: i for i, n in enumerate(topvnav.dataset_categories("hm3d"))}
    sim = topvnav._native.NativeSim("", "test")
    for ep in dataset.episodes:
        e = ours[ep.info["episode_id"]]
        x, y = e["start"]["position"]
        heading = e["start"]["heading"]
        # Start position in Habitat's frame, exactly; rotation the yaw heading − 90° about +y.
        assert ep.start_position == [x, 0.0, -y]
        yaw = heading - math.pi / 2
        q = [0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2)]
        assert max(abs(a - b) for a, b in zip(ep.start_rotation, q)) < 1e-12 or \
            max(abs(a + b) for a, b in zip(ep.start_rotation, q)) < 1e-12
        assert ep.info["start_heading"] == heading
        assert ep.object_category == e["goal"]
        assert ep.scene_id.endswith(f"topvnav/seed-{e['scene']['seed']}")
        # One goal per instance of the category, each with view points on navigable floor,
        # and the geodesic distance to them from the start is the split's (rounded to mm).
        sim.load(ep.scene_id)
        instances = [o for o in sim.objects() if o[1] == e["goal"]]
        assert sorted(int(g.object_id) for g in ep.goals) == sorted(o[0] for o in instances)
        views = [v.agent_state.position for g in ep.goals for v in g.view_points]
        assert views and all(sim.is_navigable(v) for v in views)
        assert all(g.object_category == e["goal"] for g in ep.goals)
        sim.set_targets(views)
        d = sim.geodesic_distance(ep.start_position)
        assert abs(d - e["geodesic_distance"]) <= 0.0005 + 1e-9, (ep.info["episode_id"], d, e["geodesic_distance"])
    # The view points survive the loader bit for bit: compare with the file itself.
    content = os.path.join(os.path.dirname(data["path"]), "content")
    raw = {}
    for name in os.listdir(content):
        with gzip.open(os.path.join(content, name), "rt") as f:
            raw.update(json.load(f)["goals_by_category"])
    for ep in dataset.episodes:
        stored = raw[ep.goals_key]
        assert [[v["agent_state"]["position"] for v in g["view_points"]] for g in stored] == \
            [[list(v.agent_state.position) for v in g.view_points] for g in ep.goals]


def without_seconds(line: str) -> dict:
    return {k: v for k, v in json.loads(line).items() if not k.startswith("seconds")}


def test_habitat_lab_gives_the_records_and_configuration_of_topvnav_eval(runs):
    """One evaluation loop: the same ten episodes through habitat-lab over TopvnavSim-v0
    (the runner reads the body, the camera and the success rule off habitat-lab's
    configuration) and through `topvnav eval` under habitat-lab's rule give the same
    config.toml and the same records, field for field (the times aside), in the same order."""
    h, c = runs["habitat"], runs["eval"]
    assert sorted(h) == sorted(c) and len(h) == EPISODES
    assert (runs["habitat_out"] / "config.toml").read_text() == (runs["eval_out"] / "config.toml").read_text()
    ours = (runs["eval_out"] / "episodes.jsonl").read_text().splitlines()
    theirs = runs["habitat_lines"]
    assert sorted(map(json.dumps, map(without_seconds, theirs))) == sorted(map(json.dumps, map(without_seconds, ours)))
    for eid in h:
        assert runs["habitat_actions"][eid] == cli_actions(runs["eval_out"], eid), eid
    # The fields the runner once left empty are the agent's and the simulator's now.
    assert all(r["claimed_goal"] is not None for r in h.values())
    assert any(r["goal_seen_step"] is not None for r in h.values())
    assert all(r["scene"].startswith("seed:") for r in h.values())
    # The episodes measure something: some succeed, some do not, all walk.
    assert 0 < sum(r["success"] for r in h.values()) < EPISODES
    assert all(r["path_length"] > 0 for r in h.values())
    summary = json.loads((runs["habitat_out"] / "summary.json").read_text())
    assert summary["episodes"] == EPISODES


def test_a_resumed_habitat_run_takes_the_lock_and_refuses_another_configuration(data, runs, tmp_path):
    out = runs["habitat_out"]
    cmd = [sys.executable, "-m", "topvnav.habitat", "--config", CONFIG, "--out", str(out), "--quiet"]
    for o in overrides(data):
        cmd += ["--override", o]
    # Everything is done: a rerun runs nothing and leaves the records as they were.
    before = (out / "episodes.jsonl").read_bytes()
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "resuming: 10 of 10 episodes" in done.stderr, done.stderr
    assert (out / "episodes.jsonl").read_bytes() == before
    # Another configuration is refused, naming the setting.
    done = subprocess.run(cmd + ["--preset", "no-grid"], capture_output=True, text=True)
    assert done.returncode != 0 and "topvnav.avpg.grid" in done.stderr, done.stderr
    # A folder in use by a live process is refused.
    (out / ".lock").write_text(f"{os.getpid()}\n")
    try:
        done = subprocess.run(cmd, capture_output=True, text=True)
        assert done.returncode != 0 and f"in use by process {os.getpid()}" in done.stderr, done.stderr
    finally:
        (out / ".lock").unlink()


def test_the_papers_success_rule_differs_from_habitat_labs_only_in_its_definition(runs):
    """The paper's rule (topvnav's default) asks for the goal within 1.0 m in a straight line
    with a clear sight line *and* visible in the last frame; habitat-lab's ObjectNav asks
    for a stop within 0.1 m (geodesic) of a view point (a navigable cell within 1.0 m of the
    goal that views it). The agent never knows the rule: its actions are the same. Every
    paper success is a habitat-lab success (the view points cover the straight-line 1 m
    ring to within half a 5 cm cell, inside habitat-lab's 0.1 m), and the paper's distance
    to goal is 0 wherever the agent stands in view of the goal, so it never exceeds
    habitat-lab's."""
    h, p = runs["habitat"], runs["paper"]
    for eid, r in h.items():
        ours = p[eid]
        assert cli_actions(runs["paper_out"], eid) == runs["habitat_actions"][eid], eid
        assert ours["steps"] == r["steps"] and abs(ours["path_length"] - r["path_length"]) <= 1e-9
        assert abs(ours["geodesic_distance"] - r["geodesic_distance"]) <= 1e-4
        if ours["success"]:
            assert r["success"], eid
        assert ours["distance_to_goal"] <= r["distance_to_goal"] + 1e-9, eid
        if not ours["success"] and r["success"]:
            # habitat-lab's success the paper refuses: stopped close enough, goal not seen
            # (or seen from beyond the straight-line metre).
            assert r["distance_to_goal"] < 0.1
    # On these ten episodes the two rules disagree somewhere or agree everywhere; both are
    # reported, never mixed: the records say which rule made them (config.toml).
    assert "tolerance = 0.0" in (runs["paper_out"] / "config.toml").read_text()


def test_a_habitat_config_with_another_resolution_and_hfov_reaches_renderer_and_agent(data, tmp_path):
    sensors = "habitat.simulator.agents.main_agent.sim_sensors"
    extra = [f"{sensors}.{s}_sensor.{k}={v}" for s in ("rgb", "depth") for k, v in
             (("width", 320), ("height", 240), ("hfov", 90))]
    config = habitat.get_config(CONFIG, overrides(data, *extra, "habitat.environment.iterator_options.shuffle=False"))
    dataset = habitat.make_dataset(config.habitat.dataset.type, config=config.habitat.dataset)
    env = habitat.Env(config=config, dataset=dataset)
    try:
        obs = env.reset()
        assert obs["rgb"].shape == (240, 320, 3) and obs["depth"].shape == (240, 320, 1)
        # The same picture the built-in simulator renders with those sensors at that start.
        eid = env.current_episode.info["episode_id"]
        cfg = {"sim": {"sensors": {"width": 320, "height": 240, "hfov_deg": 90.0}}}
        ref = topvnav.sim.Env(data["split_file"], episode_ids=[eid], config=cfg, depth="normalized")
        robs = ref.reset()
        assert np.array_equal(obs["depth"], robs["depth"])
        assert np.array_equal(obs["rgb"], robs["rgb"])
    finally:
        env.close()
    # The runner hands the same sensors to the agent.
    out = tmp_path / "small"
    cmd = [sys.executable, "-m", "topvnav.habitat", "--config", CONFIG, "--out", str(out), "--limit", "1"]
    for o in overrides(data, *extra):
        cmd += ["--override", o]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    agent_config = (out / "config.toml").read_text()
    assert "width = 320" in agent_config and "height = 240" in agent_config and "hfov_deg = 90.0" in agent_config


def test_the_agent_plans_with_the_body_habitat_lab_moves(data, tmp_path):
    """The runner reads the turn, the forward step, the tilt, the radius and the step limit
    off habitat-lab's config into the agent's [sim.body]; a --topvnav-config that says
    otherwise is refused, naming both values."""
    extra = [
        "habitat.simulator.turn_angle=15",
        "habitat.simulator.forward_step_size=0.2",
        "habitat.task.actions.look_up.tilt_angle=20",
        "habitat.task.actions.look_down.tilt_angle=20",
        "habitat.simulator.agents.main_agent.radius=0.2",
        "habitat.environment.max_episode_steps=40",
    ]
    out = tmp_path / "body"
    cmd = [sys.executable, "-m", "topvnav.habitat", "--config", CONFIG, "--out", str(out), "--limit", "1", "--quiet"]
    for o in overrides(data, *extra):
        cmd += ["--override", o]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    body = tomllib.loads((out / "config.toml").read_text())["sim"]["body"]
    assert (body["turn_deg"], body["forward_step"], body["tilt_deg"], body["radius"], body["max_steps"]) == \
        (15.0, 0.2, 20.0, 0.2, 40), body
    assert records(out)[next(iter(records(out)))]["steps"] <= 40
    # A topvnav configuration that turns otherwise cannot run against this habitat-lab.
    mine = tmp_path / "mine.toml"
    mine.write_text("[sim.body]\nturn_deg = 30.0\n")
    done = subprocess.run(cmd + ["--fresh", "--topvnav-config", str(mine)], capture_output=True, text=True)
    assert done.returncode != 0
    assert "sim.body.turn_deg = 30.0 but habitat-lab's configuration says 15.0" in done.stderr, done.stderr


class GreedyFollower(habitat.Agent):
    """Not our agent: it walks downhill on the backend's ``geodesic_distance`` to the
    episode's view points (ahead when a step there gets closer, else it turns towards the
    30° heading whose step gets closest) and stops within 0.1 m. It reads the simulator,
    as habitat-lab's own ShortestPathFollower does (which needs habitat-sim's pathfinder,
    so cannot run here)."""

    def __init__(self, env):
        self.env = env

    def reset(self):
        self._views = None
        self._blocked = False

    def _after_step(self, sim, state, views, turns):
        yaw = math.radians(30.0 * turns)
        turn = habitat.utils.geometry_utils.quaternion_from_coeff([0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2)])
        heading = habitat.utils.geometry_utils.quaternion_rotate_vector(state.rotation * turn, np.array([0.0, 0.0, -1.0]))
        ahead = np.asarray(state.position) + 0.25 * heading
        return sim.geodesic_distance(ahead, views) if sim.is_navigable(ahead) else math.inf

    def act(self, observations):
        sim, ep = self.env.sim, self.env.current_episode
        if self._views is None:
            self._views = [v.agent_state.position for g in ep.goals for v in g.view_points]
        views = self._views
        state = sim.get_agent_state()
        here = sim.geodesic_distance(state.position, views)
        if here < 0.1:
            return {"action": "stop"}
        after = [self._after_step(sim, state, views, k) for k in range(12)]
        if sim.previous_step_collided:
            after[0] = math.inf  # the body does not fit where the grid said it would
        if after[0] < here - 0.01:
            return {"action": "move_forward"}
        best = min(range(1, 12), key=lambda k: after[k])
        return {"action": "turn_left" if best <= 6 else "turn_right"}


def test_habitat_labs_benchmark_evaluates_an_agent_that_is_not_ours(data, tmp_path):
    config = tmp_path / "objectnav_topvnav.yaml"
    config.write_text(
        "# @package _global_\n"
        "defaults:\n"
        "  - /benchmark/nav/objectnav: objectnav_hm3d\n"
        "  - _self_\n"
        "habitat:\n"
        "  simulator:\n"
        "    type: TopvnavSim-v0\n"
        "  dataset:\n"
        f"    split: {data['split']}\n"
        f"    data_path: {data['path']}\n"
    )
    bench = habitat.Benchmark(str(config))
    metrics = bench.evaluate(GreedyFollower(bench._env), num_episodes=EPISODES)
    for key in ["distance_to_goal", "success", "spl", "soft_spl"]:
        assert key in metrics, metrics
    # Walking the geodesic gradient reaches every goal (10 of 10 when measured), on paths
    # about 1.5 times the shortest (30° turns cost steps, not metres; SPL 0.67 measured).
    assert metrics["success"] >= 0.9, metrics
    assert metrics["spl"] >= 0.5, metrics
    assert metrics["distance_to_goal"] < 0.2, metrics


def test_habitat_labs_shortest_path_follower_walks_on_topvnavs_path_finding(data):
    """habitat-lab's own ShortestPathFollower (built on sim.make_greedy_follower) reaches
    the nearest view point of 9 episodes of 10 or more; find_path's points are as long as
    the simulator's geodesic (within 2%); the body stands on navigable floor after every
    step, collisions included."""
    from habitat.tasks.nav.shortest_path_follower import ShortestPathFollower
    import habitat_sim

    config = habitat.get_config(CONFIG, overrides(data, "habitat.environment.iterator_options.shuffle=False"))
    dataset = habitat.make_dataset(config.habitat.dataset.type, config=config.habitat.dataset)
    env = habitat.Env(config=config, dataset=dataset)
    reached, off_floor, lengths = 0, 0, []
    try:
        for _ in range(EPISODES):
            env.reset()
            sim, ep = env.sim, env.current_episode
            views = [v.agent_state.position for g in ep.goals for v in g.view_points]
            path = habitat_sim.MultiGoalShortestPath()
            path.requested_start = sim.get_agent_state().position
            path.requested_ends = views
            assert sim.pathfinder.find_path(path)
            walked = sum(float(np.linalg.norm(np.asarray(a) - np.asarray(b))) for a, b in zip(path.points, path.points[1:]))
            geodesic = sim.geodesic_distance(path.requested_start, views)
            lengths.append((walked, geodesic, path.geodesic_distance))
            follower = ShortestPathFollower(sim, goal_radius=0.1, return_one_hot=False)
            goal = path.points[-1]
            while not env.episode_over:
                action = follower.get_next_action(goal)
                env.step(action)
                off_floor += not sim.pathfinder.is_navigable(sim.get_agent_state().position)
            reached += env.get_metrics()["success"] > 0.5
    finally:
        env.close()
    print(f"the follower reached {reached} of {EPISODES}; path lengths against geodesics: {lengths}")
    assert reached >= 9, f"{reached} of {EPISODES} reached"
    assert off_floor == 0, f"{off_floor} steps left the body off navigable floor"
    for walked, geodesic, reported in lengths:
        assert abs(reported - geodesic) < 1e-6
        assert abs(walked - geodesic) <= 0.02 * geodesic + 0.05, (walked, geodesic)


def test_the_path_finder_answers_as_habitat_sims_does(data):
    config = habitat.get_config(CONFIG, overrides(data, "habitat.environment.iterator_options.shuffle=False"))
    dataset = habitat.make_dataset(config.habitat.dataset.type, config=config.habitat.dataset)
    env = habitat.Env(config=config, dataset=dataset)
    try:
        env.reset()
        pf = env.sim.pathfinder
        lo, hi = pf.get_bounds()
        assert all(lo[k] <= hi[k] for k in range(3)) and lo[1] == hi[1] == 0.0
        assert pf.navigable_area > 10.0
        pf.seed(5)
        draws = [pf.get_random_navigable_point() for _ in range(5)]
        pf.seed(5)
        assert all(np.array_equal(a, pf.get_random_navigable_point()) for a in draws)
        assert all(pf.is_navigable(p) for p in draws)
        # A point on the floor snaps to itself; one inside a wall to navigable floor nearby;
        # one far outside the house to nothing (NaN, as habitat-sim answers).
        here = env.sim.get_agent_state().position
        assert np.allclose(pf.snap_point(here), here, atol=1e-6)
        outside = np.asarray(hi) + np.array([50.0, 0.0, 50.0])
        assert np.isnan(pf.snap_point(outside)).all() and not pf.is_navigable(outside)
        assert pf.island_radius(here) > 1.0 and pf.island_radius(outside) == 0.0
        # Our own agent's body is on navigable floor after every step, collisions included.
        agent = topvnav.Agent(categories="hm3d", depth="normalized")
        checked = collided = 0
        for _ in range(3):
            obs = env.reset()
            semantic = {int(o.semantic_id): o.category.name() for o in env.sim.semantic_annotations().objects}
            agent.reset(semantic_categories=semantic)
            while not env.episode_over:
                obs = env.step(agent.act(obs))
                checked += 1
                collided += env.sim.previous_step_collided
                assert pf.is_navigable(env.sim.get_agent_state().position), checked
        assert checked > 100 and collided > 0, (checked, collided)
    finally:
        env.close()


def test_habitat_labs_own_cost_is_measured_on_the_same_steps_with_nothing_simulated(data, runs, tmp_path):
    """bench/habitat/alone.py (habitat-lab's share of the backend's speed figure): the
    runner with a simulator that does nothing and the agent's recorded actions replayed
    must run the same episodes for the same number of steps, the agent never moving."""
    script = os.path.join(os.path.dirname(__file__), "..", "..", "bench", "habitat", "alone.py")
    out = tmp_path / "alone"
    cmd = [sys.executable, script, "--replay", str(runs["habitat_out"]), "--",
           "--config", CONFIG, "--out", str(out)]
    for o in overrides(data):
        cmd += ["--override", o]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "habitat-lab alone:" in done.stdout and f"{sum(r['steps'] for r in runs['habitat'].values())} steps" \
        in done.stdout, done.stdout
    null = records(out)
    assert {k: r["steps"] for k, r in null.items()} == {k: r["steps"] for k, r in runs["habitat"].items()}
    # Nothing moved and every distance is the null simulator's 1 m: no simulator work was done.
    assert all(r["path_length"] == 0.0 and r["distance_to_goal"] == 1.0 for r in null.values()), null


def test_the_standins_never_shadow_a_real_habitat_sim(tmp_path):
    fake = tmp_path / "site" / "habitat_sim"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("REAL = True\n")
    code = (
        "from topvnav.habitat_backend import standins\n"
        "print(standins.install())\n"
        "import habitat_sim\n"
        "print(getattr(habitat_sim, 'REAL', False))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "site"))
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["False", "True"]
    assert "habitat-sim is installed" in done.stderr
    # Without one, they go in, and only before habitat-lab is imported.
    code = (
        "from topvnav.habitat_backend import standins\n"
        "import sys\n"
        "sys.modules['habitat'] = object()\n"
        "try:\n"
        "    standins.install(quiet=True)\n"
        "except RuntimeError as e:\n"
        "    print('refused:', e)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert "refused: install the habitat-sim stand-ins before habitat-lab is imported" in done.stdout, done


def test_a_scene_the_backend_cannot_play_is_named_in_the_error():
    sim = topvnav._native.NativeSim("", "test")
    with pytest.raises(ValueError, match="TEEsavR23oF.basis.glb.*neither"):
        sim.load("data/scene_datasets/hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb")
    with pytest.raises(RuntimeError, match="no scene loaded"):
        sim.geodesic_distance([0.0, 0.0, 0.0])


def test_without_a_start_state_the_agent_starts_on_this_scenes_floor(data):
    """habitat-lab's simulator config without ``is_set_start_state``: the backend draws a
    navigable point of the scene it has just loaded, never the previous scene's start, and
    its seeded draws repeat."""
    config = habitat.get_config(CONFIG, overrides(data, "habitat.environment.iterator_options.shuffle=False"))
    dataset = habitat.make_dataset(config.habitat.dataset.type, config=config.habitat.dataset)
    env = habitat.Env(config=config, dataset=dataset)
    try:
        env.reset()
        sim = env.sim
        previous = list(sim.get_agent_state().position)
        scenes = sorted({e.scene_id for e in dataset.episodes} - {env.current_episode.scene_id})
        assert scenes, "the ten episodes share one scene"
        for scene in scenes:
            sim_config = config.habitat.simulator.copy()
            with habitat.config.read_write(sim_config):
                sim_config.scene = scene
                sim_config.agents.main_agent.is_set_start_state = False
            sim.reconfigure(sim_config)
            sim.seed(3)
            obs = sim.reset()
            start = list(sim.get_agent_state().position)
            assert start != previous, scene
            assert sim.is_navigable(start), (scene, start)
            assert obs["depth"].shape[:2] == (480, 640)
            sim.seed(3)
            draws = [list(sim.sample_navigable_point()) for _ in range(4)]
            assert draws[0] == start
            sim.seed(3)
            assert [list(sim.sample_navigable_point()) for _ in range(4)] == draws
            assert all(sim.is_navigable(p) for p in draws)
            previous = start
    finally:
        env.close()


def run_in_process(data, out, *extra: str) -> tuple:
    """The runner called in this process (so that a test can change the simulator under
    it): its exit code and its summary or error text."""
    argv = ["--config", CONFIG, "--out", str(out), "--quiet"]
    for o in overrides(data, *extra):
        argv += ["--override", o]
    return topvnav.habitat.main(argv)


def test_a_scene_without_semantic_objects_stops_with_the_scene_dataset_override(data, tmp_path, monkeypatch, capsys):
    """habitat-sim with habitat-lab's default scene dataset loads no HM3D semantics: the
    runner stops at the first reset, naming the scene, the scene dataset config and the
    override that fixes it; nothing is recorded as if the agent had run blind."""
    from topvnav.habitat_backend.simulator import TopvnavSim, _SemanticScene

    monkeypatch.setattr(TopvnavSim, "semantic_annotations", lambda self: _SemanticScene([]))
    out = tmp_path / "blind"
    assert run_in_process(data, out) == 2
    err = capsys.readouterr().err
    config = habitat.get_config(CONFIG, overrides(data))
    first = habitat.make_dataset(config.habitat.dataset.type, config=config.habitat.dataset).episodes[0]
    assert f"scene {first.scene_id} has no semantic objects" in err and "'default'" in err, err
    assert "habitat.simulator.scene_dataset=data/scene_datasets/hm3d/hm3d_annotated_basis.scene_dataset_config.json" \
        in err, err
    assert not (out / "episodes.jsonl").exists() or not (out / "episodes.jsonl").read_text().strip()


def test_an_episodes_goal_instances_are_its_goal_whatever_their_annotation_says(data, runs, tmp_path, monkeypatch):
    """Every instance renamed to a label no alias knows: the goal instances are still found
    through the episode's goals[*].object_id (the agent still succeeds), and every other
    instance is counted in the record, none silently dropped."""
    from topvnav.habitat_backend.simulator import TopvnavSim, _Category

    real = TopvnavSim.semantic_annotations

    def unlabelled(self):
        scene = real(self)
        for o in scene.objects:
            o.category = _Category("some annotators' word")
        return scene

    monkeypatch.setattr(TopvnavSim, "semantic_annotations", unlabelled)
    out = tmp_path / "unlabelled"
    assert run_in_process(data, out) == 0
    got = records(out)
    config = habitat.get_config(CONFIG, overrides(data))
    dataset = habitat.make_dataset(config.habitat.dataset.type, config=config.habitat.dataset)
    for ep in dataset.episodes:
        sim = topvnav._native.NativeSim("", "test")
        sim.load(ep.scene_id)
        goal_ids = {int(g.object_id) for g in ep.goals}
        expected = len(sim.objects()) - len(goal_ids)
        assert got[ep.info["episode_id"]]["unmapped_instances"] == expected, ep.info["episode_id"]
    labelled = sum(r["success"] for r in runs["habitat"].values())
    blind = sum(r["success"] for r in got.values())
    print(f"successes: {blind} unlabelled against {labelled} labelled")
    # Without the goals' object ids no detector would see a goal, and no stop would succeed.
    assert blind >= max(3, labelled // 2), (blind, labelled)
    # Labelled instances are not counted (the ordinary run's records have no such field).
    assert all("unmapped_instances" not in r for r in runs["habitat"].values())


def test_each_benchmark_loads_with_habitat_labs_own_config_reader(data, tmp_path):
    """--benchmark hm3d-v1, hm3d-v2 and mp3d through habitat-lab's get_config: the camera,
    the actions, the success distance, the episodes' path and the scene dataset the paper's
    benchmarks need (the scenes themselves are not here)."""
    from topvnav.benchmarks import BENCHMARKS
    from topvnav.habitat_config import agent_settings

    expected = {
        "hm3d-v1": ("data/datasets/objectnav/hm3d/v1/val/val.json.gz",
                    "data/scene_datasets/hm3d/hm3d_annotated_basis.scene_dataset_config.json"),
        "hm3d-v2": ("data/datasets/objectnav/hm3d/v2/val/val.json.gz",
                    "data/scene_datasets/hm3d_v0.2/hm3d_annotated_basis.scene_dataset_config.json"),
        "mp3d": ("data/datasets/objectnav/mp3d/v1/val/val.json.gz", "default"),
    }
    assert sorted(BENCHMARKS) == sorted(expected)
    for name, (episodes, scene_dataset) in expected.items():
        args = BENCHMARKS[name].arguments()
        config = habitat.get_config(args[1], args[3::2] + ["habitat.simulator.type=TopvnavSim-v0"])
        h = config.habitat
        depth = h.simulator.agents.main_agent.sim_sensors.depth_sensor
        assert (depth.width, depth.height, depth.hfov, depth.min_depth, depth.max_depth) == (640, 480, 79, 0.5, 5.0)
        assert list(depth.position) == [0, 0.88, 0] and depth.normalize_depth
        assert list(h.task.actions) == ["stop", "move_forward", "turn_left", "turn_right", "look_up", "look_down"]
        assert h.task.measurements.success.success_distance == 0.1
        assert h.environment.max_episode_steps == 500
        assert h.dataset.type == "ObjectNav-v1" and h.dataset.split == "val"
        assert h.dataset.data_path.format(split=h.dataset.split) == episodes, name
        assert h.simulator.scene_dataset == scene_dataset, name
        assert sorted(h.task.lab_sensors) == ["compass_sensor", "gps_sensor", "objectgoal_sensor"]
        body = agent_settings(config)["sim"]["body"]
        assert (body["turn_deg"], body["forward_step"], body["radius"], body["max_steps"]) == (30.0, 0.25, 0.18, 500)
    listed = subprocess.run([sys.executable, "-m", "topvnav.habitat", "--list-benchmarks"], capture_output=True,
                            text=True)
    assert listed.returncode == 0, listed.stderr
    for name in expected:
        assert f"--benchmark {name}" in listed.stdout
    assert "--uids hm3d_val_v0.1" in listed.stdout and "--uids hm3d_val_v0.2" in listed.stdout
    assert "objectnav_mp3d_v1.zip" in listed.stdout
    # The user's overrides come after the benchmark's: hm3d-v2 on the built-in houses.
    out = tmp_path / "v2-here"
    cmd = [sys.executable, "-m", "topvnav.habitat", "--benchmark", "hm3d-v2", "--out", str(out), "--limit", "1",
           "--quiet"]
    for o in overrides(data):
        cmd += ["--override", o]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert len(records(out)) == 1
    both = subprocess.run(cmd + ["--config", CONFIG], capture_output=True, text=True)
    assert both.returncode != 0 and "not both" in both.stderr, both.stderr


def test_habitat_sims_holes_clipped_to_min_depth_paint_no_walls():
    """A frame as habitat-lab's depth sensor gives it: habitat-sim's holes (0) clipped up to
    min_depth 0.5 m and normalised to 0. The agent marks no obstacle for them; a wall 2 m
    ahead in the other half of the frame it does mark."""
    def frame(raw):
        d = np.clip(raw, 0.5, 5.0)
        d = (d - 0.5) / (5.0 - 0.5)
        return {"depth": d[:, :, None].astype(np.float32), "gps": np.zeros(2, np.float32),
                "compass": np.zeros(1, np.float32)}

    cells = {}
    for name, raw in {
        "holes": np.zeros((480, 640), np.float32),
        "holes and a wall": np.where(np.arange(640)[None, :] < 320, 0.0, 2.0).astype(np.float32) * np.ones((480, 1)),
        "a wall": np.full((480, 640), 2.0, np.float32),
    }.items():
        agent = topvnav.Agent(categories="hm3d", depth="normalized", config={"agent": {"manhattan_alignment": False}})
        agent.reset("chair")
        agent.act(frame(raw))
        cells[name] = agent.map_cells()
    print(cells)
    assert cells["holes"]["obstacle"] == 0, cells
    assert cells["holes and a wall"]["obstacle"] > 0
    assert cells["holes and a wall"]["obstacle"] < cells["a wall"]["obstacle"], cells
