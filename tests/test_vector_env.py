"""LadleCraneVectorEnv reproduces B single LadleCrane envs exactly, and the SB3 adapter reproduces DummyVecEnv."""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from helpers import assert_same_infos

import crane_env
from crane_env.envs.kernel import F_STATUS, O_TH
from crane_env.envs.spec import OBS_SIZE
from crane_env.envs.vector_env import INFO_KEYS, LadleCraneVectorEnv

# Short episodes on short rails, with randomised rope, payload, target and swing: within 130 steps every kind of
# episode end happens (delivery, time limit) and resets are interleaved differently across the sub-envs.
KW = dict(episode_time_limit=4.0, rail_limits=(2.25, 6.0), target=3.0, target_range=(2.25, 2.6),
          initial_swing_range=(-0.001, 0.001), position_tolerance=0.05, velocity_tolerance=0.05)
B = 6


def scripted_actions(obs, t):
    """Env 0, 4, 5: PD towards the target (deliver); env 1: full reverse into the start rail; env 2: full ahead into
    the far rail end (rail-end brake); env 3: a sine."""
    err = obs[:, 0] * 10.0
    vel = obs[:, 2] * 1.2
    a = np.clip(0.8 * err - 1.5 * vel, -1.0, 1.0)
    a[1] = -1.0
    a[2] = 1.0
    a[3] = np.sin(0.1 * t)
    return a[:, None].astype(np.float32)


