"""The learning side: observation wrappers, seeds, SPL, training commands, shipped models."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.rl.envs import FixedSeeds, TrainingSeeds
from agents.rl.seeds import EVALUATION, RANGES, TESTS, TRAIN, VALIDATION
from agents.rl.validation import spl
from lunar_nav_env.wrappers import FlattenLunarNav, MemoryEncoder, MemoryLunarNav

ROOT = Path(__file__).resolve().parents[1]


def fake_obs(pose, detections=(), goal=(10.0, 0.0)):
    """A LunarNav observation with `detections` given as (range, bearing, radius)."""
    k = 8
    obs = {
        "goal": np.array(goal, np.float32),
        "pose": np.array(pose, np.float32),
        "detection_range_m": np.zeros(k, np.float32),
        "detection_bearing_rad": np.zeros(k, np.float32),
        "detection_radius_m": np.zeros(k, np.float32),
        "detection_mask": np.zeros(k, np.float32),
    }
    for i, (d, b, r) in enumerate(detections):
        obs["detection_range_m"][i] = d
        obs["detection_bearing_rad"][i] = b
        obs["detection_radius_m"][i] = r
        obs["detection_mask"][i] = 1.0
    return obs


# ------------------------------------------------------------------ the encoder


def test_a_rock_seen_ahead_is_remembered_behind_after_the_rover_turns():
    enc = MemoryEncoder((0, 0, 30, 30), rover_radius_m=0.2, n_rays=64, ray_range_m=4.0)
    # A rock of radius 0.3 m, 2 m ahead of a rover at (10, 10) facing +x.
    enc.encode(fake_obs((10, 10, 0.0), [(2.0, 0.0, 0.3)]))
    rays = enc.rays_m(10, 10, 0.0)
    assert rays[0] == pytest.approx(2.0 - 0.3 - 0.2)  # ray 0 points ahead
    # The rover turns to face -x and sees nothing: the rock is now behind it, ray 32.
    x = enc.encode(fake_obs((10, 10, math.pi)))
    rays = enc.rays_m(10, 10, math.pi)
    assert rays[32] == pytest.approx(1.5)
    assert rays[0] == 4.0 and rays[16] == 4.0 and rays[48] == 4.0
    assert x[7 + 32] == pytest.approx(2 * math.sqrt(1.5 / 4.0) - 1, abs=1e-6)
    assert x[7] == pytest.approx(1.0)
    # A quarter turn: the rock is on the right (bearing -pi/2 = ray 48).
    enc.encode(fake_obs((10, 10, math.pi / 2)))
    assert enc.rays_m(10, 10, math.pi / 2)[48] == pytest.approx(1.5)
    # Inside a grown disc every ray reads 0 (touching).
    assert np.all(enc.rays_m(11.6, 10, 0.0) == 0.0)
    enc.reset()
    assert np.all(enc.rays_m(10, 10, 0.0) == 4.0)


def test_rays_are_the_exact_free_distance_to_a_grown_disc_off_axis():
    enc = MemoryEncoder((0, 0, 30, 30), rover_radius_m=0.2, n_rays=4, ray_range_m=10.0)
    enc.encode(fake_obs((0.0, 0.0, 0.0), [(math.hypot(3, 0.4), math.atan2(0.4, 3), 0.3)]))
    # Ray 0 (+x) meets the grown circle (centre (3, 0.4), radius 0.5) at x = 3 - 0.3.
    assert enc.rays_m(0, 0, 0)[0] == pytest.approx(3 - math.sqrt(0.5**2 - 0.4**2), abs=1e-5)


def test_encoder_refuses_bad_settings():
    for kw, word in (({"n_rays": 2}, "n_rays"), ({"ray_range_m": 0.0}, "ray_range_m"),
                     ({"ray_range_m": float("nan")}, "ray_range_m")):  # fmt: skip
        with pytest.raises(ValueError, match=word):
            MemoryEncoder((0, 0, 30, 30), 0.2, **kw)


@pytest.mark.parametrize("wrapper", [FlattenLunarNav, MemoryLunarNav])
def test_both_wrappers_pass_both_env_checkers(wrapper):
    from gymnasium.utils.env_checker import check_env

    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = wrapper(gym.make("LunarNav-A-v0"))
    with pytest.warns(UserWarning):  # Gymnasium recommends env.unwrapped; we check the wrapper
        check_env(env, skip_render_check=True)
    sb3_checker.check_env(env, warn=True)
    obs, _ = env.reset(seed=2_000_000)
    assert env.observation_space.contains(obs)


def test_memory_wrapper_remembers_within_an_episode_and_forgets_at_reset():
    env = MemoryLunarNav(gym.make("LunarNav-C-v0", slip=0.0))
    env.reset(seed=2_000_010)
    for _ in range(200):
        env.step(np.array([1.0, 0.0], np.float32))
        if len(env.encoder.memory):
            break
    assert len(env.encoder.memory) > 0
    env.reset(seed=2_000_011)
    # Only the first observation of the new map is remembered: each disc seen once, and
    # all of them within the camera's reach of the start (none left from the old map).
    mem = env.encoder.memory
    x, y = env.unwrapped.field.start[:2]
    reach = env.unwrapped.config.camera_range + mem.discs[:, 2] + 0.5 if len(mem) else 0.0
    assert np.all(mem.counts == 1)
    assert np.all(np.hypot(mem.discs[:, 0] - x, mem.discs[:, 1] - y) <= reach)


def test_the_memory_observation_never_reads_the_true_pose():
    """With localisation noise the encoding follows the believed pose of the observation."""
    env = MemoryLunarNav(gym.make("LunarNav-A-v0", localization_noise_m=0.5))
    x, info = env.reset(seed=2_000_020)
    believed = env.unwrapped._believed
    x0, y0, x1, y1 = env.unwrapped.scenario.bounds
    assert x[3] == pytest.approx(2 * (believed[0] - x0) / (x1 - x0) - 1, abs=1e-5)
    true = info["pose"]
    assert abs(believed[0] - true[0]) + abs(believed[1] - true[1]) > 1e-3


# ------------------------------------------------------------------ seeds and SPL


def test_seed_ranges_are_disjoint():
    ranges = sorted(RANGES.values(), key=lambda r: r.start)
    for a, b in zip(ranges, ranges[1:], strict=False):
        assert a.stop <= b.start
    assert EVALUATION == range(0, 500) and TESTS.start == 2_000_000


def test_training_resets_draw_reproducible_maps_from_the_training_range():
    def seeds_of(run_seed):
        env = TrainingSeeds(gym.make("LunarNav-A-v0"), run_seed)
        out = []
        for i in range(5):
            env.reset(seed=run_seed if i == 0 else None)
            out.append(env.unwrapped.field.obstacles.sum())
        return out

    assert seeds_of(7) == seeds_of(7) and seeds_of(7) != seeds_of(8)
    env = TrainingSeeds(gym.make("LunarNav-A-v0"), 0)
    drawn = [int(env._rng.integers(len(TRAIN))) for _ in range(100)]
    assert all(0 <= d < len(TRAIN) for d in drawn)
    assert VALIDATION.start >= TRAIN.stop


def test_fixed_seeds_cycle_and_record_outcomes():
    env = FixedSeeds(gym.make("LunarNav-A-v0", max_episode_steps=3), [2_000_001, 2_000_002])
    for _ in range(3):
        env.reset()
        done = False
        while not done:
            *_, te, tr, _ = env.step(np.zeros(2, np.float32))
            done = te or tr
    assert [o[0] for o in env.outcomes] == [2_000_001, 2_000_002, 2_000_001]
    assert not any(o[1] for o in env.outcomes)


def test_spl_by_hand():
    optima = {1: 10.0, 2: 20.0, 3: 5.0}
    outcomes = [(1, True, 12.5), (2, False, 3.0), (3, True, 4.0)]
    # (10 / 12.5 + 0 + 5 / max(4, 5)) / 3
    assert spl(outcomes, optima) == pytest.approx((0.8 + 0.0 + 1.0) / 3)
    assert math.isnan(spl([], optima))


# ------------------------------------------------------------------ commands


def train_cmd(*args):
    return [sys.executable, "-m", "agents.cli", "train", "--no-progress", *args]


def run(cmd, **kw):
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, **kw)


@pytest.mark.integration
@pytest.mark.parametrize(
    "algo, extra",
    [
        ("ppo", ["--timesteps", "2048"]),
        ("recurrent_ppo", ["--timesteps", "2048"]),
        ("sac", ["--timesteps", "600"]),
    ],
)
def test_tiny_training_run_through_the_command(tmp_path, algo, extra):
    pytest.importorskip("stable_baselines3")
    if algo == "recurrent_ppo":
        pytest.importorskip("sb3_contrib")
    out = tmp_path / algo
    res = run(train_cmd("--algo", algo, "--env", "LunarNav-A-v0", "--eval-maps", "1",
                        "--eval-freq", "1024", *extra, "--out", str(out)))  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    card = json.loads((out / "model.json").read_text())
    assert card["algo"] == algo and card["env_id"] == "LunarNav-A-v0"
    assert card["timesteps"] >= int(extra[1]) and card["seed_ranges"]["train"][0] == 3_000_000
    assert (out / "curve.csv").read_text().startswith("timesteps,success_rate,spl")
    # The model drives the benchmark's loop on the raw observation.
    from agents.policies import make_policy
    from agents.rollout import rollout

    env = gym.make("LunarNav-A-v0")
    env.reset(seed=2_000_000)
    policy = make_policy(f"sb3:{out / 'model.zip'}", env)
    result = rollout(env, policy, seed=2_000_000, max_steps=20)
    assert result.steps == 20 and policy.decisions == 20


@pytest.mark.integration
def test_bc_dagger_through_the_command_and_resume_after_its_last_round(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "bc"
    cmd = train_cmd("--algo", "bc_dagger", "--env", "LunarNav-A-v0", "--eval-maps", "1",
                    "--expert-episodes", "2", "--rounds", "1", "--round-episodes", "1",
                    "--epochs", "1", "--out", str(out))  # fmt: skip
    res = run(cmd)
    assert res.returncode == 0, res.stderr[-2000:]
    state = json.loads((out / "rounds" / "state.json").read_text())
    assert state["done"] == 1
    card = json.loads((out / "model.json").read_text())
    assert card["algo"] == "bc_dagger" and card["timesteps"] == state["steps"] > 0
    again = run(cmd)
    assert again.returncode == 0 and "resuming" in again.stdout
    assert json.loads((out / "rounds" / "state.json").read_text())["steps"] == state["steps"]


@pytest.mark.integration
def test_a_killed_training_run_resumes_from_its_last_checkpoint(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "ppo"
    cmd = train_cmd("--algo", "ppo", "--env", "LunarNav-A-v0", "--timesteps", "40960",
                    "--eval-freq", "2048", "--eval-maps", "1", "--out", str(out))  # fmt: skip
    env = dict(os.environ, SDL_VIDEODRIVER="dummy")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    deadline = time.monotonic() + 300
    clock_file = out / "wall_time_s.txt"
    while not (list((out / "checkpoints").glob("rl_model_*_steps.zip")) and clock_file.exists()):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.2)
    time.sleep(0.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert float(clock_file.read_text()) > 0  # written during training, before the kill
    clock_file.write_text("10000.0\n")  # a sentinel: the resumed run must add to it
    assert not (out / "model.zip").exists()
    i = cmd.index("40960")
    res = run([*cmd[:i], "4096", *cmd[i + 1 :]])  # other settings: refused
    assert res.returncode != 0 and "other settings" in res.stderr  # timesteps differ
    res = run([*cmd, "--threads", "2"])  # another thread count rounds differently
    assert res.returncode != 0 and "torch_threads" in res.stderr
    default_processes = min(2, os.cpu_count() or 1)  # the command's default
    assert json.loads((out / "config.json").read_text())["env_processes"] == default_processes
    res = run([*cmd, "--processes", "1"])  # the env processes change no weight: accepted
    assert res.returncode == 0, res.stderr[-2000:]
    assert "resuming" in res.stdout
    card = json.loads((out / "model.json").read_text())
    assert card["timesteps"] == 40960 and card["torch_threads"] == 1
    assert card["env_processes"] == 1
    assert card["wall_time_s"] > 10000.0  # the time before the kill is kept, not restarted


@pytest.mark.integration
def test_several_seeds_train_as_independent_tasks(tmp_path):
    # scripts/train_seeds.py: two seeds of one configuration as two parallel local tasks
    pytest.importorskip("stable_baselines3")
    from tests.scripts import load_script

    weight_differences = load_script("compare_models").weight_differences
    out = tmp_path / "seeds"
    res = run([sys.executable, str(ROOT / "scripts" / "train_seeds.py"), "--algo", "ppo",
               "--env", "LunarNav-A-v0", "--timesteps", "2048", "--seeds", "5,6", "--jobs",
               "2", "--out", str(out)], cwd=ROOT)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    cards = [json.loads((out / f"seed_{s}" / "model.json").read_text()) for s in (5, 6)]
    assert [c["seed"] for c in cards] == [5, 6] and all(c["timesteps"] == 2048 for c in cards)
    assert all(c["env_processes"] == 1 for c in cards)  # one env process per task
    diffs = weight_differences(out / "seed_5" / "model.zip", out / "seed_6" / "model.zip")
    assert max(diffs.values()) > 0  # two seeds, two networks


def test_the_wall_clock_carries_its_total_across_processes(tmp_path):
    from agents.rl.cards import WallClock

    first = WallClock(tmp_path, fallback_s=5.0)  # no file yet: starts at the fallback
    assert 5.0 <= first.total < 6.0
    written = first.tick()
    assert float((tmp_path / "wall_time_s.txt").read_text()) == pytest.approx(written, abs=0.1)
    second = WallClock(tmp_path, fallback_s=100.0)  # the file wins over the fallback
    assert second.before == pytest.approx(written, abs=0.1) and second.total >= second.before


@pytest.mark.integration
def test_rl_zoo_trains_from_our_yaml(tmp_path):
    pytest.importorskip("rl_zoo3")
    res = run([sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "LunarNav-A-v0",
               "--gym-packages", "lunar_nav_env", "--conf-file",
               str(ROOT / "agents" / "hyperparams" / "ppo.yml"), "-n", "2048",
               "--eval-freq", "-1", "--log-folder", str(tmp_path)], cwd=ROOT)  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]
    assert list(tmp_path.glob("ppo/LunarNav-A-v0_*/LunarNav-A-v0.zip"))


def test_hyperparams_files_name_the_wrappers_and_parse():
    pytest.importorskip("torch")
    from agents.rl.hyperparams import load

    for algo in ("ppo", "sac", "recurrent_ppo"):
        zoo, kwargs = load(algo, "LunarNav-C-v0")
        assert zoo["env_wrapper"][0].startswith("lunar_nav_env.wrappers.")
        assert isinstance(kwargs["policy_kwargs"], dict)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--algo", "ppo", "--env", "Nope-v0"], "unknown env id 'Nope-v0'"),
        (["--algo", "ppo", "--env", "LunarNav-A-v0", "--regions", "moon"], "obstacle region"),
        (["--algo", "bc_dagger", "--env", "LunarNav-A-v0", "--obs", "flat"], "memory"),
        (["--algo", "ppo", "--env", "LunarNav-A-v0", "--timesteps", "0"], "positive"),
        (["--algo", "ppo", "--env", "LunarNav-A-v0", "--threads", "0"], "--threads must be"),
        (["--algo", "bc_dagger", "--env", "LunarNav-A-v0", "--threads", "2"], "--conf-file are"),
        (["--algo", "ppo", "--env", "LunarNav-A-v0", "--processes", "0"], "--processes must be"),
        (["--algo", "bc_dagger", "--env", "LunarNav-A-v0", "--processes", "2"], "--processes and"),
    ],
)
def test_train_bad_input_is_one_line(tmp_path, capsys, args, needle):
    from agents.cli import main

    assert main(["train", *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err


def test_unknown_or_incompatible_models_are_one_line_errors(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    from agents.cli import main

    out = tmp_path / "b"
    assert main(["benchmark", "--policies", "sb3:no_such_model", "--maps", "1",
                 "--scenarios", "A", "--out", str(out), "--quiet"]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert "no SB3 model 'no_such_model'" in err and "\n" not in err
    # A model whose observation does not fit its card: a flat model with a memory card.
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", FlattenLunarNav(gym.make("LunarNav-A-v0")), device="cpu")
    model.save(tmp_path / "wrong.zip")
    (tmp_path / "wrong.json").write_text(json.dumps({"algo": "ppo", "obs": "memory"}))
    assert main(["benchmark", "--policies", f"sb3:{tmp_path / 'wrong.zip'}", "--maps", "1",
                 "--scenarios", "A", "--out", str(tmp_path / "c"), "--quiet"]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert "expects observations of shape (37,)" in err and "\n" not in err
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    (tmp_path / "junk.json").write_text(json.dumps({"algo": "ppo", "obs": "flat"}))
    assert main(["benchmark", "--policies", f"sb3:{tmp_path / 'junk.zip'}", "--maps", "1",
                 "--scenarios", "A", "--out", str(tmp_path / "d"), "--quiet"]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert "cannot load" in err and "\n" not in err


def test_the_train_commands_bc_dagger_defaults_are_the_settings_defaults():
    from dataclasses import asdict

    from agents.rl.cli import _dagger_defaults
    from agents.rl.imitation import DaggerSettings

    d = asdict(DaggerSettings())
    assert {k: d[k] for k in _dagger_defaults()} == _dagger_defaults()


def test_a_training_env_over_several_configurations_alternates_them():
    pytest.importorskip("stable_baselines3")
    from agents.rl.envs import make_train_env

    venv = make_train_env("LunarNav-A-v0", "memory", 3, 5, {"obstacle_region": "paper"},
                          also=[("LunarNav-C-v0", {"obstacle_region": "full"})])  # fmt: skip
    assert venv.num_envs == 4  # rounded up to a multiple of the 2 configurations
    venv.reset()
    regions = [e.unwrapped.config.obstacle_region for e in venv.envs]
    scenarios = [e.unwrapped.config.scenario for e in venv.envs]
    assert regions == ["paper", "full"] * 2 and scenarios == ["A", "C"] * 2
    # Each env draws its own maps from the training range.
    fields = [e.unwrapped.field.obstacles.sum() for e in venv.envs]
    assert len(set(fields)) == 4


def _mutable_ids(value, out: set[int]) -> set[int]:
    """Ids of every mutable object reachable from `value` (dicts, lists, arrays)."""
    if isinstance(value, dict):
        out.add(id(value))
        for v in value.values():
            _mutable_ids(v, out)
    elif isinstance(value, (list, np.ndarray)):
        out.add(id(value))
        if isinstance(value, list):
            for v in value:
                _mutable_ids(v, out)
    return out


def test_infos_are_fresh_objects_so_a_shallow_copy_is_safe():
    # FreshInfo lets DummyVecEnv copy infos one level deep; that is only safe while the env
    # builds every step's info from new objects. Kept alive, two steps' infos share none.
    pytest.importorskip("stable_baselines3")
    import copy

    from agents.rl.envs import FreshInfo, make_train_env

    venv = make_train_env("LunarNav-C-v0", "memory", 2, 0)
    assert all(isinstance(e, FreshInfo) for e in venv.envs)
    venv.reset()
    rng = np.random.default_rng(0)
    infos = []
    for _ in range(600):  # driving ahead, episodes end (their infos gain terminal_observation)
        action = np.column_stack([np.ones(2), rng.uniform(-0.3, 0.3, 2)]).astype(np.float32)
        _, _, dones, info = venv.step(action)
        infos.append(info)
    assert sum("terminal_observation" in i for step in infos for i in step) >= 2
    ids = [_mutable_ids(i, set()) for step in infos for i in step]
    assert sum(len(i) for i in ids) == len(set().union(*ids))  # no object in two infos
    held = infos[-1][0]
    copied = copy.deepcopy(held)
    assert copied.keys() == held.keys() and copied is not held
    assert copied["pose"] is held["pose"]  # copied one level deep


def test_fresh_info_does_not_change_what_ppo_learns():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO

    from agents.rl.envs import make_train_env

    torch.set_num_threads(1)
    params = []
    for fresh in (True, False):
        venv = make_train_env("LunarNav-A-v0", "memory", 2, 3, fresh_info=fresh)
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0,
                    device="cpu", verbose=0)  # fmt: skip
        model.learn(384)
        params.append(torch.nn.utils.parameters_to_vector(model.policy.parameters()))
    assert torch.equal(params[0], params[1])


# ------------------------------------------------------------------ shipped models

#: Regression floors of the shipped models: successes on 20 test maps (seeds 2 000 000+)
#: per scenario, paper field, virtual sensor, slip 1.0 (measured when set, minus a margin).
#: Measured: bc_dagger_rapf 18 / 16, bc_dagger_ppo 19 / 19, ppo_memory_A 19 / 19 (A / C;
#: the models of this release; those they replaced had 18 / 12, 20 / 18 and 18 / 16).
SHIPPED_FLOORS: dict[str, dict[str, int]] = {
    "bc_dagger_rapf": {"A": 16, "C": 14},
    "bc_dagger_ppo": {"A": 17, "C": 17},
    "ppo_memory_A": {"A": 17, "C": 17},
}


@pytest.mark.parametrize("name", sorted(SHIPPED_FLOORS))
def test_shipped_models_have_complete_cards(name):
    from agents.policies.sb3 import resolve_model

    path, card = resolve_model(name)
    for key in ("algo", "env_id", "obs", "seed", "seed_ranges", "timesteps", "wall_time_s",
                "commit", "command", "validation", "evaluation"):  # fmt: skip
        assert key in card, (name, key)
    assert card["command"].startswith("lunar-nav train")
    assert path.stat().st_size < 3_000_000


@pytest.mark.integration
@pytest.mark.regression
@pytest.mark.parametrize("name", sorted(SHIPPED_FLOORS))
def test_regression_shipped_model_on_test_maps(name):
    pytest.importorskip("stable_baselines3")
    from agents.policies import make_policy
    from agents.rollout import rollout

    for scenario, floor in SHIPPED_FLOORS[name].items():
        env = gym.make(f"LunarNav-{scenario}-v0")
        env.reset(seed=2_000_000)
        policy = make_policy(f"sb3:{name}", env)
        reached = sum(
            rollout(env, policy, seed=s).status == "reached" for s in range(2_000_000, 2_000_020)
        )
        assert reached >= floor, (name, scenario, reached)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_policys_fast_forward_gives_model_predicts_actions(tmp_path, algo):
    pytest.importorskip("stable_baselines3")
    from agents.policies.sb3 import SB3Policy, algo_class

    env = MemoryLunarNav(gym.make("LunarNav-A-v0"))
    model = algo_class(algo)("MlpPolicy", env, device="cpu", seed=0)
    policy = SB3Policy(model, {"algo": algo, "obs": "memory"}, env, "m", "0")
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (16, env.observation_space.shape[0])).astype(np.float32)
    want, _ = model.predict(x, deterministic=True)
    np.testing.assert_allclose(policy._forward(x, True), want, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(policy._forward(x[3], True), want[3], rtol=1e-6, atol=1e-7)


@pytest.mark.integration
def test_eval_and_checkpoint_frequencies_count_every_env_made(tmp_path):
    """With 3 configurations the YAML's 8 envs become 9; --eval-freq 576 (one rollout of
    9 x 64 steps) must validate and checkpoint once per rollout, not every 576 // 8 = 72
    vector steps (648 env steps)."""
    pytest.importorskip("stable_baselines3")
    from agents.rl.train import train
    from agents.rl.validation import read_curve

    out = tmp_path / "three"
    train("ppo", "LunarNav-A-v0", out, obs="memory", timesteps=1152, eval_maps=1,
          eval_freq=576, checkpoint_freq=576, progress_bar=False,
          also=[("LunarNav-B-v0", {}), ("LunarNav-C-v0", {})],
          overrides={"n_steps": 64, "batch_size": 64, "n_epochs": 1})  # fmt: skip
    steps = [int(float(r["timesteps"])) for r in read_curve(out / "curve.csv")]
    assert steps[:2] == [576, 1152]
    saved = sorted(int(p.stem.split("_")[2]) for p in (out / "checkpoints").glob("rl_model_*"))
    assert saved[:2] == [576, 1152]


@pytest.mark.integration
def test_the_card_names_the_commit_a_run_started_from(tmp_path, monkeypatch):
    """Files edited while a run trains do not make its card say ``+dirty``."""
    pytest.importorskip("stable_baselines3")
    from agents.rl import cards
    from agents.rl.train import train

    answers = iter(["abc123", "abc123+dirty"])
    monkeypatch.setattr(cards, "git_commit", lambda: next(answers))
    path = train("ppo", "LunarNav-A-v0", tmp_path / "run", timesteps=512, eval_maps=1,
                 eval_freq=512, checkpoint_freq=512, progress_bar=False,
                 overrides={"n_steps": 64, "batch_size": 64, "n_epochs": 1})  # fmt: skip
    assert json.loads(path.with_suffix(".json").read_text())["commit"] == "abc123"
