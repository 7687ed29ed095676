"""train.py: short PPO and SAC runs (DummyVecEnv and the batched env), the run folder, save/load round trip,
--resume, interruption (a KeyboardInterrupt and a real SIGINT), hyperparameter files and overrides."""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback

import crane_env  # noqa: F401
from agents.learning.policy import fine_features, load_policy

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("train_script", ROOT / "train.py")
train = importlib.util.module_from_spec(spec)
spec.loader.exec_module(train)

# Tiny networks and rollouts: a few hundred steps in a few seconds.
PPO_FAST = ["-p", "n_steps=64", "batch_size=64", "n_epochs=2",
            "policy_kwargs=dict(net_arch=[16, 16], log_std_init=-1.0)"]
SAC_FAST = ["-p", "learning_starts=64", "batch_size=32", "buffer_size=2000",
            "policy_kwargs=dict(net_arch=[16, 16])"]
COMMON = ["--no-progress", "--verbose", "0", "--eval-episodes", "1"]
SHORT_EPISODES = ["--env-kwargs", "episode_time_limit=8.0"]


class Capture(BaseCallback):
    """Keeps the model (and its VecNormalize) at the end of training."""

    def __init__(self):
        super().__init__()
        self.model_ref = None

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        self.model_ref = self.model


class RaiseAt(BaseCallback):
    """Raises KeyboardInterrupt at the n-th env step (as a Ctrl-C arriving mid-rollout would)."""

    def __init__(self, n_calls: int):
        super().__init__()
        self.at = n_calls

    def _on_step(self) -> bool:
        if self.n_calls == self.at:
            raise KeyboardInterrupt
        return True


class SigintAt(BaseCallback):
    """Sends this process a real SIGINT at the n-th env step."""

    def __init__(self, n_calls: int):
        super().__init__()
        self.at = n_calls

    def _on_step(self) -> bool:
        if self.n_calls == self.at:
            os.kill(os.getpid(), signal.SIGINT)
        return True


def _raw_obs(n_episodes: int = 2, steps: int = 40):
    env = gym.make("LadleCrane-v0")
    out = []
    rng = np.random.default_rng(1)
    for ep in range(n_episodes):
        obs, _ = env.reset(seed=ep)
        for _ in range(steps):
            out.append(obs)
            obs, *_ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
    return np.array(out, dtype=np.float32)


def _scalar_tags(run_dir: Path) -> dict[str, list]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tb_runs = sorted((run_dir / "tb").iterdir())
    assert len(tb_runs) == 1, tb_runs
    tags: dict[str, list] = {}
    for events in sorted(tb_runs[0].glob("events.*")):
        ea = EventAccumulator(str(events))
        ea.Reload()
        for tag in ea.Tags()["scalars"]:
            tags.setdefault(tag, []).extend(e.step for e in ea.Scalars(tag))
    return tags


# ---------------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("runs") / "ppo_smoke"
    cap = Capture()
    rc = train.main(["--algo", "ppo", "--timesteps", "256", "--n-envs", "2", "--seed", "3", "--run-dir", str(run),
                     "--eval-freq", "128", "--checkpoint-freq", "128", *COMMON, *PPO_FAST, *SHORT_EPISODES],
                    extra_callbacks=[cap])
    assert rc == 0
    return run, cap.model_ref


def test_ppo_run_folder_holds_model_normalisation_config_command_and_logs(ppo_run):
    run, model = ppo_run
    for name in ("model.zip", "vecnormalize.pkl", "best_model.zip", "best_model_vecnormalize.pkl", "config.yml",
                 "hyperparams.yml", "command.txt", "evaluations.npz"):
        assert (run / name).is_file(), name
    assert sorted(p.name for p in (run / "checkpoints").glob("*.zip")) == ["model_128_steps.zip",
                                                                           "model_256_steps.zip"]
    assert (run / "checkpoints" / "model_128_steps_vecnormalize.pkl").is_file()
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["algo"] == "ppo" and cfg["env_id"] == "LadleCrane-v0" and cfg["seed"] == 3
    assert cfg["n_envs"] == 2 and cfg["n_timesteps"] == 256 and cfg["num_timesteps"] == 256
    assert cfg["status"] == "completed"
    assert cfg["env_kwargs"]["episode_time_limit"] == 8.0  # the command line merged over the file's env_kwargs
    assert cfg["env_kwargs"]["rope_length_range"] == [3.0, 12.0]
    assert cfg["hyperparams"]["n_steps"] == 64
    for dist in ("stable-baselines3", "torch", "gymnasium", "numpy"):
        assert dist in cfg["versions"]
    assert "--seed 3" in (run / "command.txt").read_text()
    assert model.num_timesteps == 256
    tags = _scalar_tags(run)
    for tag in ("physics/peak_swing_deg", "physics/residual_swing_deg", "physics/peak_dynamic_deflection_mm",
                "physics/rms_cabin_acceleration", "physics/delivered_rate", "reward_terms/swing",
                "reward_terms/settle", "rollout/ep_rew_mean", "eval/mean_reward"):
        assert tag in tags, tag


