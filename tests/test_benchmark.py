"""The benchmark's suites (frozen), its done-time metric (against hand-made histories), its statistics (against
closed forms and scipy), the lower bound, and the plug-in of a controller defined outside the repository."""

import dataclasses
import math
import sys
import textwrap

import numpy as np
import pytest
from scipy import stats

from agents.evaluation import benchmark as bm
from agents.evaluation import done as dn
from agents.evaluation import statistics as st
from agents.evaluation import suites


# ---- suites ---------------------------------------------------------------------------------------------------------
def test_every_suite_matches_its_frozen_digest():
    """A changed scenario (or a changed registered env argument it runs with) must come with a version bump and new
    digests (python -m agents.evaluation.suites --digests)."""
    for name, suite in suites.SUITES.items():
        assert suite.digest() == suites.SUITE_DIGESTS[name], (
            f"suite {name!r} changed: bump its version and update SUITE_DIGESTS")


def test_a_scenario_digest_covers_options_seed_and_the_registered_env_arguments(monkeypatch):
    s = suites.get_suite("field").scenarios[0]
    base = s.digest()
    assert suites.Scenario(**{**s.__dict__, "seed": s.seed + 1}).digest() != base
    assert suites.Scenario(**{**s.__dict__, "options": {**s.options, "target": 3.0}}).digest() != base
    import gymnasium as gym
    spec = gym.spec("LadleCraneField-v0")
    monkeypatch.setitem(spec.kwargs, "hoist_max_speed", 0.3)
    assert s.digest() != base


def test_every_scenario_can_be_done_by_a_controller_that_learns_of_a_knock_when_it_happens():
    """No scenario ends before a causal controller could be done: its lower bound leaves the DONE_HOLD before the
    horizon, and no knock that takes the payload out of the done test comes later than FIELD_KNOCK_MARGIN before
    the horizon (field v1's mixed/5, seed offset 5 of the mixed family, had one at 116.7 s)."""
    from agents.evaluation.done import DONE_HOLD

    for suite in suites.SUITES.values():
        for s in suite.scenarios:
            config, episode = s.episode()
            assert suites.lower_bound(config, episode) + DONE_HOLD <= s.horizon, s.name
            assert suites.late_knocks(config, episode, s.horizon) == [], s.name
    mixed = [s for s in suites.get_suite("field").scenarios if s.family == "mixed"]
    v1_mixed_5 = dataclasses.replace(mixed[0], seed=mixed[0].seed + 5)
    config, episode = v1_mixed_5.episode()
    late = suites.late_knocks(config, episode, v1_mixed_5.horizon)
    assert len(late) == 1 and abs(late[0] - 116.7) < 0.05
    assert suites.FIELD_MIXED_SEED_OFFSETS == (0, 1, 2, 3, 4, 6, 7, 8)


def test_a_knock_after_the_horizon_does_not_bound_the_done_time():
    """knock_parked/0's knock at 70 s bounds its done time in the suite (120 s), not in a 20 s smoke run (--quick),
    where it never happens: there the bound is the move's, below the horizon (so no negative excess)."""
    s = next(s for s in suites.get_suite("field").scenarios if s.name == "knock_parked/0")
    config, episode = s.episode()
    assert suites.lower_bound(config, episode) == 70.0
    short = dataclasses.replace(s, horizon=20.0)
    config, episode = short.episode()
    assert 0.0 < suites.lower_bound(config, episode) < 20.0 - dn.DONE_HOLD


def test_the_quick_smoke_run_gives_every_scenario_the_horizon_its_bound_needs():
    """evaluate.py --suite --quick cuts horizons to 20 s but never below the scenario's lower bound + the hold (+10 s):
    a hoist of 4 m at 0.15 m/s or a 24 m move cannot be done in 20 s, and their excess would be negative."""
    from agents.evaluation.suite_report import QUICK_HORIZON, quick_scenario

    horizons = {}
    for s in suites.get_suite("field").scenarios:
        q = quick_scenario(s)
        config, episode = q.episode()
        assert QUICK_HORIZON <= q.horizon <= s.horizon
        assert suites.lower_bound(config, episode) + dn.DONE_HOLD <= q.horizon, s.name
        horizons[s.family] = q.horizon
    assert horizons["short_forward"] == QUICK_HORIZON and horizons["hoist_up"] > 35.0