def test_make_vec_returns_the_batched_env_with_gymnasium_metadata():
    env = gym.make_vec("LadleCrane-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert type(env) is LadleCraneVectorEnv
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.num_envs == 3 and env.max_episode_steps == 900
    assert env.observation_space.shape == (3, OBS_SIZE) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (3, 1)
    assert env.single_observation_space == crane_env.LadleCraneEnv().observation_space
    obs, info = env.reset(seed=0)
    assert obs.shape == (3, OBS_SIZE) and obs.dtype == np.float32 and env.observation_space.contains(obs)
    assert set(INFO_KEYS) <= set(info) and all(info["_" + k].all() for k in INFO_KEYS)
    env.close()


@pytest.mark.parametrize(("mode", "threshold"), [(AutoresetMode.NEXT_STEP, 1), (AutoresetMode.NEXT_STEP, 10**6),
                                                  (AutoresetMode.SAME_STEP, 1)])
def test_identical_to_sync_vector_env_of_single_envs_step_by_step(mode, threshold):
    """threshold 1: the threaded kernel; 10**6: the serial one."""
    vec = gym.make_vec("LadleCraneRandom-v0", num_envs=B, vectorization_mode="vector_entry_point",
                       autoreset_mode=mode, parallel_threshold=threshold, adaptive_kernel=False, **KW)
    ref = gym.make_vec("LadleCraneRandom-v0", num_envs=B, vectorization_mode="sync",
                       vector_kwargs={"autoreset_mode": mode}, **KW)
    obs, info = vec.reset(seed=123)
    obs_ref, info_ref = ref.reset(seed=123)
    np.testing.assert_array_equal(obs, obs_ref)
    assert_same_infos(info, info_ref, "reset")
    assert len(set(info["rope_length"])) == B  # randomisation differs per sub-env
    seen = {"delivered": 0, "time_limit": 0, "resets": 0, "braked": False}
    for t in range(130):
        action = scripted_actions(obs, t)
        out, out_ref = vec.step(action), ref.step(action)
        for k, name in enumerate(("obs", "reward", "terminated", "truncated")):
            assert out[k].dtype == out_ref[k].dtype, (t, name)
            np.testing.assert_array_equal(out[k], out_ref[k], err_msg=f"step {t}: {name}")
        assert_same_infos(out[4], out_ref[4], f"step {t}")
        obs, _, term, trunc, info = out
        seen["delivered"] += int(term.sum())
        seen["time_limit"] += int(trunc.sum())
        seen["resets"] += int((info["time"] == 0.0).sum())
        seen["braked"] |= bool(info["trolley_acceleration"][2] < 0.0)  # env 2 commands +1 but brakes at the rail
    assert seen["delivered"] >= 3 and seen["time_limit"] >= 6 and seen["resets"] >= 8 and seen["braked"], seen
    vec.close()
    ref.close()


def test_a_time_limit_shorter_than_the_episode_time_limit_acts_as_gymnasium_make_does():
    kw = dict(episode_time_limit=2.0, max_episode_steps=7)
    vec = gym.make_vec("LadleCrane-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    ref = gym.make_vec("LadleCrane-v0", num_envs=2, vectorization_mode="sync", **kw)
    np.testing.assert_array_equal(vec.reset(seed=0)[0], ref.reset(seed=0)[0])
    for t in range(16):
        out, out_ref = vec.step(np.full((2, 1), 0.5)), ref.step(np.full((2, 1), 0.5))
        for k in range(4):
            np.testing.assert_array_equal(out[k], out_ref[k], err_msg=f"step {t}, output {k}")
        assert_same_infos(out[4], out_ref[4], f"step {t}")
        assert out[3].all() == (t in (6, 14))


def test_a_physics_failure_ends_only_that_crane_and_matches_the_single_env():
    # With 3 Newton iterations, a 0.1 m rope with the payload swung out by 1.2 rad makes Newton fail (per-env reset
    # options); the other cranes, on the nominal move, do not.
    bad = {"rope_length": 0.1, "initial_swing_angle": 1.2}
    vec = LadleCraneVectorEnv(3, parallel_threshold=1, adaptive_kernel=False, newton_max_iter=3)
    singles = [gym.make("LadleCrane-v0", newton_max_iter=3) for _ in range(3)]
    obs, _ = vec.reset(seed=5, options=[{}, bad, {}])
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=5 + i, options=bad if i == 1 else None)
        np.testing.assert_array_equal(obs[i], o)
    failed_at = None
    for t in range(40):
        action = np.full((3, 1), 1.0 if t % 4 < 2 else -1.0, dtype=np.float32)
        obs, rew, term, trunc, info = vec.step(action)
        for i, e in enumerate(singles):
            if failed_at is not None and t == failed_at + 1 and i == 1:
                o, inf = e.reset()  # NEXT_STEP autoreset of the failed crane
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, inf = e.step(action[i])
            np.testing.assert_array_equal(obs[i], o)
            assert (rew[i], term[i], trunc[i]) == (r, te, tr)
            assert ("physics_failure" in inf) == bool(info.get("_physics_failure", np.zeros(3, bool))[i])
        if failed_at is None and term[1]:
            failed_at = t
            assert info["physics_failure"][1] == "newton_not_converged"
            assert info["_physics_failure"].tolist() == [False, True, False]
            assert not term[0] and not term[2]
            assert np.isfinite(obs).all() and rew[1] < -90.0  # failure penalty, state kept at the last good one
        if failed_at is not None and t > failed_at + 1:
            break
    assert failed_at is not None, "the 0.1 m rope did not fail"
    assert vec._batch.flags[:, F_STATUS].tolist() == [0, 0, 0]  # reset crane runs again; the others never stopped
    assert info["time"][0] == pytest.approx(0.1 * (t + 1))
    assert info["time"][1] == pytest.approx(0.1 * (t - failed_at - 1))


def test_kernel_chooser_follows_the_faster_kernel_with_bounded_probing():
    from crane_env.envs.vector_env import _KernelChooser

    clock = [0.0]
    cost = {"serial": 2.0, "parallel": 0.2}
    calls = []

    def fake(name):
        def kern():
            clock[0] += cost[name]
            calls.append(name)
        return kern

    chooser = _KernelChooser(adaptive=True)
    chooser.kernels = (fake("serial"), fake("parallel"))
    chooser.clock = lambda: clock[0]
    for _ in range(300):
        chooser()
    assert chooser.name == "parallel"
    # probes back off: 16, 32, 64, ... calls apart, PROBE_CALLS calls each
    assert 3 <= calls.count("serial") <= 6 * chooser.PROBE_CALLS
    cost.update(serial=0.2, parallel=3.0)  # e.g. other processes now occupy the cores
    calls.clear()
    for _ in range(300):
        chooser()
    assert chooser.name == "serial" and calls[-100:].count("parallel") <= 2 * chooser.PROBE_CALLS
    cost.update(serial=3.0, parallel=0.2)
    for _ in range(300):
        chooser()
    assert chooser.name == "parallel"
    cost.update(parallel=30.0)  # in use and 10x slower than serial last measured: probed at once, not 1024 later
    calls.clear()
    for _ in range(20):
        chooser()
    assert chooser.name == "serial" and calls[-5:] == ["serial"] * 5
    fixed = _KernelChooser(adaptive=False)
    assert fixed.name == "parallel"


def test_bad_actions_raise_clear_errors_without_changing_state():
    vec = LadleCraneVectorEnv(4)
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((4, 1)))
    vec.reset(seed=0)
    state = vec._batch.state.copy()
    for bad_shape in (np.zeros((4, 2)), np.zeros((3, 1)), np.zeros((1, 4)), np.zeros(5)):
        with pytest.raises(ValueError, match=r"shape \(4, 1\)"):
            vec.step(bad_shape)
    a = np.zeros((4, 1))
    a[2, 0] = np.nan
    with pytest.raises(ValueError, match=r"finite; env index \[2\]"):
        vec.step(a)
    a[2, 0], a[0, 0] = 0.0, np.inf
    with pytest.raises(ValueError, match=r"env index \[0\]"):
        vec.step(a)
    with pytest.raises(ValueError, match="numeric"):
        vec.step([["a"], ["b"], ["c"], ["d"]])
    np.testing.assert_array_equal(vec._batch.state, state)
    vec.step(np.zeros(4))  # shape (B,) is accepted
    # NEXT_STEP: the action of a sub-env being autoreset is not used (as in SyncVectorEnv), so it is not checked.
    short = LadleCraneVectorEnv(2, episode_time_limit=0.1)
    short.reset(seed=0)
    assert short.step(np.zeros((2, 1)))[3].all()
    obs, rew, *_ = short.step(np.array([[np.nan], [np.nan]]))
    assert np.isfinite(obs).all() and (rew == 0.0).all()
    with pytest.raises(ValueError, match=r"env index \[1\]"):
        short.step(np.array([[0.0], [np.nan]]))
    with pytest.raises(ValueError, match="num_envs"):
        LadleCraneVectorEnv(0)
    with pytest.raises(ValueError, match="max_speed"):  # argument validation is LadleCraneEnv's
        LadleCraneVectorEnv(2, max_speed=-1.0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        LadleCraneVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="unknown options"):
        vec.reset(options={"rope": 3.0})


