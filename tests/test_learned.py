"""agents.learning.policy: load_policy on shipped names, run folders and model files; errors naming the file; the
shipped policies as one self-describing file; predict(obs) without state; the training-time wrappers
(agents.learning.vec_wrappers); the shipped PPO policy acting in LadleCrane-v0."""

from __future__ import annotations

import json
import math
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import crane_env  # noqa: F401
from agents.learning.features import fine_features
from agents.learning.hyperparams import default_hyperparams_file, read_hyperparams
from agents.learning.policy import SHIPPED, load_policy, policies_dir, resolve_policy_files
from agents.learning.policy_file import ENTRY, ObservationNormalizer, read_entry

ROOT = Path(__file__).resolve().parents[1]
SHIPPED_PPO = ROOT / "agents" / "policies" / "ppo.zip"
SHIPPED_DIRECT = ROOT / "agents" / "policies" / "ppo_direct.zip"
RANDOM = {"rope_length_range": (3.0, 12.0), "target_range": (8.0, 26.25), "initial_swing_range": (-0.05, 0.05)}


def _json(obj):
    return json.loads(json.dumps(obj))


def test_import_agents_and_learned_module_do_not_import_torch():
    code = ("import sys, agents, agents.learning.policy, agents.learning.features, agents.learning.wrappers; "
            "bad = [m for m in ('torch', 'stable_baselines3') if m in sys.modules]; "
            "print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_wrappers_are_plain_top_level_classes():
    from agents.learning import vec_wrappers, wrappers

    for module, name in ((vec_wrappers, "FineFeatures"), (vec_wrappers, "SettleReward"), (wrappers, "TargetMix")):
        cls = getattr(module, name)
        assert cls.__qualname__ == name and cls.__module__ == module.__name__


def test_shipped_policy_folder_is_the_package_folder():
    assert policies_dir().resolve() == (ROOT / "agents" / "policies").resolve()


def test_missing_model_file_raises_file_not_found_naming_it(tmp_path):
    missing = tmp_path / "nothing_here.zip"
    with pytest.raises(FileNotFoundError, match="nothing_here.zip"):
        load_policy(missing)
    empty_run = tmp_path / "empty_run"
    empty_run.mkdir()
    with pytest.raises(FileNotFoundError, match="model.zip"):
        load_policy(empty_run)


def test_shipped_lists_what_ships():
    assert SHIPPED == ("ppo", "ppo_direct", "ppo_field", "sac")
    assert sorted(p.name for p in policies_dir().iterdir() if not p.name.startswith(".")) == \
        ["ppo.zip", "ppo_direct.zip", "ppo_field.zip", "sac.zip"]  # one self-describing file each


def test_sac_is_the_shipped_field_sac_also_by_its_alias():
    sac = load_policy("sac")
    assert sac.algo == "sac" and sac.path.samefile(policies_dir() / "sac.zip") and sac.env_id == "LadleCraneField-v0"
    assert resolve_policy_files("sac_field")[0].samefile(policies_dir() / "sac.zip")


def test_unshipped_name_raises_file_not_found_naming_the_file():
    name = "td3"
    if (policies_dir() / f"{name}.zip").exists():
        pytest.fail("a TD3 policy is shipped now: update this test to check a missing shipped name another way")
    with pytest.raises(FileNotFoundError, match=r"policies[/\\]td3\.zip"):
        load_policy(name)


@pytest.fixture(scope="module")
def shipped_copy(tmp_path_factory):
    """A copy of the shipped PPO file, on its own, to damage."""
    d = tmp_path_factory.mktemp("shipped")
    shutil.copyfile(SHIPPED_PPO, d / "ppo.zip")
    return d


def _without_entry(src: Path, dst: Path) -> Path:
    """``src`` as a bare SB3 model file: every entry but ladlecrane.json."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            if info.filename != ENTRY:
                zout.writestr(info, zin.read(info.filename))
    return dst


def _write_vecnormalize_pkl(normalizer: ObservationNormalizer, path: Path) -> None:
    """A pickled VecNormalize holding ``normalizer``'s statistics (as train.py's runs save them)."""
    from stable_baselines3.common.vec_env import VecNormalize

    vn = VecNormalize(_dummy_vec(), norm_reward=False, clip_obs=normalizer.clip_obs, epsilon=normalizer.epsilon)
    vn.obs_rms.mean, vn.obs_rms.var = normalizer.mean.copy(), normalizer.var.copy()
    vn.save(str(path))


def test_corrupt_model_zip_raises_value_error_naming_it(shipped_copy, tmp_path):
    bad = tmp_path / "broken.zip"
    data = (shipped_copy / "ppo.zip").read_bytes()
    bad.write_bytes(data[: len(data) // 2])  # truncated: not a readable zip any more
    with pytest.raises(ValueError, match="broken.zip"):
        load_policy(bad, algo="ppo")
    garbage = tmp_path / "garbage.zip"
    garbage.write_bytes(b"this is not a zip file at all" * 10)
    with pytest.raises(ValueError, match="garbage.zip"):
        load_policy(garbage, algo="ppo")


def test_corrupt_vecnormalize_pkl_raises_value_error_naming_it(shipped_copy, tmp_path):
    _without_entry(shipped_copy / "ppo.zip", tmp_path / "ppo.zip")  # a bare model file: the .pkl beside it counts
    (tmp_path / "ppo_vecnormalize.pkl").write_bytes(b"\x80\x04not a pickle")
    with pytest.raises(ValueError, match="ppo_vecnormalize.pkl"):
        load_policy(tmp_path / "ppo.zip")
    # A valid pickle of something else is refused too.
    (tmp_path / "ppo_vecnormalize.pkl").write_bytes(pickle.dumps({"not": "statistics"}))
    with pytest.raises(ValueError, match="ppo_vecnormalize.pkl"):
        load_policy(tmp_path / "ppo.zip")


def test_vecnormalize_is_found_beside_a_bare_model_and_applied(shipped_copy, tmp_path):
    # A model file without the entry (a train.py run's) takes the .pkl beside it: the same statistics give the
    # same actions as the self-describing file.
    metadata, normalizer = read_entry(shipped_copy / "ppo.zip")
    bare = _without_entry(shipped_copy / "ppo.zip", tmp_path / "ppo.zip")
    _write_vecnormalize_pkl(normalizer, tmp_path / "ppo_vecnormalize.pkl")
    (tmp_path / "ppo.json").write_text(json.dumps(metadata))
    zip_path, pkl = resolve_policy_files(bare)
    assert pkl == tmp_path / "ppo_vecnormalize.pkl"
    from_pkl, shipped = load_policy(bare), load_policy("ppo")
    assert from_pkl.vecnormalize_path == pkl and shipped.vecnormalize_path is None
    obs = np.stack([gym.make("LadleCrane-v0", **RANDOM).reset(seed=s)[0] for s in range(8)])
    np.testing.assert_array_equal(from_pkl.predict(obs)[0], shipped.predict(obs)[0])
    # the direct policy: raw observation -> fine features -> statistics -> network
    policy = load_policy("ppo_direct")
    assert policy.residual is None and policy.path.samefile(SHIPPED_DIRECT)
    env = gym.make("LadleCrane-v0")
    obs, _ = env.reset(seed=0)
    norm = policy.normalize_obs(obs)
    assert norm.dtype == np.float32 and norm.shape == policy.observation_space.shape == (13,)
    assert not np.allclose(norm[:9], obs)  # the statistics really are applied
    # The prediction is the network's on the normalised observation, not on the raw one.
    a_policy, state = policy.predict(obs)
    a_net, _ = policy.model.predict(norm, deterministic=True)
    np.testing.assert_array_equal(a_policy, a_net)
    assert state is None


def test_observation_normalizer_is_vecnormalize_bit_for_bit(tmp_path):
    from stable_baselines3.common.vec_env import VecNormalize

    _, normalizer = read_entry(SHIPPED_DIRECT)
    _write_vecnormalize_pkl(normalizer, tmp_path / "vn.pkl")
    vn = VecNormalize.load(str(tmp_path / "vn.pkl"), _dummy_vec())
    obs = fine_features(np.random.default_rng(0).normal(scale=3.0, size=(256, 9)).astype(np.float32))
    obs[0, 0] = 1e4  # clipped
    np.testing.assert_array_equal(normalizer(obs), vn.normalize_obs(obs))
    assert normalizer(obs).dtype == np.float32


def test_a_shipped_policy_is_one_self_describing_file_that_unpickles_nothing_of_ours(shipped_copy, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("load_policy unpickled a file of ours")

    monkeypatch.setattr(pickle, "load", refuse)
    alone = load_policy(shipped_copy / "ppo.zip")  # copied on its own
    assert alone.vecnormalize_path is None and alone.normalizer is not None
    assert alone.metadata["name"] == "ppo" and alone.residual is not None
    monkeypatch.undo()
    obs = np.stack([gym.make("LadleCrane-v0", **RANDOM).reset(seed=s)[0] for s in range(8)])
    np.testing.assert_array_equal(alone.predict(obs)[0], load_policy("ppo").predict(obs)[0])


def test_a_bare_model_without_companion_files_names_them(shipped_copy, tmp_path):
    bare = _without_entry(shipped_copy / "ppo.zip", tmp_path / "ppo.zip")
    with pytest.raises(ValueError, match=r"vecnormalize\.pkl.*config\.yml"):
        load_policy(bare)


def test_residual_policy_adds_its_network_output_to_the_feedforward(shipped_copy):
    from agents.learning.residual_policy import ResidualPredictor

    policy = load_policy(shipped_copy / "ppo.zip")
    assert policy.residual is not None and policy.observation_space.shape == (17,)
    with pytest.raises(ValueError, match="network inputs"):
        policy.normalize_obs(np.zeros(9, np.float32))
    env = gym.make("LadleCrane-v0", rope_length_range=(3.0, 12.0), initial_swing_range=(-0.05, 0.05))
    obs, _ = env.reset(seed=4)
    ref = ResidualPredictor.for_wrapper(policy.residual_kwargs)
    state = None
    for k in range(30):
        action, new_state = policy.predict(obs, state, episode_start=np.array([k == 0]))
        u_ff, inputs, ref_state = ref.inputs(obs, state, np.array([k == 0]))
        np.testing.assert_array_equal(new_state, ref_state)
        u_rl, _ = policy.model.predict(policy.normalizer(inputs), deterministic=True)
        np.testing.assert_allclose(action, ref.action(u_ff, u_rl.reshape(-1)), rtol=0, atol=1e-7)
        state = new_state
        obs, *_ = env.step(action)


def test_shipped_ppo_loads_with_metadata_and_acts_in_the_default_env():
    policy = load_policy("ppo")
    assert policy.algo == "ppo"
    assert policy.path == SHIPPED_PPO.resolve() or policy.path.samefile(SHIPPED_PPO)
    meta = policy.metadata  # from the file's ladlecrane.json entry
    assert meta == read_entry(SHIPPED_PPO)[0]
    assert policy.env_kwargs == meta["env_kwargs"]
    for key in ("command", "seed", "timesteps", "env_kwargs"):
        assert key in meta
    assert "train.py" in " ".join(meta["command"])
    assert policy.dynamics_kwargs == {}  # trained in the default dynamics
    # agents/hyperparams/ppo.yml is the recipe it was trained with (python train.py --algo ppo --seed 7)
    recipe = read_hyperparams(default_hyperparams_file("ppo"), "ppo", "LadleCrane-v0")
    assert _json(recipe) == {**meta["hyperparams"], "n_timesteps": recipe["n_timesteps"]}
    assert recipe["n_timesteps"] == meta["hyperparams"]["n_timesteps"] and meta["seed"] == 7

    # The nominal move over the env's 90 s limit, not stopping on delivery (evaluate.py's setting, at the env's
    # default physics step).
    env = gym.make("LadleCrane-v0", terminate_on_delivery=False)
    obs, info = env.reset(seed=0)
    target = info["target"]
    positions, swings = [], []
    state = None
    for k in range(900):
        action, state = policy.predict(obs, state, episode_start=np.array([k == 0]), deterministic=True)
        assert state.shape == (1, 3)  # the feed-forward's plan: [steps, planned distance, rope length]
        assert action.shape == (1,) and np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1.0)
        obs, _, terminated, truncated, info = env.step(action)
        positions.append(info["trolley_position"])
        swings.append(info["swing_angle"])
        if terminated or truncated:
            break
    assert len(positions) == 900
    # The targets, at the env's default physics step (evaluate.py measures them at 0.002 s): at least
    # 5 times less residual swing (RMS over the last 5 s) than the paper's 1.2 m/s trapezoid (0.2845 deg), and
    # within 0.02 m of the target for good no later than the trapezoid (24.59 s).
    positions = np.array(positions)
    assert abs(positions[-1] - target) < 0.02
    residual = math.degrees(math.sqrt(np.mean(np.square(swings[-50:]))))
    assert residual < 0.2845 / 5
    outside = np.flatnonzero(np.abs(positions - target) > 0.02)
    transfer = 0.1 * (outside[-1] + 2) if outside.size else 0.1
    assert transfer <= 24.59, transfer


def test_direct_ppo_is_shipped_beside_it_for_comparison():
    policy = load_policy("ppo_direct")
    assert policy.residual is None and policy.feature_kwargs is not None
    meta = policy.metadata
    assert meta["name"] == "ppo_direct" and "ppo_direct.yml" in meta["hyperparams_file"]
    # the recipe file it names is the recipe it was trained with
    recipe = read_hyperparams(ROOT / meta["hyperparams_file"], "ppo", "LadleCrane-v0")
    assert _json(recipe) == {**meta["hyperparams"], "n_timesteps": recipe["n_timesteps"]}
    assert recipe["n_timesteps"] == meta["hyperparams"]["n_timesteps"]
    env = gym.make("LadleCrane-v0", terminate_on_delivery=False)
    obs, info = env.reset(seed=0)
    for _ in range(900):
        obs, _, _, truncated, info = env.step(policy.predict(obs)[0])
    assert truncated and abs(info["trolley_position"] - info["target"]) < 0.02


def test_predict_accepts_a_batch_of_observations():
    policy = load_policy("ppo")
    env = gym.make("LadleCrane-v0")
    obs = np.stack([env.reset(seed=s)[0] for s in range(3)])
    actions, _ = policy.predict(obs)
    assert actions.shape == (3, 1)
    single, _ = policy.predict(obs[1])
    np.testing.assert_allclose(actions[1], single, rtol=0, atol=1e-6)


def _plain_loop(policy, env, episodes: int, pass_state: bool):
    """Actions and deliveries of consecutive episodes of ``env``: ``predict(obs)`` alone, or SB3's way."""
    actions, delivered = [], []
    for ep in range(episodes):
        obs, info = env.reset(seed=ep)
        state = None
        for k in range(900):  # the env's 90 s limit
            if pass_state:
                action, state = policy.predict(obs, state, episode_start=np.array([k == 0]))
            else:
                action, _ = policy.predict(obs)
            actions.append(action)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        delivered.append(bool(info["delivered"]))
    return np.array(actions), delivered


