"""Batched forms of the per-env training wrappers (agents.learning.vec_wrappers.VecTargetMix,
VecFeedforwardResidual) against Monitor + TargetMix + FeedforwardResidual under DummyVecEnv: same observations,
rewards, dones, terminal observations, episode returns and composed actions for the same seeds, autoresets
included; and train.py --vec batched running the shipped recipe."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import crane_env  # noqa: F401  (registers the env ids)
from agents.learning import experiment
from agents.learning.hyperparams import ConfigError, default_hyperparams_file, read_hyperparams, wrapper_specs
from agents.learning.sb3_vec_env import make_batched_vec_env
from agents.learning.vec_wrappers import VecTargetMix

RECIPE = read_hyperparams(default_hyperparams_file("ppo"), "ppo", "LadleCrane-v0")
# Short episodes, so that every env resets a few times in the comparison.
ENV_KWARGS = {**RECIPE["env_kwargs"], "episode_time_limit": 3.0}


def _pair(n_envs: int, seed: int, env_kwargs=ENV_KWARGS, recipe=RECIPE):
    env_wrappers = wrapper_specs(recipe.get("env_wrapper"))
    vec_wrappers = wrapper_specs(recipe.get("vec_env_wrapper"), "vec_env_wrapper")
    dummy = experiment.make_vec("LadleCrane-v0", env_kwargs, n_envs, seed, "dummy", env_wrappers, vec_wrappers)
    batched = experiment.make_vec("LadleCrane-v0", env_kwargs, n_envs, seed, "batched", env_wrappers, vec_wrappers)
    return dummy, batched


def _assert_same_infos(a: dict, b: dict) -> None:
    for key in ("feedforward_action", "residual_action", "reward_residual", "reward_settle", "target",
                "trolley_position", "TimeLimit.truncated"):
        assert (key in a) == (key in b), key
        if key in a:
            np.testing.assert_allclose(a[key], b[key], rtol=1e-6, atol=1e-6, err_msg=key)
    assert ("terminal_observation" in a) == ("terminal_observation" in b)
    if "terminal_observation" in a:
        np.testing.assert_allclose(a["terminal_observation"], b["terminal_observation"], rtol=0, atol=1e-6)
    assert ("episode" in a) == ("episode" in b)
    if "episode" in a:
        assert a["episode"]["l"] == b["episode"]["l"]
        assert a["episode"]["r"] == pytest.approx(b["episode"]["r"], rel=1e-6, abs=1e-4)


def test_batched_target_mix_and_residual_match_the_per_env_wrappers_across_autoresets():
    n = 4
    dummy, batched = _pair(n, seed=11)
    assert dummy.observation_space == batched.observation_space
    assert dummy.action_space == batched.action_space
    o_d, o_b = dummy.reset(), batched.reset()
    np.testing.assert_array_equal(o_d, o_b)
    rng = np.random.default_rng(0)
    ends = 0
    rail_end_episodes = 0
    for _ in range(100):  # 3 s episodes of 30 steps: three autoresets per env
        u = rng.uniform(-1.5, 1.5, size=(n, 1)).astype(np.float32)  # beyond the range: clipped alike
        o_d, r_d, d_d, i_d = dummy.step(u)
        o_b, r_b, d_b, i_b = batched.step(u)
        np.testing.assert_allclose(o_b, o_d, rtol=0, atol=1e-6)
        np.testing.assert_allclose(r_b, r_d, rtol=1e-6, atol=1e-6)
        np.testing.assert_array_equal(d_b, d_d)
        for a, b in zip(i_d, i_b):
            _assert_same_infos(a, b)
        ends += int(d_d.sum())
        rail_end_episodes += sum(1 for info in i_d if "episode" in info and info["target"] == 26.25)
    assert ends == 3 * n
    assert rail_end_episodes >= 1  # TargetMix sent some episodes to the rail end (p = 0.25)
    dummy.close()
    batched.close()


def test_the_batched_target_mix_reads_its_seed_like_the_per_env_one():
    # Episode targets of the first resets: the rail end exactly where TargetMix's stream says so.
    seed, n = 3, 8
    venv = VecTargetMix(make_batched_vec_env(n, seed=seed, env_kwargs=ENV_KWARGS, adapter_resets=True), p_rail_end=0.5)
    venv.reset()
    targets = np.array(venv.get_attr("episode_target"))
    expected = [np.random.default_rng([seed + i, 0x7A16]).random() < 0.5 for i in range(n)]
    np.testing.assert_array_equal(targets == 26.25, expected)
    with pytest.raises(ValueError, match="adapter"):
        VecTargetMix(make_batched_vec_env(2, seed=0))


def test_batched_plan_takes_the_shipped_recipe_and_refuses_a_wrapper_without_equivalent(tmp_path):
    plan = experiment.plan_run(vec="batched", run_dir=tmp_path / "b", timesteps=64, progress=False, verbose=0)
    chain, resets = experiment.batched_wrappers(plan.env_wrappers, plan.vec_env_wrappers)
    assert [p.rsplit(".", 1)[1] for p, _ in chain] == ["VecTargetMix", "VecFeedforwardResidual", "SettleReward"]
    assert resets
    with pytest.raises(ConfigError, match="TimeAwareObservation"):
        experiment.plan_run(vec="batched", run_dir=tmp_path / "c", timesteps=64,
                            params={"env_wrapper": "gymnasium.wrappers.TimeAwareObservation"})
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()


@pytest.mark.parametrize("env_id", ["LadleCrane-v0", "LadleCraneField-v0"])
def test_adapter_resets_give_what_the_same_step_autoreset_gives(env_id):
    n, kw = 3, {"episode_time_limit": 2.0}
    same_step = make_batched_vec_env(n, seed=5, env_id=env_id, env_kwargs=kw, full_info=True)
    adapter = make_batched_vec_env(n, seed=5, env_id=env_id, env_kwargs=kw, full_info=True, adapter_resets=True)
    assert adapter.adapter_resets and not same_step.adapter_resets
    np.testing.assert_array_equal(same_step.reset(), adapter.reset())
    rng = np.random.default_rng(2)
    ends = 0
    for _ in range(50):
        u = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        o1, r1, d1, i1 = same_step.step(u)
        o2, r2, d2, i2 = adapter.step(u)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for a, b in zip(i1, i2):
            assert a.keys() == b.keys()
            for key in a:
                if key == "episode":
                    assert (a[key]["r"], a[key]["l"]) == (b[key]["r"], b[key]["l"])
                else:
                    np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        for a, b in zip(same_step.reset_infos, adapter.reset_infos):
            assert a.keys() == b.keys()
            for key in a:
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        ends += int(d1.sum())
    assert ends >= 2 * n


def test_every_recipe_plans_with_the_batched_env(tmp_path):
    """Issue 12: ``train.py --vec batched`` runs every recipe of agents/hyperparams (each env section of each file:
    its per-env wrappers have batched equivalents), without writing anything."""
    import yaml

    root = Path(__file__).resolve().parents[1] / "agents" / "hyperparams"
    planned = 0
    for path in sorted(root.glob("*.yml")):
        algo = path.stem.split("_")[0]
        sections = yaml.safe_load(path.read_text())
        for env_id in (k for k in sections if k != "default" and k.endswith("-v0")):
            plan = experiment.plan_run(algo=algo, env=env_id, hyperparams=str(path), vec="batched", timesteps=64,
                                       run_dir=tmp_path / f"{path.stem}_{env_id}", progress=False, verbose=0)
            experiment.batched_wrappers(plan.env_wrappers, plan.vec_env_wrappers)
            planned += 1
    assert planned >= len(list(root.glob("*.yml")))
    assert not any(tmp_path.iterdir())