def test_time_limits_are_per_env_and_reset_mask_resets_only_masked_envs():
    vec = LadleCraneVectorEnv(3, episode_time_limit=1.0, max_episode_steps=7,
                              autoreset_mode=AutoresetMode.DISABLED)
    vec.reset(seed=1)
    for _ in range(3):
        vec.step(np.zeros((3, 1)))
    obs, info = vec.reset(options={"reset_mask": np.array([False, True, False])})
    assert info["_time"].tolist() == [False, True, False] and info["time"][1] == 0.0
    truncs = []
    for _ in range(4):
        truncs.append(vec.step(np.zeros((3, 1)))[3].tolist())
    assert truncs[-1] == [True, False, True]  # max_episode_steps = 7 (TimeLimit-like) before 10 steps of 1 s
    with pytest.raises(RuntimeError, match="reset_mask"):
        vec.step(np.zeros((3, 1)))


def test_render_rgb_array_of_env_0():
    vec = LadleCraneVectorEnv(2, render_mode="rgb_array")
    vec.reset(seed=0, options=[{"start": 10.0}, {}])
    (frame,) = vec.render()
    single = crane_env.LadleCraneEnv(render_mode="rgb_array")
    single.reset(seed=0, options={"start": 10.0})
    np.testing.assert_array_equal(frame, single.render())
    assert frame.ndim == 3 and frame.shape[2] == 3
    assert vec.physical_state(0)["trolley_position"] == 10.0
    vec.close()
    single.close()
    with pytest.raises(ValueError, match="render_mode"):
        LadleCraneVectorEnv(2, render_mode="human")