def test_a_plain_predict_loop_delivers_consecutive_episodes_as_the_loop_passing_state():
    # The most common SB3 usage: the policy keeps its plan itself and sees the new episode in the observation
    # (the trolley back at the start; under randomisation a new target or rope too).
    for kwargs in ({}, RANDOM):
        env = gym.make("LadleCrane-v0", **kwargs)
        plain, delivered = _plain_loop(load_policy("ppo"), env, 2, pass_state=False)
        sb3_way, delivered_sb3 = _plain_loop(load_policy("ppo"), env, 2, pass_state=True)
        assert delivered == delivered_sb3 == [True, True]
        np.testing.assert_array_equal(plain, sb3_way)


def test_reset_starts_a_new_plan_where_the_observation_cannot_tell():
    policy = load_policy("ppo")
    env = gym.make("LadleCrane-v0")
    obs, _ = env.reset(seed=0)
    first = [policy.predict(obs)[0] for _ in range(3)]  # the same observation three times: one plan, 3 steps in
    policy.reset()
    again, state = policy.predict(obs)
    np.testing.assert_array_equal(again, first[0])
    assert state[0, 0] == 1.0  # one step into a new plan
    # The caller's state is used as given (SB3's way) and leaves the kept plan alone.
    _, passed = policy.predict(obs, state)
    assert passed[0, 0] == 2.0
    assert policy.predict(obs)[1][0, 0] == 2.0