def test_hyperparams_yml_of_a_run_repeats_it(ppo_run):
    run, _ = ppo_run
    hp = train.read_hyperparams(run / "hyperparams.yml", "ppo", "LadleCrane-v0")
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert hp == cfg["hyperparams"]


def test_load_policy_on_the_run_folder_predicts_what_the_trained_model_does_on_raw_obs(ppo_run):
    run, model = ppo_run
    vn = model.get_vec_normalize_env()
    assert vn is not None
    obs = _raw_obs()
    # The recipe is a residual on the zv_fast feed-forward (FeedforwardResidual): the network sees the raw
    # observation, fine_features and the plan's features, normalised by VecNormalize, and its output is added
    # to the feed-forward's command.
    from agents.learning.residual_policy import ResidualPredictor

    cfg = yaml.safe_load((run / "config.yml").read_text())
    (res_kwargs,) = [next(iter(w.values())) for w in cfg["hyperparams"]["env_wrapper"]
                     if isinstance(w, dict) and "agents.learning.residual_policy.FeedforwardResidual" in w]
    assert res_kwargs["feedforward"] == "zv_fast"
    ref = ResidualPredictor(**res_kwargs)
    u_ff, inputs, _ = ref.inputs(obs, None, None)
    u_rl, _ = model.predict(vn.normalize_obs(inputs), deterministic=True)
    expected = ref.action(u_ff, u_rl.reshape(-1)).astype(np.float32).reshape(-1, 1)
    policy = load_policy(run)
    assert policy.algo == "ppo" and policy.path == run / "model.zip"
    assert policy.env_kwargs["episode_time_limit"] == 8.0
    got, state = policy.predict(obs)
    np.testing.assert_array_equal(got, expected)
    assert state.shape == (obs.shape[0], 3)
    # ... and not what the network does without the normalisation (the statistics matter).
    raw, _ = model.predict(inputs, deterministic=True)
    assert not np.allclose(raw, u_rl)
    # The checkpoint at the end of training is the same model.
    ck, _ = load_policy(run / "checkpoints" / "model_256_steps.zip").predict(obs)
    np.testing.assert_array_equal(ck, expected)


def test_resume_continues_the_step_count_in_the_same_tensorboard_run(ppo_run, tmp_path):
    import shutil

    src, _ = ppo_run
    run = tmp_path / "resumed"
    shutil.copytree(src, run)
    cap = Capture()
    rc = train.main(["--resume", str(run), "--timesteps", "512", "--no-progress", "--verbose", "0"],
                    extra_callbacks=[cap])
    assert rc == 0
    assert cap.model_ref.num_timesteps == 512
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["num_timesteps"] == 512 and cfg["status"] == "completed"
    assert cfg["resumed"][0]["from_steps"] == 256
    assert (run / "checkpoints" / "model_512_steps.zip").is_file()
    assert len((run / "command.txt").read_text().strip().splitlines()) == 2
    steps = _scalar_tags(run)["time/fps"]  # one TensorBoard run, steps continuing past 256
    assert max(steps) > 256 and min(steps) <= 256
    # Nothing to do once the run has its steps.
    assert train.main(["--resume", str(run), "--timesteps", "512", "--no-progress", "--verbose", "0"]) == 0