def test_field_suite_has_every_family_the_benchmark_names_and_unique_scenarios():
    suite = suites.get_suite("field")
    assert set(suite.families) == {"hoist_up", "hoist_down", "long_forward", "long_reverse", "short_forward",
                                   "short_reverse", "drive", "camera", "length_offset", "payload_heavy",
                                   "payload_light", "knock_moving", "knock_parked", "initial_swing", "mixed"}
    digests = [s.digest() for s in suite.scenarios]
    assert len(set(digests)) == len(digests)
    assert all(s.env_id == "LadleCraneField-v0" and s.horizon == 120.0 for s in suite.scenarios)
    with pytest.raises(ValueError, match="unknown suite"):
        suites.get_suite("nope")


def test_evaluation_seeds_are_disjoint_from_every_training_seed():
    """Training draws its seed below 2^31 (agents.learning.experiment) and offsets it by the env index, 10 000 (its
    evaluation env) and the steps already trained; all of that stays below the evaluation seeds."""
    import inspect

    from agents.learning import experiment

    seeds = [s.seed for suite in suites.SUITES.values() for s in suite.scenarios]
    assert min(seeds) >= suites.EVALUATION_SEED_BASE
    source = inspect.getsource(experiment)
    assert "% (2**31)" in source and "plan.seed + 10_000" in source
    assert 2**31 + 10_000 + 10**9 < suites.EVALUATION_SEED_BASE


# ---- the done time ----------------------------------------------------------------------------------------------
def test_done_time_is_the_start_of_the_last_run_of_done_samples():
    t = np.arange(10.0)
    assert dn.done_time(t, [0, 0, 1, 1, 0, 1, 1, 1, 1, 1], hold=4.0) == 5.0
    assert dn.done_time(t, [1] * 10) == 0.0
    assert math.isnan(dn.done_time(t, [1] * 9 + [0]))  # not done at the end: never done
    # done only for the last 3 s: it passes through the band, it is not done (hold 5 s)
    assert math.isnan(dn.done_time(t, [0] * 6 + [1] * 4))
    assert dn.done_time(t, [0] * 4 + [1] * 6) == 4.0
    with pytest.raises(ValueError):
        dn.done_time(t, [1, 1])


def test_done_mask_needs_trolley_payload_and_rope_in_the_band_and_still():
    target = 10.0
    ok = dict(target=target, trolley_position=10.01, trolley_velocity=0.0, payload_position=9.99,
              payload_velocity=0.01, rope_error=0.0, rope_rate=0.0)
    assert dn.done_mask(**ok)
    for key, bad in (("trolley_position", 10.03), ("trolley_velocity", 0.03), ("payload_position", 9.97),
                     ("payload_velocity", -0.021), ("rope_error", 0.05), ("rope_rate", 0.03)):
        assert not dn.done_mask(**{**ok, key: bad}), key


def test_done_time_of_a_hand_made_swing_that_decays_into_the_band():
    """Trolley parked at the target from t = 0; the payload swings 5 cm * exp(-t/10) about it: it stays within
    2 cm once 5 exp(-t/10) cos < 2 for good, computed here from the envelope's last crossing."""
    t = np.linspace(0.0, 60.0, 60001)
    omega = 1.3
    amp = 0.05 * np.exp(-t / 10.0)
    xp = 10.0 + amp * np.cos(omega * t)
    vp = np.gradient(xp, t)
    mask = dn.done_mask(10.0, np.full_like(t, 10.0), np.zeros_like(t), xp, vp)
    d = dn.done_time(t, mask)
    # the position band alone: the last time |amp cos| > 0.02; the speed band: |amp omega sin| > 0.02
    outside = (np.abs(xp - 10.0) > 0.02) | (np.abs(vp) > 0.02)
    assert d == pytest.approx(t[np.flatnonzero(outside)[-1] + 1])
    assert 0.05 * math.exp(-d / 10.0) * omega < 0.0205 + 1e-3 or 0.05 * math.exp(-d / 10.0) < 0.0205