# ---------------------------------------------------------------------------------------------------------------
def _dummy_vec(**env_kwargs):
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: gym.make("LadleCrane-v0", **env_kwargs)])


def test_settle_reward_adds_its_documented_term():
    from agents.learning.vec_wrappers import SettleReward

    plain = _dummy_vec()
    shaped = SettleReward(_dummy_vec(), arrive_weight=0.7, swing_weight=0.3, distance_scale=5.0, position_scale=0.2,
                           swing_scale=0.02, settle_bonus=0.0)
    plain.seed(3)
    shaped.seed(3)
    plain.reset()
    shaped.reset()
    rng = np.random.default_rng(0)
    swing_terms = []
    for _ in range(30):
        a = rng.uniform(-1, 1, (1, 1)).astype(np.float32)
        _, r0, _, _ = plain.step(a)
        _, r1, _, infos = shaped.step(a)
        info = infos[0]
        lp = info["pendulum_length"]
        th_a = -math.atan(info["trolley_acceleration"] / 9.81)  # the still-hanging angle under acceleration
        amp = lp * math.sqrt((info["swing_angle"] - th_a) ** 2 + info["swing_rate"] ** 2 * lp / 9.81)
        err = abs(info["target"] - info["trolley_position"])
        expected = -0.1 * (0.7 * (err / 5.0 + 1 - math.exp(-err / 0.2)) + 0.3 * 2 * (math.sqrt(1 + amp / 0.02) - 1))
        assert info["reward_settle"] == pytest.approx(expected, rel=1e-12)
        assert r1[0] == pytest.approx(r0[0] + expected, rel=1e-5, abs=1e-6)
        swing_terms.append(0.3 * 2 * (math.sqrt(1 + amp / 0.02) - 1))
    assert max(swing_terms) > 1e-3  # the swing part was exercised, not only the position part


