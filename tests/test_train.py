"""Training runs (agents.learning.experiment, .hyperparams, .callbacks; train.py is their command line): short
PPO and SAC runs (DummyVecEnv, SubprocVecEnv off the main thread, the batched env), the run folder, save/load
round trip, --resume (also past a corrupt checkpoint), interruption (a KeyboardInterrupt, a real SIGINT, a stop
request from another thread), export to one self-describing file, hyperparameter files and overrides, and a
failed start leaving no run folder."""

from __future__ import annotations

import os
import pickle
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback

import crane_env  # noqa: F401
from agents.learning import experiment, hyperparams
from agents.learning.experiment import INTERRUPTED, latest_checkpoint, plan_run
from agents.learning.features import fine_features
from agents.learning.hyperparams import ConfigError
from agents.learning.policy import load_policy
from agents.learning.residual_policy import ResidualPredictor

ROOT = Path(__file__).resolve().parents[1]

# Tiny networks and rollouts: a few hundred steps in a few seconds.
PPO_FAST = {"n_steps": 64, "batch_size": 64, "n_epochs": 2, "policy_kwargs": "dict(net_arch=[16, 16], log_std_init=-1.0)"}
SAC_FAST = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000, "policy_kwargs": "dict(net_arch=[16, 16])"}
COMMON = {"progress": False, "verbose": 0, "eval_episodes": 1}
SHORT_EPISODES = {"episode_time_limit": 8.0}


def run_training(extra_callbacks=(), stop=None, **options) -> int:
    """plan_run + train, as ``python train.py`` with these options (recorded as its command line)."""
    command = "train.py " + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in options.items())
    return experiment.train(plan_run(**{**COMMON, **options}, command=command), extra_callbacks=extra_callbacks,
                            stop=stop)


def ppo(run_dir, seed=0, timesteps=256, **options) -> dict:
    return dict(algo="ppo", timesteps=timesteps, n_envs=2, seed=seed, run_dir=run_dir, params=dict(PPO_FAST),
                **options)