def test_payload_speed_adds_the_hoist_and_swing_terms():
    assert dn.payload_speed(0.5, 0.0, 0.1, 6.0, 0.2) == pytest.approx(0.5 + 0.6)
    th = 0.3
    assert dn.payload_speed(0.0, th, 0.0, 6.0, 0.2) == pytest.approx(0.2 * math.sin(th))


def test_command_total_variation_tail_error_and_effort():
    assert dn.command_total_variation([0.0, 0.5, -0.5, -0.5]) == pytest.approx(1.5)
    t = np.linspace(0.0, 10.0, 1001)
    assert dn.tail_mean_error(t, np.where(t >= 4.0, 10.1, 0.0), 10.0) == pytest.approx(0.1, abs=1e-3)
    assert dn.effort_u2(t, np.full_like(t, 0.5)) == pytest.approx(2.5)


# ---- statistics ---------------------------------------------------------------------------------------------------
def test_restricted_mean_counts_never_done_as_the_horizon():
    assert st.restricted_mean([10.0, math.nan, 30.0], 100.0) == pytest.approx(140.0 / 3)
    assert st.restricted_mean([150.0], 100.0) == 100.0


def test_paired_bootstrap_is_seeded_and_covers_the_mean_difference():
    rng = np.random.default_rng(1)
    a = rng.normal(10.0, 1.0, 40)
    b = a - 0.5 + rng.normal(0.0, 0.1, 40)
    r1 = st.paired_bootstrap(a, b, seed=3)
    assert r1 == st.paired_bootstrap(a, b, seed=3)
    assert r1["low"] < 0.5 < r1["high"] and r1["mean"] == pytest.approx(np.mean(a - b))
    # the percentile interval of the mean is close to the normal-theory one for 40 pairs
    se = np.std(a - b, ddof=1) / math.sqrt(40)
    assert r1["high"] - r1["low"] == pytest.approx(2 * 1.96 * se, rel=0.15)


def test_clopper_pearson_against_the_beta_quantiles_and_the_edges():
    low, high = st.clopper_pearson(7, 10)
    assert low == pytest.approx(stats.beta.ppf(0.025, 7, 4)) and high == pytest.approx(stats.beta.ppf(0.975, 8, 3))
    assert st.clopper_pearson(0, 10)[0] == 0.0 and st.clopper_pearson(10, 10)[1] == 1.0


def test_mcnemar_exact_counts_discordant_pairs():
    a = [True] * 8 + [False] * 2 + [True] * 5
    b = [False] * 8 + [True] * 2 + [True] * 5
    r = st.mcnemar_exact(a, b)
    assert (r["a_only"], r["b_only"]) == (8, 2)
    assert r["p_value"] == pytest.approx(2 * stats.binom.cdf(2, 10, 0.5))
    assert st.mcnemar_exact([True], [True])["p_value"] == 1.0


# ---- the lower bound ----------------------------------------------------------------------------------------------
def test_trolley_time_bound_is_bang_coast_bang():
    assert suites.trolley_time_bound(24.0, 0.5, 1.2) == pytest.approx(24.0 / 1.2 + 1.2 / 0.5)
    assert suites.trolley_time_bound(1.0, 0.5, 1.2) == pytest.approx(2.0 * math.sqrt(1.0 / 0.5))
    assert suites.trolley_time_bound(-24.0, 0.5, 1.2) == suites.trolley_time_bound(24.0, 0.5, 1.2)