def test_no_hidden_single_env_inside_and_the_config_is_shared_validation():
    vec = LadleCraneVectorEnv(3, max_speed=0.9)
    assert not any(isinstance(v, crane_env.LadleCraneEnv) for v in vars(vec).values())
    assert vec.config == crane_env.LadleCraneEnv(max_speed=0.9).config
    assert vec.config.max_episode_steps == 900 and vec.max_speed == 0.9
    with pytest.raises(ValueError, match=r"LadleCraneEnv.physics_dt = 5.0 is outside the allowed range"):
        LadleCraneVectorEnv(2, physics_dt=5.0, control_dt=5.0)


def test_importing_or_building_a_small_vector_env_changes_no_numba_setting():
    """The threading layer is chosen when a vector env first needs the threaded kernel, and only then."""
    import subprocess
    import sys

    code = """
import numba
before = numba.config.THREADING_LAYER
import crane_env.envs.vector_env as v
assert numba.config.THREADING_LAYER == before, ("import", numba.config.THREADING_LAYER)
v.LadleCraneVectorEnv(2)  # below the threshold: serial kernel only
assert numba.config.THREADING_LAYER == before, ("serial", numba.config.THREADING_LAYER)
v.LadleCraneVectorEnv(2, parallel_threshold=1, threading_layer=None)  # numba's own choice
assert numba.config.THREADING_LAYER == before, ("None", numba.config.THREADING_LAYER)
v.LadleCraneVectorEnv(2, parallel_threshold=1)
assert numba.config.THREADING_LAYER == "workqueue", numba.config.THREADING_LAYER
print("ok", before)
"""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["ok", "default"]


# ---- SB3 adapter -------------------------------------------------------------------------------------------------
sb3 = pytest.importorskip("stable_baselines3")


def _dummy(n, env_id="LadleCraneRandom-v0", **kw):
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: Monitor(gym.make(env_id, **kw)) for _ in range(n)])


@pytest.mark.parametrize("full_info", [False, True])
def test_sb3_adapter_matches_dummy_vec_env_over_monitored_single_envs(full_info):
    from agents.learning.sb3_vec_env import BatchedCraneVecEnv, make_batched_vec_env

    n = 5
    kw = dict(KW, episode_time_limit=3.0)
    env = make_batched_vec_env(n, seed=11, env_id="LadleCraneRandom-v0", env_kwargs=kw, full_info=full_info)
    ref = _dummy(n, **kw)
    assert isinstance(env, BatchedCraneVecEnv)
    assert ref.seed(11) == list(range(11, 11 + n))
    obs = env.reset()
    assert isinstance(obs, np.ndarray) and obs.shape == (n, OBS_SIZE)  # SB3: reset returns the obs only
    np.testing.assert_array_equal(obs, ref.reset())
    episodes = truncated_eps = 0
    for t in range(100):
        action = scripted_actions(obs, t)[:n]
        obs, rew, done, infos = env.step(action)
        obs_r, rew_r, done_r, infos_r = ref.step(action)
        np.testing.assert_array_equal(obs, obs_r)
        assert rew.dtype == rew_r.dtype == np.float32 and done.dtype == done_r.dtype
        np.testing.assert_array_equal(rew, rew_r)
        np.testing.assert_array_equal(done, done_r)
        assert isinstance(infos, list) and len(infos) == n
        for i, (info, info_r) in enumerate(zip(infos, infos_r)):
            if full_info:
                assert info.keys() == info_r.keys()
            else:
                assert {"TimeLimit.truncated"} <= set(info) <= set(info_r)
            for key, value in info.items():
                if key == "terminal_observation":
                    np.testing.assert_array_equal(value, info_r[key])
                elif key == "episode":
                    assert (value["r"], value["l"]) == (info_r[key]["r"], info_r[key]["l"])
                    assert value["t"] >= 0.0
                else:
                    assert value == info_r[key] and type(value) is type(info_r[key]), (t, i, key)
            if done[i]:
                assert {"terminal_observation", "episode", "is_success"} <= set(info)
                episodes += 1
                truncated_eps += info["TimeLimit.truncated"]
        if full_info:
            assert env.reset_infos == ref.reset_infos
    assert episodes >= 10 and 0 < truncated_eps < episodes
    # Monitor-style statistics are built in: "wrapped in Monitor" (hence in gym.Wrapper), in nothing else.
    assert env.env_is_wrapped(gym.Wrapper) == [True] * n
    assert env.env_is_wrapped(gym.wrappers.RecordVideo) == [False] * n