def test_the_seed_fixes_the_run(ppo_run, tmp_path):
    run, model = ppo_run
    again = tmp_path / "again"
    cap = Capture()
    assert train.main(["--algo", "ppo", "--timesteps", "256", "--n-envs", "2", "--seed", "3", "--run-dir", str(again),
                       "--eval-freq", "128", "--checkpoint-freq", "128", *COMMON, *PPO_FAST, *SHORT_EPISODES],
                      extra_callbacks=[cap]) == 0
    obs = _raw_obs()
    np.testing.assert_array_equal(load_policy(again).predict(obs)[0], load_policy(run).predict(obs)[0])
    other = tmp_path / "other_seed"
    assert train.main(["--algo", "ppo", "--timesteps", "256", "--n-envs", "2", "--seed", "4", "--run-dir", str(other),
                       "--eval-freq", "0", "--checkpoint-freq", "0", *COMMON, *PPO_FAST, *SHORT_EPISODES]) == 0
    # (compare the networks: the composed actions saturate at a_max where the feed-forward commands it)
    probe = np.random.default_rng(0).normal(size=(16, load_policy(run).observation_space.shape[0]))
    probe = probe.astype(np.float32)
    assert not np.array_equal(load_policy(other).model.predict(probe, deterministic=True)[0],
                              load_policy(run).model.predict(probe, deterministic=True)[0])


def test_resume_refuses_to_change_the_recipe(ppo_run):
    run, _ = ppo_run
    with pytest.raises(SystemExit, match="--n-envs"):
        train.main(["--resume", str(run), "--n-envs", "4"])


def test_keyboard_interrupt_saves_a_loadable_model_and_normalisation(tmp_path):
    run = tmp_path / "interrupted"
    rc = train.main(["--algo", "ppo", "--timesteps", "100000", "--n-envs", "2", "--seed", "0", "--run-dir", str(run),
                     "--eval-freq", "0", "--checkpoint-freq", "0", *COMMON, *PPO_FAST],
                    extra_callbacks=[RaiseAt(100)])
    assert rc == train.INTERRUPTED
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["status"] == "interrupted"
    assert 0 < cfg["num_timesteps"] < 100000
    assert (run / "model.zip").is_file() and (run / "vecnormalize.pkl").is_file()
    policy = load_policy(run)
    assert policy.model.num_timesteps == cfg["num_timesteps"]
    action, _ = policy.predict(_raw_obs(1, 3))
    assert action.shape == (3, 1) and np.all(np.isfinite(action))
    # The interruption left a checkpoint, so --resume picks up from there.
    ck = train.latest_checkpoint(run)
    assert ck is not None and ck[1] == cfg["num_timesteps"]


def test_sigint_stops_at_the_next_step_and_saves(tmp_path):
    run = tmp_path / "sigint"
    before = signal.getsignal(signal.SIGINT)
    rc = train.main(["--algo", "ppo", "--timesteps", "100000", "--n-envs", "2", "--seed", "0", "--run-dir", str(run),
                     "--eval-freq", "0", "--checkpoint-freq", "0", *COMMON, *PPO_FAST],
                    extra_callbacks=[SigintAt(50)])
    assert rc == train.INTERRUPTED
    assert signal.getsignal(signal.SIGINT) is before  # handler restored
    cfg = yaml.safe_load((run / "config.yml").read_text())
    # The signal arrives during step 50 (2 envs): training stops at the end of the next step.
    assert cfg["status"] == "interrupted" and cfg["num_timesteps"] == 2 * 51
    assert load_policy(run).model.num_timesteps == 2 * 51


@pytest.mark.parametrize("algo,vec", [("ppo", "batched"), ("sac", "dummy"), ("sac", "batched")])
def test_short_training_runs_for_each_algorithm_and_vec_env(tmp_path, algo, vec):
    run = tmp_path / f"{algo}_{vec}"
    fast = PPO_FAST if algo == "ppo" else SAC_FAST
    n_envs = "2" if algo == "ppo" else "1"
    # The batched env steps all cranes in one kernel call: no per-env wrappers (the recipe's TargetMix).
    no_env_wrapper = ["-p", "env_wrapper=null"] if vec == "batched" else []
    cap = Capture()
    rc = train.main(["--algo", algo, "--timesteps", "256", "--n-envs", n_envs, "--seed", "5", "--vec", vec,
                     "--run-dir", str(run), "--eval-freq", "96", "--checkpoint-freq", "0", *COMMON, *fast,
                     *no_env_wrapper, *SHORT_EPISODES], extra_callbacks=[cap])
    assert rc == 0
    model = cap.model_ref
    assert model.num_timesteps == 256
    if algo == "sac":
        assert model.replay_buffer.size() == 256
        assert (run / "checkpoints" / "replay_buffer.pkl").is_file()
    obs = _raw_obs(1, 10)
    cfg = yaml.safe_load((run / "config.yml").read_text())
    fine = "FineFeatures" in str(cfg["hyperparams"].get("vec_env_wrapper"))
    net_in = fine_features(obs) if fine else obs
    expected, _ = model.predict(model.get_vec_normalize_env().normalize_obs(net_in), deterministic=True)
    policy = load_policy(run)
    assert policy.algo == algo
    np.testing.assert_allclose(policy.predict(obs)[0], expected, rtol=0, atol=1e-6)
    assert "physics/residual_swing_deg" in _scalar_tags(run)


