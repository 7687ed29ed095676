"""Sweeps on Ray Tune (python -m agents.sweep): each trial leaves a train.py run folder that loads, with numeric
physics metrics, the summary names the best trial, a killed trial resumes from its last checkpoint, and a sweep
spreads over two Ray nodes.

The Ray test starts its own Ray cluster (in its own temp folder, with its own ports) and stops it by the process ids
it started (`ray start --block`'s and the sweep's process groups, whose processes share their fate), then kills any
process still naming that temp folder; nothing else on the machine is touched.  The spec parsing is tested without
Ray.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from agents.learning.hyperparams import ConfigError
from agents.sweep.space import cli_value, parse_grid, parse_space, plan_arguments, split_values
from agents.sweep.summary import summarize

ROOT = Path(__file__).resolve().parents[1]

# Tiny PPO trials: 2 envs x 64 steps per rollout, 5 s episodes (50 steps), a checkpoint every 256 steps; half a
# CPU each, so that all 4 run at once on 2 CPUs (a trial's start, importing torch and SB3, costs more than its
# training here) and, on two 1-CPU nodes, 2 run on each.
TINY = ["--algo", "ppo", "--n-envs", "2", "-p", "n_steps=64", "batch_size=64", "n_epochs=1",
        "--env-kwargs", "episode_time_limit=5", "--eval-freq", "0", "--checkpoint-freq", "256",
        "--cpus-per-trial", "0.5"]
GRID = ["--grid", "seed=0,1", "learning_rate=1e-3,3e-4"]
FINITE_METRICS = ("return_mean", "residual_swing_deg", "peak_swing_deg", "delivered_rate", "done_rate", "episodes")


# ---------------------------------------------------------------------------------------------------------------
# Without Ray
def test_grid_values_read_as_on_train_py_command_line_with_exponent_floats():
    grid = parse_grid(["seed=0,1", "learning_rate=1e-3,3e-4", "learning_rate_schedule=lin_1e-3",
                       'policy_kwargs="dict(net_arch=[64, 64])","dict(net_arch=[32])"', "env.swing_weight=100,300"])
    assert grid["seed"] == [0, 1]
    assert grid["learning_rate"] == [1e-3, 3e-4]
    assert grid["learning_rate_schedule"] == ["lin_1e-3"]
    assert grid["policy_kwargs"] == ["dict(net_arch=[64, 64])", "dict(net_arch=[32])"]
    assert split_values("[1, 2],{a: 1},3") == ["[1, 2]", "{a: 1}", "3"]
    args = plan_arguments({"seed": 3, "env.swing_weight": 100, "learning_rate": 1e-3},
                          {"algo": "ppo", "params": {"gamma": 0.99}, "env_kwargs": {"episode_time_limit": 5}})
    assert args["seed"] == 3 and args["params"] == {"gamma": 0.99, "learning_rate": 1e-3}
    assert args["env_kwargs"] == {"episode_time_limit": 5, "swing_weight": 100}
    # train.py's -p reads YAML 1.1, where 1e-05 is a string: the recorded command writes 1.0e-05
    assert cli_value(1e-5) == "1.0e-05" and cli_value(3e-4) == "0.0003" and cli_value("lin_1e-3") == "lin_1e-3"
    with pytest.raises(ConfigError, match="KEY=V1"):
        parse_grid(["seed"])
    with pytest.raises(ConfigError, match="not a sweep key"):
        parse_grid(["env_kwargs={}"])


def test_space_specs_and_their_errors():
    space = parse_space(["learning_rate=loguniform:1e-4:1e-2", "n_steps=choice:64,128", "seed=randint:0:100"])
    assert space == {"learning_rate": ["loguniform", 1e-4, 1e-2], "n_steps": ["choice", [64, 128]],
                     "seed": ["randint", 0, 100]}
    for bad in ("gamma=normal:0:1", "gamma=uniform:1", "gamma=uniform:0.99:0.9", "lr=loguniform:0:1", "gamma"):
        with pytest.raises(ConfigError):
            parse_space([bad])


def test_summary_names_the_best_finite_trial_and_its_export_command():
    rows = [{"trial": "a", "run_folder": "/x/a", "return_mean": 1.0},
            {"trial": "b", "run_folder": "/x/b", "return_mean": math.nan},
            {"trial": "c", "run_folder": "/x/c", "return_mean": 3.0},
            {"trial": "d", "run_folder": "", "return_mean": 9.0}]  # no run folder: cannot be exported
    summary = summarize(rows, ["seed"], "return_mean", "max", export_name="exp")
    assert summary.best["trial"] == "c"
    assert summary.export_command() == "python train.py --export /x/c --export-name exp"
    assert [r["best"] for r in summary.rows] == ["", "", "yes", ""]
    assert "python train.py --export /x/c" in summary.markdown()
    assert summarize(rows, [], "return_mean", "min").best["trial"] == "a"


# ---------------------------------------------------------------------------------------------------------------
# Ray helpers
requires_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                                  reason="Ray Tune is not installed (pip install -e '.[sweep]')")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env() -> dict[str, str]:
    return {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "PYTHONUNBUFFERED": "1"}


def _popen(cmd, log: Path, cwd: Path) -> subprocess.Popen:
    # its own session: the process group id is its pid, and everything it starts stays in that group
    return subprocess.Popen([str(c) for c in cmd], cwd=cwd, stdout=open(log, "w"), stderr=subprocess.STDOUT,
                            start_new_session=True, env=_env())


def _stop(proc: subprocess.Popen | None) -> None:
    """Stop a process we started and its process group (SIGTERM, then SIGKILL)."""
    if proc is None:
        return
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _kill_leftovers(marker: str) -> None:
    """SIGKILL the processes whose command line names ``marker`` (our Ray temp folder)."""
    proc = Path("/proc")
    if not proc.is_dir():
        return
    for entry in proc.iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if marker in cmdline:
            try:
                os.kill(int(entry.name), signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


def _wait_for_line(log: Path, text: str, proc: subprocess.Popen, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if text in log.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            break
        time.sleep(0.2)
    raise AssertionError(f"no {text!r} in {log}:\n{log.read_text(errors='replace')[-3000:]}")


def _rows(experiment: Path) -> list[dict[str, str]]:
    with open(experiment / "summary.csv") as f:
        return list(csv.DictReader(f))


def _check_trials(experiment: Path, rows, n: int) -> None:
    """Every trial completed with numeric metrics and left a run folder that loads; the summary names the best."""
    from agents.learning.policy import load_policy

    assert len(rows) == n
    assert {(r["seed"], float(r["learning_rate"])) for r in rows} == {(s, lr) for s in "01" for lr in (1e-3, 3e-4)}
    for row in rows:
        assert row["status"] == "completed", row
        for key in FINITE_METRICS:
            assert math.isfinite(float(row[key])), (key, row)
        run = Path(row["run_folder"])
        assert run.parent == experiment / "runs" and run.is_dir()  # the link to the trial's last checkpoint
        for name in ("model.zip", "vecnormalize.pkl", "config.yml", "command.txt", "hyperparams.yml"):
            assert (run / name).is_file(), (run, name)
        assert list((run / "tb").glob("PPO_1/events.out.tfevents.*"))
        assert "train.py --algo ppo" in (run / "command.txt").read_text().splitlines()[0]
        policy = load_policy(run)
        assert policy.algo == "ppo" and policy.normalizer is not None
    best = [r for r in rows if r["best"] == "yes"]
    assert len(best) == 1
    assert float(best[0]["return_mean"]) == max(float(r["return_mean"]) for r in rows)
    assert f"python train.py --export {best[0]['run_folder']}" in (experiment / "summary.md").read_text()


def _results(trial_dir: Path) -> list[dict]:
    path = trial_dir / "result.json"
    if not path.is_file():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:  # a line being written
            pass
    return out


# ---------------------------------------------------------------------------------------------------------------
@requires_ray
def test_sweep_across_two_ray_nodes_resumes_a_killed_trial_and_leaves_run_folders(tmp_path):
    """4 trials (2 seeds x 2 learning rates) on a cluster of two 1-CPU Ray nodes on this machine (`ray start --head`,
    `ray start --address`): trials run on both nodes (node ids recorded per trial); one trial's worker is SIGKILLed
    after its first checkpoint and Tune resumes it from there (FailureConfig(max_failures)), as train.py --resume
    does.  (One cluster for both checks: a Ray start and 4 trial starts cost about a minute on 2 cores.)"""
    ray_tmp = tempfile.mkdtemp(prefix="rc", dir="/tmp")  # short: Ray's socket paths must stay < 108 characters
    port = _free_port()
    ray_start = [sys.executable, "-m", "ray.scripts.scripts", "start", "--block", "--num-cpus", "1",
                 "--node-ip-address", "127.0.0.1", "--temp-dir", ray_tmp, "--disable-usage-stats"]
    experiment = tmp_path / "sweeps" / "two"
    head = worker = sweep = None
    killed = None
    try:
        head = _popen([*ray_start, "--head", "--port", port, "--include-dashboard=false",
                       "--dashboard-port", _free_port(), "--ray-client-server-port", _free_port()],
                      tmp_path / "head.log", tmp_path)
        _wait_for_line(tmp_path / "head.log", "Ray runtime started", head, 120)
        worker = _popen([*ray_start, "--address", f"127.0.0.1:{port}"], tmp_path / "worker.log", tmp_path)
        _wait_for_line(tmp_path / "worker.log", "Ray runtime started", worker, 120)  # registered with the head
        sweep = _popen([sys.executable, "-m", "agents.sweep", *TINY, "--timesteps", "1024", *GRID, "--address",
                        f"127.0.0.1:{port}", "--storage", tmp_path / "sweeps", "--name", "two", "--max-failures",
                        "2"], tmp_path / "sweep.log", tmp_path)
        end = time.monotonic() + 480
        while sweep.poll() is None and time.monotonic() < end:
            if killed is None:  # kill the first trial that has a checkpoint and is still short of its budget
                for trial_dir in sorted(experiment.glob("trial_*")):
                    results = _results(trial_dir)
                    if results and results[-1].get("checkpoint_dir_name") and results[-1]["timesteps"] < 768:
                        killed = (trial_dir.name, results[-1]["timesteps"])
                        os.kill(int(results[-1]["pid"]), signal.SIGKILL)
                        break
            time.sleep(0.1)
        sweep.wait(timeout=max(end - time.monotonic(), 1))
    finally:
        for proc in (sweep, worker, head):
            _stop(proc)
        _kill_leftovers(ray_tmp)
        shutil.rmtree(ray_tmp, ignore_errors=True)
    assert sweep.returncode == 0, (tmp_path / "sweep.log").read_text(errors="replace")[-5000:]
    rows = _rows(experiment)
    _check_trials(experiment, rows, 4)
    assert len({r["node_id"] for r in rows}) == 2, [r["node_id"] for r in rows]
    assert {float(row["timesteps"]) for row in rows} == {1024}
    results = [r for d in experiment.glob("trial_*") for r in _results(d)]
    assert {r["numba_threads"] for r in results} == {1} and {r["torch_threads"] for r in results} == {1}
    from agents.sweep.trial import PHYSICS_METRICS

    final = [r for r in results if r["timesteps"] == 1024]
    assert final and all(math.isfinite(r[key]) for r in final for key in PHYSICS_METRICS)
    # the killed trial went on from its checkpoint as train.py --resume does
    assert killed is not None, "no trial could be killed mid-run"
    resumed = next(Path(r["run_folder"]) for r in rows if Path(r["run_folder"]).resolve().parent.name == killed[0])
    import yaml

    config = yaml.safe_load((resumed / "config.yml").read_text())
    assert config["status"] == "completed" and config["num_timesteps"] == 1024
    assert config["resumed"] and config["resumed"][0]["from_steps"] <= killed[1]
    lines = (resumed / "command.txt").read_text().splitlines()
    assert len(lines) == 2 and "--resume" in lines[1]