def test_trolley_time_bound_with_an_end_speed_is_reached_by_its_own_profile():
    """The bound with an end speed: a rigid trolley that accelerates at a_max to v_max (or a peak), cruises and
    brakes at a_max from the latest moment covers exactly the distance at exactly the end speed in that time
    (integrated here step by step), and it is shorter than the rest-to-rest time."""
    a, v, vf = 0.5, 1.2, 0.02
    for d in (23.98, 1.5, 0.0003):
        t_bound = suites.trolley_time_bound(d, a, v, vf)
        assert t_bound < suites.trolley_time_bound(d, a, v) + 1e-12
        # simulate: full acceleration until braking at a_max would just end at vf at distance d
        h = 1e-5
        x = speed = t = 0.0
        while True:
            brake = (speed * speed - vf * vf) / (2 * a) if speed > vf else 0.0
            if x + brake >= d and speed >= vf:
                acc = -a
            else:
                acc = a if speed < v else 0.0
            speed = min(speed + acc * h, v)
            x += speed * h
            t += h
            if x >= d - 1e-9 and (speed <= vf + a * h or acc > 0):
                break
        assert t == pytest.approx(t_bound, abs=2e-3)


def test_lower_bound_adds_the_dead_time_and_takes_the_hoist_when_it_is_slower():
    from crane_env.envs.config import EnvConfig
    from crane_env.envs.resets import Episode
    from crane_env.physics.params import CraneParams

    cfg = EnvConfig(hoist_max_speed=0.15, hoist_max_acceleration=0.2)
    p = CraneParams()
    trolley = Episode(p, 2.25, 26.25, 0.0, drive_delay=0.2, rope_start=5.7, rope_target=5.7)
    assert suites.lower_bound(cfg, trolley, tolerance=0.0) == pytest.approx(22.4 + 0.2)
    tol = 0.02
    assert suites.lower_bound(cfg, trolley) == pytest.approx(
        suites.trolley_time_bound(24.0 - tol, cfg.max_acceleration, cfg.max_speed, tol) + 0.2)
    assert suites.lower_bound(cfg, trolley) < 22.4 + 0.2
    hoist = Episode(p, 10.0, 11.0, 0.0, rope_start=4.0, rope_target=8.0)
    assert suites.lower_bound(cfg, hoist, tolerance=0.0) == pytest.approx(4.0 / 0.15 + 0.15 / 0.2)
    assert suites.lower_bound(cfg, hoist) == pytest.approx(
        suites.trolley_time_bound(4.0 - tol, 0.2, 0.15, tol))
    parked = Episode(p, 13.0, 13.0, 0.0, rope_start=5.7, rope_target=5.7)
    assert suites.lower_bound(cfg, parked) == 0.0


def test_lower_bound_counts_a_knock_the_payload_cannot_be_done_across():
    """1500 N s on 20 t is 0.075 m/s, more than the 2 x 0.02 m/s a done payload may change plus what the rope can
    do over the 0.2 s knock: the bound is the knock's time.  On 40 t (0.0375 m/s) it is not."""
    import dataclasses

    from crane_env.envs.config import EnvConfig
    from crane_env.envs.resets import Episode
    from crane_env.physics.params import CraneParams

    cfg = EnvConfig()
    light = Episode(CraneParams(payload_mass=20000.0), 13.0, 13.0, 0.0, knocks=((70.0, -1500.0),))
    assert suites.lower_bound(cfg, light) == 70.0
    heavy = Episode(CraneParams(payload_mass=40000.0), 13.0, 13.0, 0.0, knocks=((70.0, -1500.0),))
    assert suites.lower_bound(cfg, heavy) == 0.0
    moving = dataclasses.replace(light, target=26.25, start=2.25, knocks=((8.0, 1500.0),))
    assert suites.lower_bound(cfg, moving) == suites.lower_bound(cfg, dataclasses.replace(moving, knocks=()))


