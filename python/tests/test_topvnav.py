"""The Python package against the Rust CLI: same episodes, same actions, same numbers.

Run by `cargo test --workspace` (crates/topvnav-cli/tests/python.rs builds the package and
sets TOPVNAV_BIN to the `topvnav` binary); by hand: `pip install ./python pytest` and
`TOPVNAV_BIN=target/debug/topvnav pytest python/tests`.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import topvnav
import topvnav.habitat
import topvnav.sim

BIN = os.environ.get("TOPVNAV_BIN")
needs_bin = pytest.mark.skipif(not BIN, reason="TOPVNAV_BIN is not set")


def run_python_episode(episode_id, depth="metres", goal_from_obs=True):
    env = topvnav.sim.Env("val-mini", episode_ids=[episode_id], depth=depth)
    agent = topvnav.Agent(depth=depth)
    obs = env.reset()
    episode = env.current_episode["episode_id"]
    if goal_from_obs:
        agent.reset(semantic_categories=env.semantic_categories(), episode_id=episode)
    else:
        agent.reset(env.current_episode["object_category"], env.semantic_categories(), episode)
    actions = []
    while not env.episode_over:
        a = agent.act(obs)
        actions.append(topvnav.ACTIONS[a])
        obs = env.step(a)
    return actions, env.get_metrics(), agent


def cli_eval(tmp_path, *extra):
    out = tmp_path / "cli"
    subprocess.run(
        [BIN, "eval", "--split", "val-mini", "--out", str(out), "--quiet", "--fresh", *extra],
        check=True,
        capture_output=True,
    )
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    return out, {r["episode_id"]: r for r in records}


@needs_bin
def test_one_episode_gives_exactly_what_topvnav_eval_gives(tmp_path):
    out, records = cli_eval(tmp_path, "--limit", "2")
    for episode_id in ["val-mini/000-0", "val-mini/000-1"]:
        actions, metrics, _ = run_python_episode(episode_id)
        trajectory = json.loads((out / "maps" / episode_id.replace("/", "_") / "trajectory.json").read_text())
        assert actions == trajectory["actions"], episode_id
        r = records[episode_id]
        for key in ["success", "spl", "soft_spl", "distance_to_goal", "steps", "path_length", "collisions"]:
            assert metrics[key] == r[key], (episode_id, key, metrics[key], r[key])
    # With the simulated detector (the default) the two runs draw the same detections, keyed
    # on the episode id; neither episode ends in its first turn.
    assert all(records[e]["steps"] > 12 for e in ["val-mini/000-0", "val-mini/000-1"])


def test_a_goalless_reset_reads_the_goal_from_objectgoal():
    a, m, agent = run_python_episode("val-mini/000-2", goal_from_obs=True)
    b, n, _ = run_python_episode("val-mini/000-2", goal_from_obs=False)
    assert a == b and m == n
    assert agent.stats()["decisions"] >= 1
    d = agent.last_decision()
    assert d["avpg"].shape == (1000, 1000, 3) and d["avpg"].dtype == np.uint8
    assert d["values"].ndim == 2 and d["values"].shape[1] == 3
    assert d["markers"] is not None and "layout" in d


def test_gps_and_compass_follow_the_moves_computed_by_hand():
    env = topvnav.sim.Env("val-mini", episode_ids=["val-mini/000-0"], depth="metres")
    obs = env.reset()
    # At the start habitat-lab's GPS reads the float32 rounding of the start position (its
    # EpisodicGPSSensor rounds the origin to float32), so nearly but not exactly zero.
    assert np.abs(obs["gps"]).max() < 1e-6 and obs["compass"].tolist() == [0.0]
    assert obs["gps"].dtype == np.float32 and obs["compass"].dtype == np.float32
    assert obs["depth"].shape == (480, 640, 1) and obs["rgb"].shape == (480, 640, 3)
    # Turn left three times (90°), step forward: the agent moved to its start's left.
    for _ in range(3):
        obs = env.step("turn_left")
    assert math.isclose(float(obs["compass"][0]), math.pi / 2, abs_tol=1e-6)
    before = env.get_metrics()["path_length"]
    obs = env.step("move_forward")
    moved = env.get_metrics()["path_length"] - before
    assert moved > 0.2, "the first episode's start has room to its left"
    assert math.isclose(float(obs["gps"][0]), 0.0, abs_tol=1e-5)
    assert math.isclose(float(obs["gps"][1]), -moved, abs_tol=1e-5)
    # Turn right twice (−60° from there: +30° in all), walk forward: forward and left grow
    # as cos 30° and sin 30° of the step.
    env.step("turn_right")
    obs = env.step("turn_right")
    assert math.isclose(float(obs["compass"][0]), math.pi / 6, abs_tol=1e-6)
    g0 = obs["gps"].copy()
    before = env.get_metrics()["path_length"]
    obs = env.step("move_forward")
    step = env.get_metrics()["path_length"] - before
    if step > 0.01:
        assert math.isclose(float(obs["gps"][0] - g0[0]), step * math.cos(math.pi / 6), abs_tol=1e-5)
        assert math.isclose(float(obs["gps"][1] - g0[1]), -step * math.sin(math.pi / 6), abs_tol=1e-5)
    # Compass wraps into [−π, π]: seven more left turns from +30° is 240° ≡ −120°.
    for _ in range(7):
        obs = env.step(2)
    assert math.isclose(float(obs["compass"][0]), -2 * math.pi / 3, abs_tol=1e-6)


def test_habitat_poses_come_out_in_topvnav_world_frame():
    s = math.sqrt(0.5)
    cases = [
        # (quaternion [x, y, z, w], heading): yaw 0 faces −z = north.
        ([0.0, 0.0, 0.0, 1.0], math.pi / 2),
        ([0.0, s, 0.0, s], math.pi),  # yaw +90° faces −x = west
        ([0.0, 1.0, 0.0, 0.0], -math.pi / 2),  # yaw 180° faces +z = south
        ([0.0, -s, 0.0, s], 0.0),  # yaw −90° faces +x = east
        ([0.0, math.sin(math.pi / 8), 0.0, math.cos(math.pi / 8)], 3 * math.pi / 4),  # yaw 45°: north-west
    ]
    for q, heading in cases:
        x, y, h = topvnav.habitat_to_world([1.5, 0.2, -3.0], q)
        assert (x, y) == (1.5, 3.0)
        assert math.isclose(math.remainder(h - heading, 2 * math.pi), 0.0, abs_tol=1e-9), (q, h, heading)


def test_normalised_depth_runs_and_stays_in_range():
    env = topvnav.sim.Env("val-mini", episode_ids=["val-mini/000-1"], depth="normalized")
    obs = env.reset()
    assert 0.0 <= float(obs["depth"].min()) and float(obs["depth"].max()) <= 1.0
    agent = topvnav.Agent(depth="normalized")
    agent.reset(semantic_categories=env.semantic_categories())
    for _ in range(30):
        if env.episode_over:
            break
        obs = env.step(agent.act(obs))
    assert agent.stats()["steps"] >= 13


def test_bad_input_is_refused_with_a_message():
    with pytest.raises(ValueError, match="topvnav.fusion.*betta"):
        topvnav.Agent(config={"topvnav": {"fusion": {"betta": 1.0}}})
    with pytest.raises(ValueError, match="unknown preset"):
        topvnav.Agent(preset="nope")
    with pytest.raises(ValueError, match="categories"):
        topvnav.Agent(categories=["chair", "spaceship"])
    with pytest.raises(ValueError, match="depth"):
        topvnav.Agent(depth="inches")
    agent = topvnav.Agent(depth="metres")
    with pytest.raises(ValueError, match="objectgoal 9"):
        agent.reset(9)
    env = topvnav.sim.Env("val-mini", episode_ids=["val-mini/000-0"], depth="metres")
    obs = env.reset()
    agent.reset("bed")
    with pytest.raises(ValueError, match="rgb"):
        agent.act({**obs, "rgb": obs["rgb"][:, :, :2]})
    with pytest.raises(ValueError, match="depth is"):
        agent.act({**obs, "depth": obs["depth"][:100]})
    with pytest.raises(ValueError, match="gps"):
        agent.act({k: v for k, v in obs.items() if k != "gps"})
    # Not-a-number poses are a ValueError, not a Rust panic (a BaseException).
    with pytest.raises(ValueError, match="finite"):
        agent.act({**obs, "gps": np.array([float("nan"), 0.0], dtype=np.float32)})
    with pytest.raises(ValueError, match="finite"):
        agent.act({**obs, "compass": np.array([float("inf")], dtype=np.float32)})
    with pytest.raises(ValueError, match="semantic_categories"):
        agent.act(obs)
    with pytest.raises(ValueError, match="unknown action"):
        env.step("fly")
    with pytest.raises(ValueError, match="no action has index 7"):
        env.step(7)
    with pytest.raises(ValueError, match="no episode"):
        topvnav.sim.Env("val-mini", episode_ids=["val-mini/999-9"])


@needs_bin
def test_the_runner_writes_what_topvnav_eval_writes_and_resumes(tmp_path):
    out = tmp_path / "runner"
    common = [sys.executable, "-m", "topvnav.habitat", "--simulator", "topvnav-sim", "--split", "val-mini", "--out", str(out)]
    subprocess.run([*common, "--limit", "2"], check=True, capture_output=True)
    done = subprocess.run([*common, "--limit", "3"], check=True, capture_output=True, text=True)
    assert "resuming: 2 of 3" in done.stderr
    lines = (out / "episodes.jsonl").read_text().splitlines()
    ids = [json.loads(line)["episode_id"] for line in lines]
    assert sorted(ids) == ["val-mini/000-0", "val-mini/000-1", "val-mini/000-2"], "each episode exactly once"
    cli_out, records = cli_eval(tmp_path, "--limit", "3")
    for line in lines:
        r = json.loads(line)
        c = records[r["episode_id"]]
        assert set(r) == set(c), "the same fields"
        for key in ["success", "spl", "soft_spl", "steps", "path_length", "decisions", "reasoner_calls", "fallbacks",
                    "stopped_at_false_detection", "claimed_goal", "goals_forgotten"]:
            assert r[key] == c[key], (r["episode_id"], key)
    ours = json.loads((out / "summary.json").read_text())
    theirs = json.loads((cli_out / "summary.json").read_text())
    for key in ["episodes", "sr", "spl", "soft_spl", "distance_to_goal"]:
        assert math.isclose(ours[key], theirs[key], rel_tol=1e-12), key
    assert ours["per_category"].keys() == theirs["per_category"].keys()


@needs_bin
def test_the_picture_reader_runs_from_python_as_from_the_cli_with_its_legibility(tmp_path):
    out = tmp_path / "reader"
    subprocess.run(
        [sys.executable, "-m", "topvnav.habitat", "--simulator", "topvnav-sim", "--split", "val-mini",
         "--limit", "1", "--reasoner", "reader", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    r = json.loads((out / "episodes.jsonl").read_text().splitlines()[0])
    _, records = cli_eval(tmp_path, "--limit", "1", "--reasoner", "reader")
    c = records[r["episode_id"]]
    assert r["legibility"] == c["legibility"]
    assert r["legibility"]["images"] > 0 and r["legibility"]["labels_present"] >= r["legibility"]["labels_read"]
    for key in ["success", "spl", "steps", "decisions", "reasoner_calls"]:
        assert r[key] == c[key], key


def test_the_agents_step_is_timed_on_frames_as_habitat_lab_gives_them():
    """bench/habitat/act.py: the recorded frames are habitat-lab's (normalised depth, int32
    ids, no colour), and replaying them prints a time per step."""
    import importlib.util

    script = os.path.join(os.path.dirname(__file__), "..", "..", "bench", "habitat", "act.py")
    spec = importlib.util.spec_from_file_location("act_bench", script)
    act = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(act)
    [(semantic, episode, frames)] = act.record(1, 5)
    assert len(frames) == 5 and semantic and episode
    for f in frames:
        assert "rgb" not in f and f["semantic"].dtype == np.int32 and f["depth"].dtype == np.float32
        assert 0.0 <= float(f["depth"].min()) and float(f["depth"].max()) <= 1.0
    done = subprocess.run([sys.executable, script, "--episodes", "1", "--steps", "5", "--rounds", "2"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    ms = float(done.stdout.split("Agent.act: ")[1].split(" ms")[0])
    assert ms > 0.0 and "best of 2 replays of 5 frames" in done.stdout, done.stdout