# ---------------------------------------------------------------------------------------------------------------
def test_key_value_and_json_arguments():
    assert train.parse_key_values(["a=1", "b=true", "c=[1, 2]", "d=x"], "t") == {"a": 1, "b": True, "c": [1, 2],
                                                                                "d": "x"}
    assert train.parse_key_values(['{"swing_weight": 300, "target": 20.0}'], "t") == {"swing_weight": 300,
                                                                                      "target": 20.0}
    with pytest.raises(SystemExit, match="key=value"):
        train.parse_key_values(["novalue"], "--env-kwargs")


def test_shipped_hyperparameter_files_have_a_section_per_env_and_build_models():
    direct = ROOT / "agents" / "hyperparams" / "ppo_direct.yml"  # the recipe of agents/policies/ppo_direct.zip
    for algo, path in (("ppo", train.default_hyperparams_file("ppo")), ("sac", train.default_hyperparams_file("sac")),
                       ("ppo", direct)):
        for env_id in ("LadleCrane-v0", "LadleCraneRandom-v0"):
            hp = train.read_hyperparams(path, algo, env_id)
            kwargs = train.model_kwargs(algo, hp)
            assert "policy_kwargs" in kwargs and isinstance(kwargs["policy_kwargs"], dict)
            assert not set(kwargs) & set(train.META_KEYS)
            assert train.normalize_kwargs(hp)["gamma"] == hp["gamma"]
        assert train.read_hyperparams(train.default_hyperparams_file(algo), algo, "Pendulum-v1")["policy"] == \
            "MlpPolicy"  # the default section


def test_batched_vec_env_refuses_per_env_wrappers(tmp_path):
    with pytest.raises(SystemExit, match="TargetMix"):
        train.main(["--vec", "batched", "--run-dir", str(tmp_path / "b"), "--timesteps", "64", *COMMON])


def test_bad_arguments_give_clear_errors(tmp_path):
    with pytest.raises(SystemExit, match="--n-envs = 0 must be >= 1"):
        train.main(["--n-envs", "0", "--run-dir", str(tmp_path / "x")])
    with pytest.raises(SystemExit, match="not found"):
        train.main(["--hyperparams", str(tmp_path / "missing.yml"), "--run-dir", str(tmp_path / "y")])
    with pytest.raises(SystemExit, match="no checkpoint|config.yml not found"):
        train.main(["--resume", str(tmp_path / "not_a_run")])
    with pytest.raises(ValueError, match="swing_weight"):
        train.main(["--run-dir", str(tmp_path / "z"), "--timesteps", "64", "--env-kwargs", "swing_weight=nan",
                    *COMMON])


def test_rl_zoo3_trains_with_the_project_hyperparameter_file(tmp_path):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "LadleCrane-v0", "--gym-packages",
           "crane_env", "--conf-file", str(ROOT / "agents" / "hyperparams" / "ppo.yml"), "-n", "256", "--seed", "0",
           "-f", str(tmp_path / "logs"), "--hyperparams", "n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1",
           "--eval-freq", "-1", "--verbose", "0"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    run = tmp_path / "logs" / "ppo" / "LadleCrane-v0_1"
    assert (run / "LadleCrane-v0.zip").is_file()
    assert (run / "LadleCrane-v0" / "vecnormalize.pkl").is_file()
    policy = load_policy(run)  # an rl-zoo3 run folder loads too, with its recipe read from its config.yml
    assert policy.algo == "ppo"
    assert policy.residual is not None and policy.residual_kwargs["feedforward"] == "zv_fast"
    assert policy.env_kwargs["episode_time_limit"] == 40.0
    action, _ = policy.predict(_raw_obs(1, 2))
    assert action.shape == (2, 1)