def test_sb3_adapter_seed_attrs_methods_and_wrappers():
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from agents.learning.sb3_vec_env import make_batched_vec_env

    env = make_batched_vec_env(3, env_id="LadleCraneRandom-v0")
    assert env.seed(4) == [4, 5, 6]
    obs_a = env.reset()
    env.seed(4)
    np.testing.assert_array_equal(env.reset(), obs_a)
    assert not np.array_equal(env.reset(), obs_a)  # no seed: the generators go on
    assert env.get_attr("max_speed") == [1.2] * 3 and env.get_attr("render_mode", indices=[1]) == [None]
    ropes = env.get_attr("episode_params")
    assert len({p.rope_length for p in ropes}) == 3
    assert env.env_method("get_wrapper_attr", "max_acceleration") == [0.5] * 3
    states = env.env_method("physical_state", indices=[2])
    assert states[0]["swing_angle"] == env.venv._batch.out[2, O_TH]
    assert env.env_is_wrapped(Monitor) == [True] * 3
    with pytest.raises(NotImplementedError):
        env.set_attr("max_speed", 2.0)
    with pytest.raises(NotImplementedError):
        env.env_method("step", 0)

    # VecMonitor over it reports the same episodes; VecNormalize normalises the terminal observation too.
    base = make_batched_vec_env(4, seed=0, env_kwargs=dict(episode_time_limit=1.0))
    with pytest.warns(UserWarning, match="Monitor"):
        mon = VecMonitor(base)
    norm = VecNormalize(mon, gamma=0.99)
    norm.reset()
    ends = 0
    for _ in range(25):
        obs, rew, done, infos = norm.step(np.full((4, 1), 0.3, dtype=np.float32))
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
        for info in infos:
            if "episode" in info:
                ends += 1
                assert info["episode"]["l"] == 10 and info["TimeLimit.truncated"]
                term = info["terminal_observation"]
                assert term.shape == (OBS_SIZE,) and np.abs(term).max() <= norm.clip_obs
    assert ends == 8


def test_threaded_kernel_leaves_torch_single_threaded():
    """numba's OpenMP layer would share libgomp with torch and undo torch.set_num_threads(1) (PPO then runs many
    times slower on 2 cores); the vector env selects numba's workqueue layer instead."""
    import numba
    import torch

    torch.set_num_threads(1)
    assert torch.get_num_threads() == 1
    vec = LadleCraneVectorEnv(16, parallel_threshold=1, adaptive_kernel=False)
    vec.reset(seed=0)
    vec.step(np.zeros((16, 1)))
    assert vec.kernel_in_use == "parallel"
    assert numba.threading_layer() == "workqueue"
    assert torch.get_num_threads() == 1


def test_ppo_learns_256_steps_on_the_batched_env():
    import torch
    from stable_baselines3 import PPO

    from agents.learning.sb3_vec_env import make_batched_vec_env

    torch.set_num_threads(1)
    env = make_batched_vec_env(4, seed=0, env_kwargs=dict(episode_time_limit=3.0))
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=2, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
    assert len(model.ep_info_buffer) >= 4 and all(ep["l"] == 30 for ep in model.ep_info_buffer)
    env.close()


def test_more_modes_than_the_chunked_kernel_holds_is_a_clear_error():
    from crane_env import CraneParams
    from crane_env.physics.lanes import MAX_MODES

    with pytest.raises(ValueError, match=rf"params.n_modes must be in \[1, {MAX_MODES}\].*got {MAX_MODES + 1}"):
        LadleCraneVectorEnv(2, params=CraneParams(n_modes=MAX_MODES + 1))
    env = crane_env.LadleCraneEnv(params=CraneParams(n_modes=MAX_MODES + 1))  # the single env takes any number
    env.reset(seed=0)
    assert np.isfinite(env.step(np.array([0.5]))[1])