def test_settle_reward_swing_speed_scale_prices_swing_only_near_rest():
    from agents.learning.vec_wrappers import SettleReward

    everywhere = SettleReward(_dummy_vec(), settle_bonus=0.0, arrive_weight=0.0)
    at_rest = SettleReward(_dummy_vec(), settle_bonus=0.0, arrive_weight=0.0, swing_speed_scale=0.1)
    info = {"pendulum_length": 5.7, "swing_angle": 0.02, "swing_rate": 0.0, "trolley_acceleration": 0.0,
            "trolley_position": 20.0, "target": 26.25}
    for v in (0.0, -0.05, 0.6):
        info["trolley_velocity"] = v
        assert at_rest.term(info, 0.1) == pytest.approx(math.exp(-abs(v) / 0.1) * everywhere.term(info, 0.1))
    assert everywhere.term(info, 0.1) < 0.0
    with pytest.raises(ValueError, match="swing_speed_scale"):
        SettleReward(_dummy_vec(), swing_speed_scale=0.0)


def test_settle_reward_rejects_bad_weights():
    from agents.learning.vec_wrappers import SettleReward

    with pytest.raises(ValueError, match="swing_scale"):
        SettleReward(_dummy_vec(), swing_scale=0.0)
    with pytest.raises(ValueError, match="arrive_weight"):
        SettleReward(_dummy_vec(), arrive_weight=-1.0)


