"""The evaluation (agents.evaluation and the evaluate.py command line): its fine-step runner is the env's
physics, and a tiny run writes every output, into the folder asked for and nowhere else."""

import csv
import json
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from agents import ConstantController, LQRController, ShapedController
from agents.control.controllers import BASELINE_NAMES
from agents.evaluation import entries, report, runner, scenarios
from agents.evaluation.metrics import paired_differences, summarise
from crane_env import LadleCraneEnv
from crane_env.envs.spec import NOMINAL_MOVE

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args, cwd=ROOT):
    """``python evaluate.py ARGS`` as a subprocess from ``cwd``."""
    return subprocess.run([sys.executable, str(ROOT / "evaluate.py"), *args], cwd=cwd, capture_output=True,
                          text=True, env={**__import__("os").environ, "MPLBACKEND": "Agg"}, timeout=600)


def _git_status():
    return subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT, capture_output=True,
                          text=True, check=True).stdout


def test_fine_step_runner_reproduces_the_control_rate_env_exactly():
    """Stepping control_dt = physics_dt with the action held for 0.1 s is the env with control_dt = 0.1 s."""
    ctrl = LQRController()
    scenario = dict(scenarios.NOMINAL, rope_length=8.0, initial_swing_angle=0.03, target=15.0)
    hist, failure = runner.run_episode(ctrl, scenario, physics_dt=0.02, horizon=20.0)
    assert failure is None and len(hist.t) == 1001
    env = LadleCraneEnv(physics_dt=0.02, terminate_on_delivery=False)
    obs, info = env.reset(options=scenario)
    for k in range(200):
        action, _ = ctrl.predict(obs)
        obs, _, _, _, info = env.step(action)
        j = 5 * (k + 1)
        assert hist.t[j] == pytest.approx(info["time"], abs=1e-12)
        for key in ("trolley_position", "trolley_velocity", "swing_angle", "midspan_deflection",
                    "cabin_acceleration"):
            assert getattr(hist, key)[j] == info[key], (key, k)


def test_batched_runner_gives_the_single_env_histories_bit_for_bit():
    cases = scenarios.random_scenarios(3, 7)
    for ctrl in (LQRController(), ShapedController("zvd")):
        batched = list(runner.run_episodes(ctrl, cases, physics_dt=0.02, horizon=12.0, batch=3))
        assert len(batched) == 3
        for sc, (hist, failure) in zip(cases, batched):
            single, _ = runner.run_episode(ctrl, sc, physics_dt=0.02, horizon=12.0)
            assert failure is None and hist.rope_length == sc["rope_length"] and hist.target == sc["target"]
            for key in runner.RECORD_KEYS[1:]:
                np.testing.assert_array_equal(getattr(hist, key), getattr(single, key), err_msg=key)


def test_random_scenarios_are_paired_and_in_range():
    a, b = scenarios.random_scenarios(50, 3), scenarios.random_scenarios(50, 3)
    assert a == b and a != scenarios.random_scenarios(50, 4)
    lp = np.array([s["rope_length"] for s in a])
    assert lp.min() >= 3.0 and lp.max() <= 12.0
    assert all(8.0 <= s["target"] <= 26.25 and abs(s["initial_swing_angle"]) <= 0.05 for s in a)


def test_summary_mean_std_and_student_t_interval():
    s = summarise([1.0, 2.0, 3.0, 4.0, float("nan")])
    assert s["n"] == 4 and s["n_missing"] == 1 and s["mean"] == 2.5
    assert s["std"] == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    half = 3.182446305284263 * s["std"] / 2.0  # t(0.975, 3) = 3.1824
    assert s["ci95_high"] - s["mean"] == pytest.approx(half)


