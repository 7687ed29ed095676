"""evaluate.py: its fine-step runner is the env's physics, and a tiny run writes every output."""

import csv
import json
import sys
import types
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import evaluate  # noqa: E402
from agents import ConstantController, LQRController, ShapedController  # noqa: E402
from crane_env import LadleCraneEnv  # noqa: E402


def test_fine_step_runner_reproduces_the_control_rate_env_exactly():
    """Stepping control_dt = physics_dt with the action held for 0.1 s is the env with control_dt = 0.1 s."""
    ctrl = LQRController()
    scenario = dict(evaluate.NOMINAL, rope_length=8.0, initial_swing_angle=0.03, target=15.0)
    hist, failure = evaluate.run_episode(ctrl, scenario, physics_dt=0.02, horizon=20.0)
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
    scenarios = evaluate.random_scenarios(3, 7)
    for ctrl in (LQRController(), ShapedController("zvd")):
        batched = list(evaluate.run_episodes(ctrl, scenarios, physics_dt=0.02, horizon=12.0, batch=3))
        assert len(batched) == 3
        for sc, (hist, failure) in zip(scenarios, batched):
            single, _ = evaluate.run_episode(ctrl, sc, physics_dt=0.02, horizon=12.0)
            assert failure is None and hist.rope_length == sc["rope_length"] and hist.target == sc["target"]
            for key in evaluate._RECORD_KEYS[1:]:
                np.testing.assert_array_equal(getattr(hist, key), getattr(single, key), err_msg=key)


def test_random_scenarios_are_paired_and_in_range():
    a, b = evaluate.random_scenarios(50, 3), evaluate.random_scenarios(50, 3)
    assert a == b and a != evaluate.random_scenarios(50, 4)
    lp = np.array([s["rope_length"] for s in a])
    assert lp.min() >= 3.0 and lp.max() <= 12.0
    assert all(8.0 <= s["target"] <= 26.25 and abs(s["initial_swing_angle"]) <= 0.05 for s in a)


def test_summary_mean_std_and_student_t_interval():
    s = evaluate.summarise([1.0, 2.0, 3.0, 4.0, float("nan")])
    assert s["n"] == 4 and s["n_missing"] == 1 and s["mean"] == 2.5
    assert s["std"] == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    half = 3.182446305284263 * s["std"] / 2.0  # t(0.975, 3) = 3.1824
    assert s["ci95_high"] - s["mean"] == pytest.approx(half)


def test_quick_run_writes_csv_json_markdown_and_plots(tmp_path, capsys):
    rc = evaluate.main(["--quick", "--policies", "none", "--controllers", "trapezoid_1.2,zvd,lqr",
                        "--n-episodes", "2", "--sweep-points", "2", "--horizon", "30", "--out", str(tmp_path)])
    assert rc == 0
    printed = capsys.readouterr().out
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


def test_missing_shipped_policy_is_skipped_with_a_note(tmp_path, capsys, monkeypatch):
    def load_policy(name):
        raise FileNotFoundError(f"no shipped {name.upper()} policy: agents/policies/{name}.zip does not exist")

    monkeypatch.setitem(sys.modules, "agents.learning.policy",
                        types.SimpleNamespace(SHIPPED=("ppo",), load_policy=load_policy))
    rc = evaluate.main(["--quick", "--controllers", "zero", "--n-episodes", "0", "--sweep-points", "0",
                        "--no-plots", "--horizon", "10", "--out", str(tmp_path)])
    assert rc == 0
    assert "shipped policy 'ppo' skipped" in capsys.readouterr().out


def test_learned_policy_runs_in_its_own_env_settings(tmp_path, capsys, monkeypatch):
    policy = ConstantController(1.0, max_speed=0.6)
    policy.dynamics_kwargs = {"max_speed": 0.6, "control_dt": 0.2, "physics_dt": 0.02}
    monkeypatch.setitem(sys.modules, "agents.learning.policy",
                        types.SimpleNamespace(SHIPPED=("ppo",), load_policy=lambda name: policy))
    rc = evaluate.main(["--quick", "--controllers", "none", "--n-episodes", "0", "--sweep-points", "0",
                        "--no-plots", "--horizon", "10", "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "ppo: runs in its own training env settings" in out
    doc = json.loads((tmp_path / "evaluation.json").read_text())
    assert doc["nominal"]["ppo"]["peak_trolley_speed"] == pytest.approx(0.6)


def test_bad_arguments_give_a_clear_error(tmp_path, capsys):
    assert evaluate.main(["--quick", "--controllers", "pid", "--out", str(tmp_path)]) == 2
    assert "unknown controller 'pid'" in capsys.readouterr().err
    assert evaluate.main(["--quick", "--physics-dt", "0.03", "--policies", "none", "--out", str(tmp_path)]) == 2
    assert "--physics-dt" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="cannot load policy"):
        evaluate.main(["--quick", "--policies", str(tmp_path / "nope.zip"), "--out", str(tmp_path)])


def test_policy_check_tool_prints_the_target_figures(capsys):
    from agents.learning import policy_check as mod

    assert mod.main(["zv_fast,trapezoid_1.2", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and out[0].startswith("zv_fast") and "delivered 2/2" in out[0]
    # the trapezoid's nominal residual swing, the figure the target is set against
    assert "residual 0.28" in out[1]