def test_settle_reward_pays_the_bonus_only_while_settled_at_the_target():
    from agents.learning.vec_wrappers import SettleReward

    # Start on the target, at rest: settled from the first step; a push then unsettles it.
    shaped = SettleReward(_dummy_vec(target=2.25, terminate_on_delivery=False), settle_bonus=3.0)
    shaped.reset()
    _, _, _, infos = shaped.step(np.zeros((1, 1), dtype=np.float32))
    assert infos[0]["reward_settle"] == pytest.approx(0.1 * 3.0, abs=1e-9)
    for _ in range(5):
        _, _, _, infos = shaped.step(np.ones((1, 1), dtype=np.float32))
    assert abs(infos[0]["trolley_velocity"]) > 0.02
    assert infos[0]["reward_settle"] < 0.0


def test_fine_features_resolve_centimetres():
    obs = np.zeros(9, np.float32)
    obs[0] = 0.002  # 2 cm from the target (obs[0] is the target error / 10 m)
    obs[2] = 0.01  # 1 % of v_max
    obs[3], obs[4], obs[8] = 0.01, -0.02, 0.57  # 1 mrad, -2 mrad/s, 5.7 m rope
    f = fine_features(obs)
    assert f.shape == (13,) and f.dtype == np.float32
    np.testing.assert_array_equal(f[:9], obs)
    np.testing.assert_allclose(f[9:], np.tanh([0.02 / 0.25, 0.01 / 0.1, 0.0057 / 0.02, -0.0114 / 0.02]), rtol=1e-5)
    mirrored = obs.copy()
    mirrored[[0, 2, 3, 4]] *= -1  # the mirror image: every feature changes sign
    batch = fine_features(np.stack([obs, mirrored]))
    np.testing.assert_allclose(batch[1, 9:], -f[9:], rtol=1e-6)