# ---- the plug-in ------------------------------------------------------------------------------------------------
def test_a_controller_from_outside_the_repository_plugs_in(tmp_path, monkeypatch):
    """A module outside the repository defines a factory; load_factory finds it by 'module:name' and
    evaluate_controller runs it on a (cut-down) suite through the vector env."""
    (tmp_path / "outside_controller.py").write_text(textwrap.dedent('''
        import numpy as np

        class Hold:
            """Commands nothing: the payload never reaches the target."""
            def __init__(self, env):
                self.n_actions = env.single_action_space.shape[0]
                self.seen = env.config.observed
            def predict(self, obs, state=None, episode_start=None, deterministic=True):
                return np.zeros((obs.shape[0], self.n_actions), np.float32), state

        def make_controller(env):
            return Hold(env)
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    factory = bm.load_factory("outside_controller:make_controller")
    suite = suites.get_suite("ideal")
    small = suites.Suite("ideal", suite.version, tuple(s for s in suite.scenarios if s.family == "nominal"))
    small = suites.Suite("ideal", 1, (suites.Scenario(**{**small.scenarios[0].__dict__, "horizon": 6.0}),))
    rows = bm.evaluate_controller(factory, small, name="hold", physics_dt=0.02)
    assert len(rows) == 1 and rows[0].controller == "hold" and not rows[0].done
    assert rows[0].excess == pytest.approx(6.0 - rows[0].lower_bound)
    assert rows[0].peak_swing_deg == pytest.approx(0.0, abs=1e-9)
    for bad in ("no_colon", "outside_controller:missing", ":x"):
        with pytest.raises(ValueError):
            bm.load_factory(bad)
    sys.modules.pop("outside_controller", None)


def test_suite_results_files_are_the_same_bytes_on_a_rerun_and_carry_their_provenance(tmp_path):
    """Two runs of the same controllers on the same (cut-down) suite write identical files; the JSON names the
    suite version and digest, every scenario's digest, the metric code's hash and the command."""
    import dataclasses
    import json

    from agents.evaluation import suite_report as sr

    full = suites.get_suite("field")
    picked = [dataclasses.replace(s, horizon=6.0) for s in full.scenarios if s.family in ("drive", "camera")][:3]
    small = suites.Suite("field", full.version, tuple(picked))
    factories = sr.controller_factories("lqr,zero", [], small)
    outputs = []
    for run in ("a", "b"):
        rows = sr.run_suite(small, factories, physics_dt=0.02, batch=2)
        text = sr.markdown(small, rows, "lqr")
        prov = sr.provenance(small, ["evaluate.py", "--suite", "field"], 0.02)
        files = sr.write_results(tmp_path / run, small, rows, "lqr", prov, text)
        outputs.append([f.read_bytes() for f in files])
    assert outputs[0] == outputs[1]
    data = json.loads((tmp_path / "a" / "field_results.json").read_text())
    prov = data["provenance"]
    assert prov["suite_version"] == full.version and prov["suite_digest"] == small.digest()
    assert prov["scenario_digests"] == {s.name: s.digest() for s in picked}
    assert prov["metric_code_hash"] == bm.metric_code_hash() and prov["command"][:2] == ["evaluate.py", "--suite"]
    assert {r["controller"] for r in data["rows"]} == {"lqr", "zero"} and len(data["rows"]) == 6
    assert [r["controller"] for r in data["leaderboard"]] and data["paired"]["zero"]["delivered"]["p_value"] <= 1.0


def test_the_worked_example_plugs_in_by_its_module_name():
    """examples/plugin_controller.py, named as on the command line, runs on a field scenario."""
    import dataclasses
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = "examples.plugin_controller:make_controller"
    import importlib.util

    loc = importlib.util.spec_from_file_location("examples.plugin_controller", root / "examples" /
                                                 "plugin_controller.py")
    module = importlib.util.module_from_spec(loc)
    loc.loader.exec_module(module)
    sys.modules["examples.plugin_controller"] = module
    try:
        factory = bm.load_factory(spec)
        scenario = dataclasses.replace(suites.get_suite("field").scenarios[0], horizon=8.0)
        rows = bm.evaluate_controller(factory, suites.Suite("field", 1, (scenario,)), name="pd", physics_dt=0.02)
        assert rows[0].controller == "pd" and rows[0].peak_swing_deg > 0.0 and rows[0].command_tv > 0.0
    finally:
        sys.modules.pop("examples.plugin_controller", None)


def test_evaluate_suite_writes_plots_timing_and_names_the_policies_it_cannot_run(tmp_path, monkeypatch, capsys):
    """``evaluate.py --suite field``: the results files, the wall-clock timing file and both plots; a shipped
    policy trained on LadleCrane-v0's observation is a 'not run' row naming the quantity the field env does not
    sense; the kept histories agree with the rows; --update-readme refuses a quick run."""
    import dataclasses
    import importlib
    import json
    from types import SimpleNamespace

    from agents.evaluation import suite_report as sr
    from agents.evaluation.entries import learned_entries

    full = suites.get_suite("field")
    picked = tuple(dataclasses.replace(s, horizon=6.0) for s in full.scenarios if s.name in ("drive/0", "camera/0"))
    monkeypatch.setattr(suites, "get_suite", lambda name: suites.Suite("field", full.version, picked))
    out = tmp_path / "out"

    def run(*, quick=False, update_readme=False, policies="ppo_direct", controllers="zero,lqr"):
        args = SimpleNamespace(suite="field", quick=quick, out=str(out), update_readme=update_readme,
                               physics_dt=0.02, controllers=controllers, reference=None, batch=16, no_plots=False)
        learned = learned_entries(policies, importlib.import_module("agents.learning.policy"))
        return sr.suite_main(args, ["--suite", "field"], learned)

    assert run() == 0
    text = capsys.readouterr().out
    assert "| - | ppo_direct | not run: it observes midspan_deflection" in text
    assert "| lqr |" in text and "decision mean [ms]" in text
    for name in ("field_results.csv", "field_results.json", "field_report.md", "field_timing.json",
                 "plots/field_done_times.png", "plots/field_histories.png"):
        assert (out / name).stat().st_size > 0, name
    timing = json.loads((out / "field_timing.json").read_text())["controllers"]
    assert set(timing) == {"zero", "lqr"} and all(t["decision_ms_mean"] > 0.0 for t in timing.values())
    histories: dict = {}
    rows = bm.evaluate_controller(sr.controller_factories("lqr", [], suites.Suite("field", 1, picked))[0][1],
                                  suites.Suite("field", 1, picked), name="lqr", physics_dt=0.02,
                                  histories=histories, history_scenarios={"camera/0"})
    assert list(histories) == [("lqr", "camera/0")]
    h = histories[("lqr", "camera/0")]
    assert h["time"].size == h["command"].size == 61 and h["time"][-1] == pytest.approx(6.0)
    assert h["lower_bound"] == next(r.lower_bound for r in rows if r.scenario == "camera/0")
    assert run(quick=True, update_readme=True, policies="none", controllers="zero") == 2


def test_a_policy_trained_on_the_field_env_is_run_on_the_field_suite_and_skipped_on_the_ideal_one():
    """What a learned policy observes comes from its training env's registration when its env arguments do not
    name ``observed``: a LadleCraneField-v0 policy runs on the field suite, not on the ideal one."""
    from types import SimpleNamespace

    from agents.evaluation import suite_report as sr

    class Field:
        env_id = "LadleCraneField-v0"

        def predict(self, obs, state=None, episode_start=None, deterministic=True):  # pragma: no cover
            return np.zeros((len(obs), 1), np.float32), state

    entry = SimpleNamespace(name="field_policy", env_kwargs={"episode_time_limit": 60.0}, predictor=Field(),
                            notes=())
    skipped: list = []
    assert [n for n, _, _ in sr.controller_factories("none", [entry], suites.get_suite("field"), skipped)] == \
        ["field_policy"] and skipped == []
    assert sr.controller_factories("none", [entry], suites.get_suite("ideal"), skipped) == []
    assert skipped and skipped[0][0] == "field_policy"