def cli(*args, timeout=120):
    return subprocess.run([sys.executable, "train.py", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)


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
    rc = run_ppo_smoke(run, cap)
    assert rc == 0
    return run, cap.model_ref


def run_ppo_smoke(run_dir, cap, seed=3):
    return run_training(**ppo(run_dir, seed=seed, eval_freq=128, checkpoint_freq=128, env_kwargs=SHORT_EPISODES),
               extra_callbacks=[cap])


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
    hp = hyperparams.read_hyperparams(run / "hyperparams.yml", "ppo", "LadleCrane-v0")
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
    cfg = yaml.safe_load((run / "config.yml").read_text())
    (res_kwargs,) = [next(iter(w.values())) for w in cfg["hyperparams"]["env_wrapper"]
                     if isinstance(w, dict) and "agents.learning.residual_policy.FeedforwardResidual" in w]
    assert res_kwargs["feedforward"] == "zv_fast"
    ref = ResidualPredictor.for_wrapper(res_kwargs)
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
    src, _ = ppo_run
    run_dir = tmp_path / "resumed"
    shutil.copytree(src, run_dir)
    run = run_dir
    cap = Capture()
    rc = experiment.train(plan_run(resume=run, timesteps=512, progress=False, verbose=0,
                                   command=f"train.py --resume {run} --timesteps 512"), extra_callbacks=[cap])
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
    assert experiment.train(plan_run(resume=run, timesteps=512, progress=False, verbose=0)) == 0


def test_resume_falls_back_past_a_corrupt_last_checkpoint_and_says_so(ppo_run, tmp_path, capsys):
    src, _ = ppo_run
    run_dir = tmp_path / "corrupt"
    shutil.copytree(src, run_dir)
    last = run_dir / "checkpoints" / "model_256_steps.zip"
    last.write_bytes(last.read_bytes()[:1000])  # truncated, as by a crash while saving
    cap = Capture()
    capsys.readouterr()
    plan = plan_run(resume=run_dir, timesteps=384, progress=False, verbose=0)
    err = capsys.readouterr().err
    assert "model_256_steps.zip is unreadable" in err and "falling back to model_128_steps.zip" in err
    assert plan.checkpoint == (run_dir / "checkpoints" / "model_128_steps.zip", 128)
    assert experiment.train(plan, extra_callbacks=[cap]) == 0
    assert cap.model_ref.num_timesteps == 384
    cfg = yaml.safe_load((run_dir / "config.yml").read_text())
    assert cfg["resumed"][0]["from_steps"] == 128
    for ck in (run_dir / "checkpoints").glob("*.zip"):
        ck.write_bytes(b"broken")
    with pytest.raises(ConfigError, match="no readable checkpoint"):
        plan_run(resume=run_dir, progress=False)


def test_the_seed_fixes_the_run(ppo_run, tmp_path):
    run, model = ppo_run
    again = tmp_path / "again"
    cap = Capture()
    assert run_ppo_smoke(again, cap) == 0
    obs = _raw_obs()
    np.testing.assert_array_equal(load_policy(again).predict(obs)[0], load_policy(run).predict(obs)[0])
    other = tmp_path / "other_seed"
    assert run_training(**ppo(other, seed=4, eval_freq=0, checkpoint_freq=0, env_kwargs=SHORT_EPISODES)) == 0
    # (compare the networks: the composed actions saturate at a_max where the feed-forward commands it)
    probe = np.random.default_rng(0).normal(size=(16, load_policy(run).observation_space.shape[0]))
    probe = probe.astype(np.float32)
    assert not np.array_equal(load_policy(other).model.predict(probe, deterministic=True)[0],
                              load_policy(run).model.predict(probe, deterministic=True)[0])


def test_resume_refuses_to_change_the_recipe(ppo_run):
    run, _ = ppo_run
    with pytest.raises(ConfigError, match="--n-envs"):
        plan_run(resume=run, n_envs=4)


def test_keyboard_interrupt_saves_a_loadable_model_and_normalisation(tmp_path):
    run_dir = tmp_path / "interrupted"
    rc = run_training(**ppo(run_dir, timesteps=100000, eval_freq=0, checkpoint_freq=0), extra_callbacks=[RaiseAt(100)])
    assert rc == INTERRUPTED
    run = run_dir
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["status"] == "interrupted"
    assert 0 < cfg["num_timesteps"] < 100000
    assert (run / "model.zip").is_file() and (run / "vecnormalize.pkl").is_file()
    policy = load_policy(run)
    assert policy.model.num_timesteps == cfg["num_timesteps"]
    action, _ = policy.predict(_raw_obs(1, 3))
    assert action.shape == (3, 1) and np.all(np.isfinite(action))
    # The interruption left a checkpoint, so --resume picks up from there.
    ck = latest_checkpoint(run)
    assert ck is not None and ck[1] == cfg["num_timesteps"]


def test_sigint_stops_at_the_next_step_and_saves(tmp_path):
    run_dir = tmp_path / "sigint"
    before = signal.getsignal(signal.SIGINT)
    rc = run_training(**ppo(run_dir, timesteps=100000, eval_freq=0, checkpoint_freq=0), extra_callbacks=[SigintAt(50)])
    assert rc == INTERRUPTED
    run = run_dir
    assert signal.getsignal(signal.SIGINT) is before  # handler restored
    cfg = yaml.safe_load((run / "config.yml").read_text())
    # The signal arrives during step 50 (2 envs): training stops at the end of the next step.
    assert cfg["status"] == "interrupted" and cfg["num_timesteps"] == 2 * 51
    assert load_policy(run).model.num_timesteps == 2 * 51


@pytest.mark.parametrize("algo,vec", [("ppo", "batched"), ("sac", "dummy"), ("sac", "batched")])
def test_short_training_runs_for_each_algorithm_and_vec_env(tmp_path, algo, vec):
    run_dir = tmp_path / f"{algo}_{vec}"
    params = dict(PPO_FAST if algo == "ppo" else SAC_FAST)
    if vec == "batched":  # the direct recipe (the shipped one, a residual: test_batched_vec_env_runs_the_shipped_...)
        params["env_wrapper"] = None
    cap = Capture()
    rc = run_training(algo=algo, timesteps=256, n_envs=2 if algo == "ppo" else 1, seed=5, vec=vec, run_dir=run_dir,
             eval_freq=96, checkpoint_freq=0, params=params, env_kwargs=SHORT_EPISODES, extra_callbacks=[cap])
    assert rc == 0
    run = run_dir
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
def test_training_runs_off_the_main_thread_and_stops_on_request(tmp_path):
    # SubprocVecEnv workers start off the main thread too (no signal.signal there), and a stop request from
    # another thread ends the run at the next step, saved.
    stop = threading.Event()

    class StopAt(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls == 20:
                stop.set()
            return True

    result = {}
    plan = plan_run(**COMMON, **ppo(tmp_path / "thread", timesteps=100000, vec="subproc", eval_freq=0,
                                    checkpoint_freq=0))
    worker = threading.Thread(target=lambda: result.update(rc=experiment.train(plan, extra_callbacks=[StopAt()],
                                                                                stop=stop)))
    worker.start()
    worker.join(timeout=120)
    assert result.get("rc") == INTERRUPTED
    cfg = yaml.safe_load((tmp_path / "thread" / "config.yml").read_text())
    assert cfg["status"] == "interrupted" and cfg["num_timesteps"] == 2 * 21


def test_export_writes_one_self_describing_file_that_predicts_as_the_run(ppo_run, tmp_path):
    run_dir, _ = ppo_run
    out = experiment.export_policy(run_dir, "smoke", "best", tmp_path, command="python train.py --export ...")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["smoke.zip"]
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copyfile(out, alone / "smoke.zip")  # copied on its own
    exported = load_policy(alone / "smoke.zip")
    from_run = load_policy(run_dir / "best_model.zip")  # the run's model: its statistics are best_model_vecnormalize.pkl's
    with open(run_dir / "best_model_vecnormalize.pkl", "rb") as f:
        vn = pickle.load(f)
    np.testing.assert_array_equal(from_run.normalizer.mean, vn.obs_rms.mean)
    np.testing.assert_array_equal(from_run.normalizer.var, vn.obs_rms.var)
    assert exported.vecnormalize_path is None and exported.metadata["run"] == run_dir.name
    assert exported.env_kwargs == from_run.env_kwargs and exported.residual_kwargs == from_run.residual_kwargs
    obs = _raw_obs()
    np.testing.assert_array_equal(exported.predict(obs)[0], from_run.predict(obs)[0])


def test_every_model_file_of_a_run_is_self_describing_when_copied_alone(ppo_run, tmp_path):
    """model.zip, best_model.zip and the checkpoints carry the run's config and statistics: a copy of one alone
    predicts as the run folder does (without that, a copied 9-input model would run on unnormalised inputs)."""
    run_dir, _ = ppo_run
    obs = _raw_obs()
    expected = load_policy(run_dir).predict(obs)[0]
    for src in (run_dir / "model.zip", run_dir / "checkpoints" / "model_256_steps.zip"):
        alone = tmp_path / src.stem
        alone.mkdir()
        shutil.copyfile(src, alone / "copied.zip")
        policy = load_policy(alone / "copied.zip")
        assert policy.vecnormalize_path is None and policy.metadata["algo"] == "ppo"
        np.testing.assert_array_equal(policy.predict(obs)[0], expected)
    best = tmp_path / "best"
    best.mkdir()
    shutil.copyfile(run_dir / "best_model.zip", best / "copied.zip")
    np.testing.assert_array_equal(load_policy(best / "copied.zip").predict(obs)[0],
                                  load_policy(run_dir / "best_model.zip").predict(obs)[0])


# ---------------------------------------------------------------------------------------------------------------
def test_key_value_and_json_arguments():
    parse = hyperparams.parse_key_values
    assert parse(["a=1", "b=true", "c=[1, 2]", "d=x"], "t") == {"a": 1, "b": True, "c": [1, 2], "d": "x"}
    assert parse(['{"swing_weight": 300, "target": 20.0}'], "t") == {"swing_weight": 300, "target": 20.0}
    with pytest.raises(ConfigError, match="key=value"):
        parse(["novalue"], "--env-kwargs")


def test_shipped_hyperparameter_files_have_a_section_per_env_and_build_models():
    direct = ROOT / "agents" / "hyperparams" / "ppo_direct.yml"  # the recipe of agents/policies/ppo_direct.zip
    for algo, path in (("ppo", hyperparams.default_hyperparams_file("ppo")),
                       ("sac", hyperparams.default_hyperparams_file("sac")), ("ppo", direct)):
        for env_id in ("LadleCrane-v0", "LadleCraneRandom-v0"):
            hp = hyperparams.read_hyperparams(path, algo, env_id)
            kwargs = hyperparams.model_kwargs(algo, hp)
            assert "policy_kwargs" in kwargs and isinstance(kwargs["policy_kwargs"], dict)
            assert not set(kwargs) & set(hyperparams.META_KEYS)
            hyperparams.check_model_kwargs(algo, kwargs)
            assert hyperparams.normalize_kwargs(hp)["gamma"] == hp["gamma"]
            for key in ("env_wrapper", "vec_env_wrapper"):  # every recipe class path imports
                for class_path, _ in hyperparams.wrapper_specs(hp.get(key), key):
                    assert isinstance(hyperparams.import_object(class_path), type)
        assert hyperparams.read_hyperparams(hyperparams.default_hyperparams_file(algo), algo,
                                            "Pendulum-v1")["policy"] == "MlpPolicy"  # the default section


def test_batched_vec_env_runs_the_shipped_recipe_through_batched_wrappers(tmp_path):
    # TargetMix and FeedforwardResidual (per-env wrappers) run as VecTargetMix and VecFeedforwardResidual; a
    # per-env wrapper without a batched equivalent is refused (tests/test_field_learning_batched.py).
    run = tmp_path / "b"
    cap = Capture()
    rc = run_training(**ppo(run, seed=2, vec="batched", eval_freq=96, checkpoint_freq=0, env_kwargs=SHORT_EPISODES),
                      extra_callbacks=[cap])
    assert rc == 0
    assert cap.model_ref.observation_space.shape == (17,)  # the residual's network inputs
    policy = load_policy(run)
    assert policy.residual is not None
    action, _ = policy.predict(_raw_obs(2, 4))
    assert action.shape == (8, 1) and np.all(np.abs(action) <= 1.0)
    with pytest.raises(ConfigError, match="TimeAwareObservation"):
        plan_run(vec="batched", run_dir=tmp_path / "c", timesteps=64,
                 params={"env_wrapper": "gymnasium.wrappers.TimeAwareObservation"}, **COMMON)


def test_bad_arguments_give_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="--n-envs = 0 must be >= 1"):
        plan_run(n_envs=0, run_dir=tmp_path / "x")
    with pytest.raises(ConfigError, match="not found"):
        plan_run(hyperparams=tmp_path / "missing.yml", run_dir=tmp_path / "y")
    with pytest.raises(ConfigError, match="no checkpoint|config.yml not found"):
        plan_run(resume=tmp_path / "not_a_run")
    with pytest.raises(ValueError, match="swing_weight"):
        plan_run(run_dir=tmp_path / "z", timesteps=64, env_kwargs={"swing_weight": float("nan")}, **COMMON)
    with pytest.raises(ConfigError, match="no_such_arg"):
        plan_run(run_dir=tmp_path / "v", env_kwargs={"no_such_arg": 1})
    with pytest.raises(ConfigError, match=r"unknown hyperparameter\(s\) \['n_stepz'\]"):
        plan_run(run_dir=tmp_path / "w", params={"n_stepz": 64})
    assert not any(tmp_path.iterdir())  # no run folder for a run that did not start


def test_command_line_failed_starts_leave_no_run_folder(tmp_path):
    for args, what in ((["-p", "no_such_key=1"], "no_such_key"), (["--env-kwargs", "no_such_arg=1"], "no_such_arg")):
        out = cli("--run-dir", str(tmp_path / "run"), "--timesteps", "64", "--no-progress", *args)
        assert out.returncode == 2, out.stderr[-2000:]
        assert out.stderr.startswith("train.py: ") and what in out.stderr and "Traceback" not in out.stderr
        assert not (tmp_path / "run").exists()
    assert cli("--help").returncode == 0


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


def test_command_line_numbers_in_e_notation_are_numbers():
    """-p learning_rate=1e-4 (train.py's own example): YAML 1.1 reads 1e-4 as a string; it is a float here, and a
    schedule or a word stays a string."""
    values = hyperparams.parse_key_values(["learning_rate=1e-4", "clip_range=lin_0.2", "policy=MlpPolicy",
                                           "gamma=0.99"], "-p")
    assert values == {"learning_rate": 1e-4, "clip_range": "lin_0.2", "policy": "MlpPolicy", "gamma": 0.99}


def test_a_failing_run_still_closes_its_envs(tmp_path, monkeypatch):
    """An error inside the run (here: the model's constructor) propagates, and train() has closed the training and
    evaluation envs (SubprocVecEnv workers would otherwise outlive it)."""
    closed = []
    real_make_vec = experiment.make_vec

    def recording_make_vec(*args, **kwargs):
        venv = real_make_vec(*args, **kwargs)
        close = venv.close

        def recorded_close():
            closed.append(venv)
            close()

        venv.close = recorded_close
        return venv

    def broken_algo(name):
        def construct(*args, **kwargs):
            raise RuntimeError("model construction failed")
        return construct

    monkeypatch.setattr(experiment, "make_vec", recording_make_vec)
    monkeypatch.setattr(experiment, "algo_class", broken_algo)
    with pytest.raises(RuntimeError, match="model construction failed"):
        run_training(**ppo(tmp_path / "broken", eval_freq=128, env_kwargs=SHORT_EPISODES))
    assert len(closed) == 2  # the training env and the evaluation env