def test_fine_features_wrapper_transforms_observations_and_terminal_observations():
    from agents.learning.vec_wrappers import FineFeatures

    with pytest.raises(ValueError, match="offset_scale"):
        FineFeatures(_dummy_vec(), offset_scale=0.0)
    with pytest.raises(ValueError, match="allowed"):
        FineFeatures(_dummy_vec(), size_scale=1.0)

    venv = FineFeatures(_dummy_vec(episode_time_limit=0.3))
    assert venv.observation_space.shape == (13,)
    obs = venv.reset()
    assert obs.shape == (1, 13)
    np.testing.assert_allclose(obs[0, 9:], fine_features(obs[0, :9])[9:], rtol=1e-6)
    for _ in range(3):
        obs, _, dones, infos = venv.step(np.ones((1, 1), np.float32))
    assert dones[0] and infos[0]["terminal_observation"].shape == (13,)


@pytest.mark.parametrize("name", ["ppo_field", "sac"])
def test_the_field_policies_act_in_a_plain_predict_loop(name):
    """agents/policies/ppo_field.zip and sac.zip (issue 12: gated residuals on zv_fast_lqg,
    docs/training.md) load by name, bind to LadleCraneField-v0 and act in a plain predict(obs) loop with commands
    in range."""
    env = gym.make("LadleCraneField-v0")
    policy = load_policy(name)
    policy.bind(env)
    obs, _ = env.reset(seed=123)
    actions = []
    for _ in range(30):
        action, _ = policy.predict(obs, deterministic=True)
        actions.append(np.asarray(action, dtype=float).ravel())
        obs, _, terminated, truncated, _ = env.step(action)
        assert not (terminated or truncated)
    actions = np.array(actions)
    assert np.all(np.isfinite(actions)) and np.all(np.abs(actions) <= 1.0)
    assert np.abs(actions).max() > 0.05  # it moves the crane
    env.close()


def test_a_policy_refuses_an_env_that_observes_another_layout():
    """The field candidate observes LadleCraneField-v0's quantities; bound to (or checked against) LadleCrane-v0,
    whose observation has the same length but other quantities, it says so instead of acting on it."""
    from crane_env.envs.spec import DEFAULT_OBSERVED, FIELD_OBSERVED

    policy = load_policy("ppo_field")
    assert policy.observed == tuple(FIELD_OBSERVED)
    ideal = gym.make("LadleCrane-v0")
    assert len(DEFAULT_OBSERVED) == len(FIELD_OBSERVED)  # a plain predict(obs) could not tell them apart
    with pytest.raises(ValueError, match="trained on observations .* the env observes"):
        policy.check_env(ideal)
    with pytest.raises(ValueError, match="midspan_deflection|trained on observations"):
        policy.bind(ideal)
    policy.check_env(gym.make("LadleCraneField-v0"))  # its own env: fine
    assert load_policy("ppo").observed == tuple(DEFAULT_OBSERVED)
    ideal.close()