def test_nominal_scenario_is_the_env_spec_nominal_move():
    assert scenarios.NOMINAL == NOMINAL_MOVE
    assert list(scenarios.NOMINAL) == list(scenarios.SCENARIO_KEYS)
    sweep = scenarios.rope_sweep_scenarios(4)
    assert [s["rope_length"] for s in sweep] == [3.0, 6.0, 9.0, 12.0]
    assert all(dict(s, rope_length=scenarios.NOMINAL["rope_length"]) == scenarios.NOMINAL for s in sweep)


def test_paired_differences_are_reference_minus_other():
    per = {"a": [{"residual_swing": 1.0, "settle_time": 2.0, "transfer_time": 3.0}] * 2,
           "b": [{"residual_swing": 0.5, "settle_time": 2.5, "transfer_time": float("nan")}] * 2}
    d = paired_differences(per, "a", ["a", "b"])
    assert set(d) == {"b"} and d["b"]["residual_swing"]["mean"] == 0.5 and d["b"]["settle_time"]["mean"] == -0.5
    assert d["b"]["transfer_time"]["n"] == 0 and d["b"]["transfer_time"]["n_missing"] == 2


def test_quick_run_writes_csv_json_markdown_and_plots(tmp_path):
    res = _cli("--quick", "--policies", "none", "--controllers", "trapezoid_1.2,zvd,lqr", "--n-episodes", "2",
               "--sweep-points", "2", "--horizon", "30", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    printed = res.stdout
    assert "| controller | transfer [s]" in printed and "| lqr |" in printed
    rows = list(csv.DictReader(open(tmp_path / "evaluation.csv")))
    assert len(rows) == 3 * (1 + 2 + 2)
    # paired: every controller ran the same randomised scenarios
    ropes = {}
    for r in rows:
        if r["scenario"] == "random":
            ropes.setdefault(r["episode"], set()).add(r["rope_length"])
    assert len(ropes) == 2 and all(len(v) == 1 for v in ropes.values())
    doc = json.loads((tmp_path / "evaluation.json").read_text())
    assert set(doc["random_summary"]) == {"trapezoid_1.2", "zvd", "lqr"}
    assert doc["random_summary"]["lqr"]["residual_swing"]["n"] == 2
    assert doc["config"]["physics_dt"] == 0.02 and doc["config"]["horizon"] == 30.0
    assert (tmp_path / "evaluation.md").read_text().startswith("# LadleCrane-v0 evaluation")
    for png in ("nominal_time_histories.png", "residual_swing_vs_rope_length.png"):
        data = (tmp_path / "plots" / png).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10000


def test_quick_run_from_the_repository_root_writes_only_into_a_scratch_folder():
    """No --out: a fresh scratch folder (its path printed); results/, the README and the work tree untouched."""
    before = _git_status()
    readme = (ROOT / "README.md").read_text()
    res = _cli("--quick", "--policies", "none", "--controllers", "zvd", "--n-episodes", "1", "--sweep-points", "0",
               "--horizon", "10", "--no-plots")
    assert res.returncode == 0, res.stderr
    assert _git_status() == before and (ROOT / "README.md").read_text() == readme
    folder = Path(res.stderr.split("note: output folder ", 1)[1].splitlines()[0])
    assert folder.is_dir() and ROOT not in folder.resolve().parents
    assert (folder / "evaluation.md").read_text().startswith("# LadleCrane-v0 evaluation")


def test_readme_block_only_with_the_flag_and_an_output_inside_the_repository(tmp_path):
    res = _cli("--quick", "--policies", "none", "--controllers", "zvd", "--n-episodes", "0", "--sweep-points",
               "0", "--horizon", "10", "--no-plots", "--update-readme", "--out", str(tmp_path))
    assert res.returncode == 2 and "--update-readme needs --out inside" in res.stderr


def test_readme_block_names_the_command_and_the_report_folder():
    ev = runner.evaluate([entries.Entry("zvd", ShapedController("zvd"))], [], [], seed=0, physics_dt=0.02,
                         horizon=10.0)
    config = {"command": ["evaluate.py", "--out", "results", "--update-readme"], "n_episodes": 0, "seed": 0}
    block = report.readme_block(ev, config, ev.summary(), "results")
    assert block.startswith("Printed by `python evaluate.py --out results --update-readme` (full report: "
                            "[results/evaluation.md](results/evaluation.md)")
    assert "| zvd |" in block and "Randomised set" not in block


def test_controllers_help_lists_every_baseline():
    res = _cli("--help")
    assert res.returncode == 0
    flat = " ".join(res.stdout.split())
    for name in BASELINE_NAMES:
        assert name in flat, name


def _learning(load_policy, shipped=("ppo",), files=("ppo",)):
    def resolve_policy_files(name):
        if name not in files:
            raise FileNotFoundError(f"no shipped {name.upper()} policy")
        return Path(f"{name}.zip"), None

    return types.SimpleNamespace(SHIPPED=shipped, load_policy=load_policy, resolve_policy_files=resolve_policy_files)


def test_a_policy_that_is_not_shipped_is_left_out_quietly(capsys):
    def load_policy(name):
        raise AssertionError(f"{name} has no files: it must not be loaded")

    assert entries.learned_entries("shipped", _learning(load_policy, shipped=("ppo", "sac"), files=())) == []
    assert capsys.readouterr().out == ""


def test_a_shipped_policy_that_fails_to_load_is_skipped_with_a_note(capsys):
    def load_policy(name):
        raise ValueError(f"agents/policies/{name}.zip: not a readable Stable-Baselines3 model file")

    assert entries.learned_entries("shipped", _learning(load_policy)) == []
    assert "shipped policy 'ppo' skipped" in capsys.readouterr().out
    with pytest.raises(entries.PolicyLoadError, match="cannot load policy 'ppo'"):
        entries.learned_entries("ppo", _learning(load_policy))


def test_learned_policy_runs_in_its_own_env_settings():
    policy = ConstantController(1.0, max_speed=0.6)
    policy.dynamics_kwargs = {"max_speed": 0.6, "control_dt": 0.2, "physics_dt": 0.02}
    (entry,) = entries.learned_entries("shipped", _learning(lambda name: policy))
    assert entry.name == "ppo" and entry.control_dt == 0.2 and entry.env_kwargs == {"max_speed": 0.6}
    assert any(n.startswith("runs in its own training env settings") for n in entry.notes)
    ev = runner.evaluate([entry], [], [], seed=0, physics_dt=0.02, horizon=10.0)
    assert ev.nominal_rows[0]["peak_trolley_speed"] == pytest.approx(0.6)


def test_baseline_entries_all_none_and_unknown():
    assert [e.name for e in entries.baseline_entries("all")] == list(BASELINE_NAMES)
    assert entries.baseline_entries("none") == []
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        entries.baseline_entries("pid")


def test_bad_arguments_give_a_clear_error(tmp_path):
    res = _cli("--quick", "--controllers", "pid", "--out", str(tmp_path))
    assert res.returncode == 2 and "unknown controller 'pid'" in res.stderr
    res = _cli("--quick", "--physics-dt", "0.03", "--policies", "none", "--out", str(tmp_path))
    assert res.returncode == 2 and "--physics-dt" in res.stderr
    res = _cli("--quick", "--policies", str(tmp_path / "nope.zip"), "--out", str(tmp_path))
    assert res.returncode == 2 and "cannot load policy" in res.stderr
    assert list(tmp_path.iterdir()) == []


def test_policy_check_tool_prints_the_target_figures(capsys):
    from agents.learning import policy_check as mod

    assert mod.main(["zv_fast,trapezoid_1.2", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and out[0].startswith("zv_fast") and "delivered 2/2" in out[0]
    # the trapezoid's nominal residual swing, the figure the target is set against
    assert "residual 0.28" in out[1]


def test_policy_check_runs_as_a_module():
    res = subprocess.run([sys.executable, "-m", "agents.learning.policy_check", "--help"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and "python -m agents.learning.policy_check" in res.stdout