def test_the_field_policy_on_the_ideal_nominal_move_is_within_5_percent_of_zv_fast_lqr():
    """Issue 12's target on the ideal crane (examples/field_policy_on_the_ideal_crane.py): the shipped field
    policy, on LadleCrane-v0 with the field sensor set, is done within 5 % of zv_fast_lqr's done time with less
    than 0.01 deg of residual swing."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "examples" / "field_policy_on_the_ideal_crane.py"
    spec = importlib.util.spec_from_file_location("field_policy_on_the_ideal_crane", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    results = module.nominal_runs()
    lqr, policy = results["zv_fast_lqr"], results["ppo_field"]
    assert lqr.done and policy.done
    assert policy.done_time <= 1.05 * lqr.done_time
    assert policy.residual_swing_deg < 0.01


def test_ppo_bound_to_the_field_env_is_the_field_ppo_and_unbound_the_ideal_one():
    """load_policy("ppo") is the ideal crane's PPO (unbound, or bound to LadleCrane-v0) and, bound to an env that
    observes the field crane's quantities, the shipped field PPO: the same actions as load_policy("ppo_field")."""
    from crane_env.envs.spec import DEFAULT_OBSERVED, FIELD_OBSERVED

    policy = load_policy("ppo")
    assert policy.path.samefile(SHIPPED_PPO) and policy.observed == tuple(DEFAULT_OBSERVED)
    assert policy.variants == ("ppo", "ppo_field") and load_policy("ppo_field").variants == ()
    field = gym.make("LadleCraneField-v0")
    policy.bind(field)
    assert policy.path.samefile(policies_dir() / "ppo_field.zip") and policy.observed == tuple(FIELD_OBSERVED)
    twin = load_policy("ppo_field").bind(field)
    obs, _ = field.reset(seed=11)
    for _ in range(20):
        a, _ = policy.predict(obs)
        np.testing.assert_array_equal(a, twin.predict(obs)[0])
        obs, *_ = field.step(a)
    ideal = gym.make("LadleCrane-v0")
    policy.bind(ideal)  # back to the ideal crane's PPO
    assert policy.path.samefile(SHIPPED_PPO) and policy.residual is not None and policy.rival is None
    reference = load_policy("ppo")
    obs, _ = ideal.reset(seed=2)
    for _ in range(5):
        a, _ = policy.predict(obs)
        np.testing.assert_array_equal(a, reference.predict(obs)[0])
        obs, *_ = ideal.step(a)
    field.close()
    ideal.close()


def test_the_field_suite_runs_ppo_as_the_field_ppo_once():
    """On the field suite, "ppo" runs as its field member under its own name, and "ppo_field" (the same model) is
    left out with a note; on the ideal suite "ppo" is the ideal PPO and the field policies are left out."""
    from agents.evaluation import suite_report as sr
    from agents.evaluation import suites
    from agents.evaluation.entries import learned_entries
    from agents.learning import policy as learning

    entries = learned_entries("ppo,ppo_field,sac", learning)
    skipped: list = []
    names = [n for n, _, _ in sr.controller_factories("none", entries, suites.get_suite("field"), skipped)]
    assert names == ["ppo", "sac"] and skipped == [("ppo_field", "the same model as 'ppo' on this suite")]
    skipped = []
    names = [n for n, _, _ in sr.controller_factories("none", learned_entries("ppo,ppo_field,sac", learning),
                                                      suites.get_suite("ideal"), skipped)]
    assert names == ["ppo"] and [n for n, _ in skipped] == ["ppo_field", "sac"]


def test_the_ideal_evaluation_leaves_out_the_field_policies():
    """evaluate.py's LadleCrane-v0 evaluation runs the shipped policies that observe LadleCrane-v0's quantities
    ("ppo" as the ideal PPO) and names the field ones it leaves out (a field policy fed LadleCrane-v0's
    observation would act on the wrong quantities without an error)."""
    from agents.evaluation.entries import learned_entries, runnable_on
    from agents.learning import policy as learning
    from crane_env.envs.spec import FIELD_OBSERVED

    entries = learned_entries("shipped", learning)
    kept, skipped = runnable_on(entries)
    assert [e.name for e in kept] == ["ppo", "ppo_direct"]
    assert [n for n, _ in skipped] == ["ppo_field", "sac"] and "midspan_deflection" not in skipped[0][1]
    kept, skipped = runnable_on(entries, FIELD_OBSERVED)
    assert [e.name for e in kept] == ["ppo", "ppo_field", "sac"] and [n for n, _ in skipped] == ["ppo_direct"]
