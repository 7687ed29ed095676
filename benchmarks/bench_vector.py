"""Throughput of the batched LadleCrane vector env, side by side with Gymnasium's numpy-batched CartPole; the
field conditions (LadleCraneField-v0 beside LadleCrane-v0 at B = 256 and 1024, serial and threaded kernels, and
where their time goes: each condition alone, counted and timed); PPO training speed with the batched SB3 adapter
against DummyVecEnv; and the kernel's cost per physics substep against the machine's scalar arithmetic bound.
Prints everything; writes docs/vector_env.md and README.md's block only when asked.

    .venv/bin/python benchmarks/bench_vector.py --out docs/vector_env.md --update-readme   # the committed figures
    .venv/bin/python benchmarks/bench_vector.py --quick    # shorter timings, same tables, print only
    .venv/bin/python benchmarks/bench_vector.py --quick --skip-ppo   # without the PPO runs (minutes)

Every timing is the best of ``--repeats`` runs (the machine is shared; the best run is the least disturbed one)
and the median is printed beside it.  Actions are sampled before the timed loops.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import math
import os
import platform
import re
import statistics
import sys
import time
from pathlib import Path

import numpy as np


import gymnasium as gym
from numba import njit

import crane_env  # noqa: F401
from crane_env import CraneParams, TrapezoidalProfile
from crane_env.docblocks import update_readme_block
from crane_env.envs import kernel, rewards, spec
from crane_env.physics import equations as model
from crane_env.physics import newmark
from crane_env.physics import params as params_mod
from crane_env.physics.simulate import simulate_kernel
from crane_env.envs.vector_env import DEFAULT_PARALLEL_THRESHOLD, LadleCraneVectorEnv, select_threading_layer

BATCHES = (1, 64, 1024, 4096)
TARGET_STEPS_PER_S = 500_000


def best_of(fn, repeats, clock=time.perf_counter):
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times), statistics.median(times)


def fmt(x, digits=0):
    return f"{x:,.{digits}f}"


class Report:
    def __init__(self):
        self.lines: list[str] = []

    def __call__(self, text=""):
        print(text, flush=True)
        self.lines.append(text)

    def table(self, header, rows):
        self("| " + " | ".join(header) + " |")
        self("|" + "|".join("---" for _ in header) + "|")
        for r in rows:
            self("| " + " | ".join(str(c) for c in r) + " |")
        self()


# ---- 1. env-steps/s ----------------------------------------------------------------------------------------------
def steps_for(b, seconds, per_step_guess):
    return max(20, int(seconds / (per_step_guess * b)))


def bench_crane(b, seconds, repeats, env_id="LadleCrane-v0", **kwargs):
    env = gym.make_vec(env_id, num_envs=b, vectorization_mode="vector_entry_point", **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(64, *env.action_space.shape)).astype(np.float32)
    env.step(actions[0])
    n = steps_for(b, seconds, 2e-6 if b > 8 else 2e-5)

    def run():
        for i in range(n):
            env.step(actions[i & 63])

    best, med = best_of(run, repeats)
    used = env.unwrapped.kernel_in_use
    env.close()
    return n * b / best, n * b / med, used


def bench_cartpole(b, seconds, repeats):
    env = gym.make_vec("CartPole-v1", num_envs=b, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 2, size=(64, b)).astype(env.action_space.dtype)
    env.step(actions[0])
    n = steps_for(b, seconds, 5e-8 if b > 8 else 5e-6)

    def run():
        for i in range(n):
            env.step(actions[i & 63])

    best, med = best_of(run, repeats)
    env.close()
    return n * b / best, n * b / med


def kernel_commands(env, n_samples=64, seed=0):
    """(n_samples, B, 2) random commands [m/s^2] for the kernel's ``cmd`` argument: column 0 the trolley's,
    uniform in +-a_max as the env makes them from random actions; column 1 the hoist's (used with hoist_control
    only), uniform in +-its maximum."""
    rng = np.random.default_rng(seed)
    cmds = rng.uniform(-1.0, 1.0, size=(n_samples, env.num_envs, 2))
    cmds[..., 0] *= env.max_acceleration
    cmds[..., 1] *= env.config.hoist_max_acceleration
    return cmds


def bench_kernel_only(b, seconds, repeats, kern, clock=time.perf_counter, env_kwargs=None):
    """The compiled step alone on the vector env's arrays (no Python-side work), same kind of actions;
    ``env_kwargs``: the env's arguments (e.g. ``spec.FIELD_KWARGS``; default LadleCrane-v0's)."""
    env = LadleCraneVectorEnv(b, **(env_kwargs or {}))
    env.reset(seed=0)
    cmds = kernel_commands(env)
    env._batch.settings[:, kernel.SET_MAX_STEPS] = 1e12  # never truncate inside the timing
    n = steps_for(b, seconds, 2e-6 if b > 8 else 2e-5)
    args = env._batch.kernel_args  # (pk, state, cmd, settings, ...): cmd is replaced by the sampled commands

    def run():
        for i in range(n):
            kern(args[0], args[1], cmds[i & 63], *args[3:])

    kern(args[0], args[1], cmds[0], *args[3:])
    best, med = best_of(run, repeats, clock)
    return n * b / best, best / n


def trig_section(rep, seconds, repeats, b=1024):
    """The envs' default ``fast_trig=True`` (the equations' sine and cosine from the inline ``trig.sin_cos``)
    against ``fast_trig=False`` (libm's), side by side: the serial chunked kernel alone in CPU time (which other
    processes on the machine do not inflate) and ``make_vec`` in wall time, the two settings in turn, twice,
    best of each."""
    rep(f"## The inline sine and cosine (`fast_trig`, the default) against the C library's, B = {b}")
    rep()
    rows = []
    for env_id, kwargs in (("LadleCrane-v0", {}), ("LadleCraneField-v0", dict(spec.FIELD_KWARGS))):
        cpu = {True: 0.0, False: 0.0}
        wall = {True: 0.0, False: 0.0}
        for _ in range(2):
            for fast in (False, True):
                rate, _ = bench_kernel_only(b, seconds, repeats, kernel.env_step_serial, clock=time.process_time,
                                            env_kwargs={**kwargs, "fast_trig": fast})
                cpu[fast] = max(cpu[fast], rate)
                wall[fast] = max(wall[fast], bench_crane(b, seconds, repeats, env_id, fast_trig=fast)[0])
        rows.append((env_id, fmt(cpu[False]), fmt(cpu[True]), f"{cpu[True] / cpu[False]:.2f}", fmt(wall[False]),
                     fmt(wall[True]), f"{wall[True] / wall[False]:.2f}"))
    rep.table(("env", "serial kernel, CPU time: False steps/s", "True", "ratio", "make_vec, wall: False", "True",
               "ratio"), rows)
    rep("The serial chunked kernel alone (`kernel.env_step_serial`, steps per CPU-second) and "
        "`gymnasium.make_vec(env_id, num_envs=B, vectorization_mode=\"vector_entry_point\", fast_trig=...)` "
        "(wall clock, the kernel the env chooses), alternating the two settings.  `fast_trig=False` computes the "
        "numbers of `physics.simulate` (and of the envs before session 9) to the last bit; `True` differs from "
        "them at round-off (at most 4e-13 relative over the reference episodes, `tests/test_reference.py`).")
    rep()


def bench_reset_row(repeats):
    """Cost of one sub-env autoreset (``_reset_rows``: draw_episode from the row's generator + reset_row)."""
    out = {}
    for env_id in ("LadleCrane-v0", "LadleCraneRandom-v0", "LadleCraneField-v0"):
        env = gym.make_vec(env_id, num_envs=256, vectorization_mode="vector_entry_point")
        env.reset(seed=0)
        rows = np.arange(256)
        nones = [None] * 256
        best, _ = best_of(lambda env=env, rows=rows, nones=nones: env.unwrapped._reset_rows(rows, nones, nones),
                          repeats)
        out[env_id] = best / 256
    return out


# ---- 2. PPO ------------------------------------------------------------------------------------------------------
def bench_ppo(timesteps, repeats, n_envs=16):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecEnvWrapper

    from agents.learning.sb3_vec_env import make_batched_vec_env

    torch.set_num_threads(1)

    class StepTimer(VecEnvWrapper):
        def __init__(self, venv):
            super().__init__(venv)
            self.seconds = 0.0

        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            t0 = time.perf_counter()
            out = self.venv.step_wait()
            self.seconds += time.perf_counter() - t0
            return out

    makers = {
        "batched (BatchedCraneVecEnv)": lambda: make_batched_vec_env(n_envs, seed=0),
        "batched, full_info=True (as train.py)": lambda: make_batched_vec_env(n_envs, seed=0, full_info=True),
        "DummyVecEnv over Monitor(gym.make)": lambda: make_vec_env("LadleCrane-v0", n_envs=n_envs, seed=0),
    }
    hyper = dict(n_steps=256, batch_size=256, n_epochs=4, learning_rate=3e-4, seed=0, device="cpu", verbose=0)
    results = {name: [] for name in makers}
    for _ in range(repeats):  # alternate, so that load changes hit both alike
        for name, make in makers.items():
            env = StepTimer(make())
            model_ = PPO("MlpPolicy", env, **hyper)
            t0, c0 = time.perf_counter(), time.process_time()
            model_.learn(total_timesteps=timesteps)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            results[name].append((timesteps / wall, env.seconds, wall, model_.num_timesteps, timesteps / cpu))
            env.close()
    return results, hyper


# ---- 3. operation count of the physics substep -------------------------------------------------------------------
_FLOP_KINDS = ("add", "sub", "mul", "div", "neg")


class _Counter(collections.Counter):
    def flops(self):
        return sum(self[k] for k in _FLOP_KINDS)


_COUNT = _Counter()


def _binop(kind, name):
    def f(a, b):
        _COUNT[kind] += 1
        return _F(getattr(float, name)(a, float(b)))

    return f


def _cmp(name):
    def f(a, b):
        _COUNT["compare"] += 1
        return getattr(float, name)(a, float(b))

    return f


class _F(float):
    """A float that counts the arithmetic done on it (the compiled kernels run as Python on these)."""

    __add__ = _binop("add", "__add__")
    __radd__ = _binop("add", "__radd__")
    __sub__ = _binop("sub", "__sub__")
    __rsub__ = _binop("sub", "__rsub__")
    __mul__ = _binop("mul", "__mul__")
    __rmul__ = _binop("mul", "__rmul__")
    __truediv__ = _binop("div", "__truediv__")
    __rtruediv__ = _binop("div", "__rtruediv__")
    __lt__ = _cmp("__lt__")
    __le__ = _cmp("__le__")
    __gt__ = _cmp("__gt__")
    __ge__ = _cmp("__ge__")
    __eq__ = _cmp("__eq__")
    __ne__ = _cmp("__ne__")
    __hash__ = float.__hash__

    def __neg__(self):
        _COUNT["neg"] += 1
        return _F(-float(self))

    def __abs__(self):
        _COUNT["abs"] += 1
        return _F(abs(float(self)))


class _Math:
    pi = math.pi
    inf = math.inf

    @staticmethod
    def sin(x):
        _COUNT["sin/cos"] += 1
        return _F(math.sin(x))

    @staticmethod
    def cos(x):
        _COUNT["sin/cos"] += 1
        return _F(math.cos(x))

    @staticmethod
    def exp(x):
        _COUNT["exp/log/sqrt"] += 1
        return _F(math.exp(x))

    @staticmethod
    def log(x):
        _COUNT["exp/log/sqrt"] += 1
        return _F(math.log(x))

    @staticmethod
    def sqrt(x):
        _COUNT["exp/log/sqrt"] += 1
        return _F(math.sqrt(x))

    @staticmethod
    def floor(x):
        return math.floor(x)

    @staticmethod
    def isfinite(x):
        _COUNT["isfinite"] += 1
        return math.isfinite(x)


def _obj(a):
    o = np.empty(a.shape, dtype=object)
    for idx in np.ndindex(a.shape):
        o[idx] = _F(a[idx])
    return o


#: The modules whose numba functions count_operations runs as Python.
_KERNEL_MODULES = (params_mod, model, newmark, spec, rewards, kernel)


@contextlib.contextmanager
def _kernels_as_python(counting_math=True):
    """Every numba function of the core modules swapped for its ``py_func`` (and, with ``counting_math``, their
    ``math`` for the counting shim) for the duration, then restored; numpy's uint64 overflow warnings (the noise
    hash wraps on purpose) silenced."""
    saved = []
    for mod in _KERNEL_MODULES:
        for name, val in list(vars(mod).items()):
            if hasattr(val, "py_func"):
                saved.append((mod, name, val))
                setattr(mod, name, val.py_func)
        if counting_math and hasattr(mod, "math"):
            saved.append((mod, "math", mod.math))
            mod.math = _Math
    try:
        with np.errstate(over="ignore"):
            yield
    finally:
        for mod, name, val in saved:
            setattr(mod, name, val)


def _env_step_args(batch, cmd):
    """The crane-by-crane kernel's arguments (``batch.row_kernel_args``, as kernel.env_step_rows_serial takes them:
    the same arithmetic as the chunked step, crane by crane) as copies, with the
    commands ``cmd`` (B, 2): float64 arrays as counting floats, ``ctrl`` and the other dtypes (the float32
    observations, the int64 flags) as plain arrays (what the kernel only writes or reads as integers)."""
    args = []
    for a in batch.row_kernel_args:
        if a is batch.cmd:
            args.append(_obj(np.asarray(cmd, dtype=np.float64)))
        elif a is batch.ctrl or a.dtype != np.float64:
            args.append(a.copy())
        else:
            args.append(_obj(a))
    return tuple(args)


def _moving_batch(env_kwargs, steps=3, seed=0):
    """A single LadleCraneEnv (``env_kwargs``) after ``steps`` compiled steps at half the trolley's a_max, and its
    batch (a state in motion)."""
    env = crane_env.LadleCraneEnv(**env_kwargs)
    env.reset(seed=seed)
    batch = env._batch
    for _ in range(steps):
        batch.cmd[0, 0] = 0.5 * env.max_acceleration
        batch.step()
    return env, batch


def count_operations():
    """Run the source of newmark_substep / _residual_and_solve / the env step as plain Python on counting floats.

    Every numba function of the core modules is swapped for its ``py_func`` and their ``math`` for a counting
    shim for the duration, then restored.  Counted: + - * / and negation on floating-point values, sin/cos,
    exp/log/sqrt, abs, comparisons.  Not counted: integer index arithmetic, and products of an integer loop index
    with pi (``(i + 1) * math.pi`` in the mode shapes: N products per mode evaluation that the compiler may
    hoist)."""
    env, batch = _moving_batch({})
    field_env, field_batch = _moving_batch(spec.FIELD_KWARGS, steps=6)
    with _kernels_as_python():
        n = env.params.n_modes
        m = n + 2
        pk = _obj(batch.pk[0])
        s = batch.state[0]
        y, dy, ddy = (_obj(c) for c in kernel._coordinates(s, m))
        work = _obj(np.zeros(model.work_size(n)))
        res, delta = _obj(np.zeros(m)), _obj(np.zeros(m))
        dt, beta, gamma = 0.02, 0.25, 0.5
        lp, zero = _F(s[kernel.S_L]), _F(0.0)  # constant pendulum length, no payload force
        counts = {}
        _COUNT.clear()
        x, v = s[kernel.S_X], s[kernel.S_V]
        model._residual_and_solve(pk, n, _F(x), _F(v), _F(0.25), lp, zero, zero, zero, y, dy, ddy, _F(gamma * dt),
                                  _F(beta * dt * dt), work, res, delta)
        counts["residual_and_solve (one Newton iteration's residual + structured solve)"] = _Counter(_COUNT)
        by_iters = {}
        for target_iters in (2, 3):
            # pick a tolerance that stops after the wanted number of iterations
            for tol in (1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
                yy, dyy, ddyy = (_obj(c) for c in kernel._coordinates(s, m))
                _COUNT.clear()
                it = model.newmark_substep(pk, _F(x + v * dt), _F(v + 0.25 * dt), _F(0.25), lp, zero, zero, zero,
                                           yy, dyy, ddyy, _F(dt), _F(beta), _F(gamma), _F(tol), 25, work)
                if it == target_iters:
                    by_iters[it] = _Counter(_COUNT)
                    break
        for it, c in sorted(by_iters.items()):
            counts[f"newmark_substep converging in {it} iterations"] = c
        _COUNT.clear()
        model.initial_acceleration(pk, _F(x), _F(v), _F(0.25), lp, zero, zero, zero, y, dy, ddy, work)
        counts["initial_acceleration (on a change of trolley acceleration)"] = _Counter(_COUNT)
        # a whole control step (5 substeps, new command) through the kernel's row function
        for name, e, b in (("LadleCrane-v0", env, batch), ("LadleCraneField-v0", field_env, field_batch)):
            args = _env_step_args(b, np.array([[-0.3 * e.max_acceleration, 0.0]]))
            ctrl, out = (args[next(i for i, a in enumerate(b.row_kernel_args) if a is which)]
                         for which in (b.ctrl, b.out))
            _COUNT.clear()
            kernel._env_step_one(0, *args)
            counts[f"whole env step of {name} (_env_step_one: {int(ctrl[kernel.C_NSUB])} substeps, new command, "
                   f"max {int(out[0, kernel.O_ITERS])} iterations)"] = _Counter(_COUNT)
        return counts, by_iters


def count_solves(env_kwargs, b=8, n_steps=100, warm_steps=0, seed=0):
    """What one env-step of a B-crane batch costs in the compiled kernel's own source, run as Python on counting
    floats over ``n_steps`` steps from ``started_batch`` (``warm_steps`` compiled steps after a reset) under the
    same random commands: per substep the mean Newton iterations and initial_acceleration solves (a re-solve
    wherever the trolley's or the pendulum length's acceleration changes), and per env-step the mean operation
    counts (a ``_Counter``)."""
    env, cmds = started_batch(env_kwargs, b, warm_steps, seed)
    calls = collections.Counter()
    with _kernels_as_python():
        solve, substep = kernel.initial_acceleration, kernel.newmark_substep

        def counted_solve(*a):
            calls["initial_acceleration"] += 1
            return solve(*a)

        def counted_substep(*a):
            it = substep(*a)
            calls["substeps"] += 1
            calls["iterations"] += max(it, 0)
            return it

        kernel.initial_acceleration, kernel.newmark_substep = counted_solve, counted_substep
        args = list(_env_step_args(env._batch, cmds[0]))
        k_cmd = next(i for i, a in enumerate(env._batch.row_kernel_args) if a is env._batch.cmd)
        _COUNT.clear()
        for i in range(warm_steps, warm_steps + n_steps):
            args[k_cmd] = _obj(cmds[i & 63])
            kernel.env_step_rows_serial(*args)  # the chunked step's arithmetic, crane by crane
        ops = _Counter({k: v / (n_steps * b) for k, v in _COUNT.items()})
    sub = max(calls["substeps"], 1)
    return calls["iterations"] / sub, calls["initial_acceleration"] / sub, ops


# ---- 4. machine arithmetic rates ---------------------------------------------------------------------------------
@njit(cache=False)  # not cached: its assembly is inspected
def _mul_add_chains(n, c):
    a0, a1, a2, a3, a4, a5 = c[0], c[1], c[2], c[3], c[4], c[5]
    a6, a7, a8, a9, a10, a11 = c[6], c[7], c[8], c[9], c[10], c[11]
    x0, x1, x2, x3, x4, x5 = c[12], c[13], c[14], c[15], c[16], c[17]
    x6, x7, x8, x9, x10, x11 = c[18], c[19], c[20], c[21], c[22], c[23]
    for _ in range(n):
        x0 = x0 * a0 + a1
        x1 = x1 * a1 + a2
        x2 = x2 * a2 + a3
        x3 = x3 * a3 + a4
        x4 = x4 * a4 + a5
        x5 = x5 * a5 + a6
        x6 = x6 * a6 + a7
        x7 = x7 * a7 + a8
        x8 = x8 * a8 + a9
        x9 = x9 * a9 + a10
        x10 = x10 * a10 + a11
        x11 = x11 * a11 + a0
    return x0 + x1 + x2 + x3 + x4 + x5 + x6 + x7 + x8 + x9 + x10 + x11


@njit(cache=False)
def _divisions(n, c):
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    for i in range(n):
        f = float(i)
        s0 += c[4] / (f + c[0])
        s1 += c[5] / (f + c[1])
        s2 += c[6] / (f + c[2])
        s3 += c[7] / (f + c[3])
    return s0 + s1 + s2 + s3


@njit(cache=False)
def _sincos(n, c):
    s = 0.0
    for i in range(n):
        x = c[0] + i * 1e-4
        s += math.sin(x) + math.cos(x)
    return s


def machine_rates(repeats):
    c = np.random.default_rng(0).uniform(0.5, 0.99, 24)
    c[1:12] = 1e-3
    rates = {}
    for name, fn, ops, n in (("scalar mul+add (12 independent chains)", _mul_add_chains, 24, 20_000_000),
                             ("division (4 independent)", _divisions, 4, 5_000_000),
                             ("sin or cos (libm call)", _sincos, 2, 2_000_000)):
        fn(10, c)
        best, _ = best_of(lambda fn=fn, n=n: fn(n, c), repeats)
        rates[name] = best / (n * ops) * 1e9  # ns per operation
    asm = "".join(_mul_add_chains.inspect_asm().values())
    packed = len(re.findall(r"\bv(?:mul|add|fmadd\w*)pd\b", asm))
    scalar = len(re.findall(r"\bv(?:mul|add|fmadd\w*)sd\b", asm))
    return rates, (scalar, packed)


def bench_substep(repeats):
    """ns per Newmark substep of one crane (the paper's trapezoidal move, dt = 0.02 s, one core), iterations."""
    p = CraneParams()
    prof = TrapezoidalProfile(start=2.25, end=26.25, v_max=1.2, accel_time=5.0)
    dt = 0.02
    t = np.arange(0.0, 30.0 + dt / 2, dt)
    xs, vs = prof.position(t), prof.velocity(t)
    accs = prof.acceleration(t[:-1] + dt / 2)
    pk = p.packed()
    m = p.n_modes + 2
    k = accs.shape[0]

    def run():
        y, dy, ddy = np.zeros(m), np.zeros(m), np.zeros(m)
        model.static_state(pk, xs[0], 0.0, y, dy)
        oy, ody, oddy = np.zeros((k + 1, m)), np.zeros((k + 1, m)), np.zeros((k + 1, m))
        iters = np.zeros(k + 1, dtype=np.int64)
        lengths, zeros = np.full(k + 1, pk[params_mod.P_ROPE]), np.zeros(k + 1)
        done = simulate_kernel(pk, xs, vs, accs, lengths, zeros, zeros, zeros, dt, 0.25, 0.5, 1e-10, 25, y, dy, ddy,
                               oy, ody, oddy, iters)
        run.iters = iters[1:done + 1]

    run()
    reps = 20

    def many():
        for _ in range(reps):
            run()

    best, _ = best_of(many, repeats)
    return best / (reps * k) * 1e9, float(run.iters.mean())


# ---- 5. the field conditions -------------------------------------------------------------------------------------
FIELD_BATCHES = (256, 1024)
#: LadleCraneField-v0's arguments (spec.FIELD_KWARGS) by field condition, for turning each on alone.
FIELD_CONDITIONS = {
    "drive dead time": ("drive_delay_range",),
    "drive lag": ("drive_time_constant_range",),
    "sensors": ("observed", "sensor_noise", "sensor_latency", "sensor_period"),
    "hoist": ("rope_length_range", "target_rope_length_range", "hoist_probability", "rope_length_limits",
              "hoist_max_speed", "hoist_max_acceleration"),
    "knocks": ("knock_rate", "knock_impulse_range", "episode_time_limit"),
    "episode ranges": ("start_range", "target_range", "payload_mass_range", "pendulum_length_offset_range",
                       "initial_swing_range", "initial_swing_rate_range"),
}
IDEAL_LABEL, FIELD_LABEL = "LadleCrane-v0 (none)", "LadleCraneField-v0 (all)"


def field_groups():
    """{field condition: the spec.FIELD_KWARGS arguments that make it}; arguments that FIELD_CONDITIONS does not
    name form one more group, "other" (so that a new field argument shows up here rather than being left out)."""
    field = dict(spec.FIELD_KWARGS)
    named = {k for keys in FIELD_CONDITIONS.values() for k in keys}
    groups = {name: tuple(k for k in keys if k in field) for name, keys in FIELD_CONDITIONS.items()}
    other = tuple(k for k in field if k not in named)
    if other:
        groups["other"] = other
    return groups


def field_configurations():
    """{label: env kwargs}: LadleCrane-v0, each field condition of LadleCraneField-v0 alone (``<condition> alone
    (arguments)``), all of them, and all but each one (``LadleCraneField-v0 without <condition>``)."""
    field = dict(spec.FIELD_KWARGS)
    groups = field_groups()
    configs = {IDEAL_LABEL: {}}
    for name, keys in groups.items():
        configs[f"{name} alone ({', '.join(keys)})"] = {k: field[k] for k in keys}
    configs[FIELD_LABEL] = field
    for name, keys in groups.items():
        configs[f"LadleCraneField-v0 without {name}"] = {k: v for k, v in field.items() if k not in keys}
    return configs


def started_batch(env_kwargs, b, warm_steps, seed=0):
    """A LadleCraneVectorEnv of ``b`` cranes (``env_kwargs``), reset (``seed``), never truncated, after
    ``warm_steps`` compiled steps of the random commands ``kernel_commands(env, seed=seed)`` (command i at step i
    mod 64): (env, commands); the next step takes command ``warm_steps`` mod 64."""
    env = LadleCraneVectorEnv(b, **env_kwargs)
    env.reset(seed=seed)
    env._batch.settings[:, kernel.SET_MAX_STEPS] = 1e12
    cmds = kernel_commands(env, seed=seed)
    args = env._batch.kernel_args
    for i in range(warm_steps):
        kernel.env_step_serial(args[0], args[1], cmds[i & 63], *args[3:])
    return env, cmds


def bench_configurations(configs, b, n_steps, rounds, warm_steps):
    """CPU seconds per env-step of the serial kernel alone, B = ``b`` cranes of each configuration
    (``started_batch``: ``warm_steps`` steps after a reset) over the next ``n_steps`` steps of random commands;
    the configurations interleaved over ``rounds`` rounds, each round restarting from the same state, each step
    timed on its own.  {label: (best, median)}: best = the sum over the window's steps of each step's fastest
    round (robust to the bursts of other processes' load, which on this machine last a second or two and
    double the step time), median = the median round."""
    setups = {}
    for label, kwargs in configs.items():
        env, cmds = started_batch(kwargs, b, max(warm_steps, 1))
        args = env._batch.kernel_args
        setups[label] = (cmds, args, [a.copy() for a in args])
    times = {label: np.zeros((rounds, n_steps)) for label in configs}
    clock = time.process_time
    for r in range(rounds):
        for label, (cmds, args, start) in setups.items():
            for a, a0 in zip(args, start):
                a[...] = a0
            row = times[label][r]
            for j in range(n_steps):
                c = cmds[(warm_steps + j) & 63]
                t0 = clock()
                kernel.env_step_serial(args[0], args[1], c, *args[3:])
                row[j] = clock() - t0
    return {label: (t.min(axis=0).sum() / (n_steps * b), float(np.median(t.sum(axis=1))) / (n_steps * b))
            for label, t in times.items()}


_gaussian, _measure, _record, _drive = kernel._gaussian, kernel._measure, kernel._record, kernel._drive
_trapezoid, _knock_force, _initial_acceleration = kernel._trapezoid, kernel._knock_force, model.initial_acceleration
UNIT_COSTS = ("_gaussian (one noise sample: 3 SplitMix64 hashes, Box-Muller's log, sqrt, cos)",
              "_measure (the sensors' reading, once per control step)",
              "_record (true quantities into the sensor history, every substep with sensors)",
              "_drive (dead time and lag, every substep with a drive)",
              "_trapezoid (the automatic hoist move, every substep while hoisting)",
              "_knock_force (every substep with knocks)",
              "initial_acceleration (a re-solve of ddy, wherever a substep's acceleration changes)")


@njit(cache=False)
def _unit_cost_loop(which, n, p, n_modes, s, st, ep, sens, q, wk, nsub, dt):
    """``n`` calls of the kernel piece number ``which`` (UNIT_COSTS order) on a field crane's rows."""
    m = n_modes + 2
    y = s[kernel.S_Y:kernel.S_Y + m]
    dy = s[kernel.S_Y + m:kernel.S_Y + 2 * m]
    ddy = s[kernel.S_Y + 2 * m:kernel.S_Y + 3 * m]
    acc = 0.0
    for i in range(n):
        if which == 0:
            acc += _gaussian(12345, i, 3)
        elif which == 1:
            _measure(st, ep, i * nsub, sens, q)
            acc += q[1]
        elif which == 2:
            _record(p, n_modes, s, ep, st, i, sens)
        elif which == 3:
            acc += _drive(st, ep, s, i, nsub, dt)
        elif which == 4:
            xh, vh = _trapezoid(i * 1e-5, 5.0, 7.5, 0.15, 0.2)
            acc += xh + vh
        elif which == 5:
            acc += _knock_force(st, ep, i % 2048, dt)
        else:
            _initial_acceleration(p, s[kernel.S_X] + i * 1e-12, s[kernel.S_V], s[kernel.S_A], s[kernel.S_L],
                                  s[kernel.S_LD], s[kernel.S_LDD], s[kernel.S_FP], y, dy, ddy, wk)
            acc += ddy[0]
    return acc


def bench_unit_costs(repeats):
    """CPU ns per call of each piece of the field conditions in the kernel (UNIT_COSTS), on the rows of a
    LadleCraneField-v0 crane (the one of 16 with the most knocks) after 30 steps, best round; and CPU ns per
    env-step of the serial kernel on those 16 cranes over 40 steps from that state, each step timed alone, each
    step's fastest round summed (as ``bench_configurations``); interleaved over ``repeats`` rounds (so that the
    pieces and the whole step meet the same machine).  Returns ({piece: ns}, env-step ns, that
    crane's knocks, substeps per control step).  The harness calls the kernel's private functions: if their
    arguments changed, it raises a numba TypingError naming the function."""
    env = LadleCraneVectorEnv(16, **spec.FIELD_KWARGS)
    env.reset(seed=0)
    for i in range(30):
        env.step(np.random.default_rng(i).uniform(-1.0, 1.0, size=(16, 1)))
    bt = env._batch
    b = int(np.argmax(bt.episode[:, kernel.EP_KNOCKS]))
    nsub, dt = int(bt.ctrl[kernel.C_NSUB]), float(bt.ctrl[kernel.C_DT])
    calls = {}
    for which, name in enumerate(UNIT_COSTS):
        n = 200_000 if which in (1, 6) else 1_000_000
        s, ep, sens, wk = bt.state[b].copy(), bt.episode[b].copy(), bt.sensors[b].copy(), bt.work[b].copy()
        q = np.zeros(spec.N_QUANTITIES)
        args = (which, n, bt.pk[b], env.params.n_modes, s, bt.settings[b], ep, sens, q, wk, nsub, dt)

        def call(args=args):
            _unit_cost_loop(*args)

        calls[name] = (call, n)
    kernel_args = bt.kernel_args
    start = [a.copy() for a in kernel_args]
    cmds = kernel_commands(env)
    n_steps = 40
    step_best = np.full(n_steps, math.inf)

    def steps():
        for a, a0 in zip(kernel_args, start):
            a[...] = a0
        for i in range(n_steps):
            t0 = time.process_time()
            kernel.env_step_serial(kernel_args[0], kernel_args[1], cmds[i & 63], *kernel_args[3:])
            step_best[i] = min(step_best[i], time.process_time() - t0)

    best = {}
    for call, _ in calls.values():
        call()  # compiled / loaded
    for _ in range(repeats):
        for name, (call, n) in calls.items():
            t0 = time.process_time()
            call()
            best[name] = min(best.get(name, math.inf), (time.process_time() - t0) / n * 1e9)
        steps()
    step_ns = step_best.sum() / (n_steps * env.num_envs) * 1e9
    return best, step_ns, int(bt.episode[b, kernel.EP_KNOCKS]), nsub


DOC_INTRO = """\
# The batched vector environment

`LadleCraneVectorEnv` (`crane_env/envs/vector_env.py`) steps B cranes with ONE call of the compiled kernel
(`crane_env.envs.kernel.env_step_serial` / `env_step_parallel`) on (B, ...) arrays: the very code the single
`LadleCraneEnv` runs with a batch of one, so there is no second copy of the physics.  Each row is reset by the
same plain functions as the single env (`crane_env.envs.resets.draw_episode` with that sub-env's own generator,
then `reset_row`), so for the same seeds and actions the vector env reproduces B single envs bit for bit
(`tests/test_vector_env.py`).

```python
import gymnasium as gym
import crane_env  # registers LadleCrane-v0 and its vector entry point

envs = gym.make_vec("LadleCrane-v0", num_envs=1024, vectorization_mode="vector_entry_point")
obs, infos = envs.reset(seed=0)            # sub-env i seeded with 0 + i, as SyncVectorEnv does
obs, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
```

* Autoreset: Gymnasium 1.x `NEXT_STEP` by default (`metadata["autoreset_mode"]`); `autoreset_mode=SAME_STEP`
  puts the last observation/info in `infos["final_obs"]` / `infos["final_info"]`; `DISABLED` with
  `reset(options={"reset_mask": mask})`.
* Time limits per sub-env: the env's `episode_time_limit` and, as `TimeLimit` does, `max_episode_steps` (900).
* Infos: dict of arrays with `"_key"` masks, the single env's keys; `physics_failure` only where a crane failed
  (that crane's episode terminates, the others run on).
* Bad actions (shape other than (B, 1) or (B,), NaN/inf) raise `ValueError` naming the env indices.
* Render: `render_mode="rgb_array"` renders sub-env 0 (`render()` returns a one-frame tuple).
* Kernel choice: serial below `parallel_threshold` (default {threshold}) cranes; from there on the env times both
  kernels and runs the faster one (on a machine busy with other processes the threaded kernel can be slower than
  the serial one).  The threaded kernel uses numba's `workqueue` threading layer, selected by
  `crane_env.envs.vector_env` unless you chose one (`NUMBA_THREADING_LAYER`): numba's OpenMP layer shares libgomp with
  torch and can undo `torch.set_num_threads(1)`, which makes PPO training many times slower on a busy machine.

Stable-Baselines3 (`agents/learning/sb3_vec_env.py`): `make_batched_vec_env(n_envs, seed, env_id, env_kwargs)` returns a
`BatchedCraneVecEnv`, an SB3 `VecEnv` that behaves as `DummyVecEnv` over `Monitor`-wrapped single envs
(`terminal_observation`, `TimeLimit.truncated`, Monitor-style `info["episode"]`), used by `train.py --vec batched`.

"""


# ---- main --------------------------------------------------------------------------------------------------------
def field_section(rep, seconds, repeats, quick):
    """The field conditions' tables: LadleCrane-v0 and LadleCraneField-v0 side by side at FIELD_BATCHES, then
    each field condition alone (CPU time and counts) and the unit costs of their kernel pieces.  Returns
    {(env_id, B): make_vec env-steps/s (best)}."""
    ids = ("LadleCrane-v0", "LadleCraneField-v0")
    kwargs = {"LadleCrane-v0": {}, "LadleCraneField-v0": dict(spec.FIELD_KWARGS)}
    rep("## Field conditions: LadleCrane-v0 and LadleCraneField-v0 side by side")
    rep()
    rows = []
    rates = {}
    for b in FIELD_BATCHES:
        res = {}
        for env_id in ids:  # back to back, so that load changes hit both alike
            best, med, used = bench_crane(b, seconds, repeats, env_id)
            serial, _ = bench_kernel_only(b, seconds, repeats, kernel.env_step_serial, env_kwargs=kwargs[env_id])
            threaded, _ = bench_kernel_only(b, seconds, repeats, kernel.env_step_parallel,
                                            env_kwargs=kwargs[env_id])
            res[env_id] = (best, med, used, serial, threaded)
            rates[(env_id, b)] = best
        for env_id in ids:
            best, med, used, serial, threaded = res[env_id]
            rows.append((b, env_id, fmt(best), fmt(med), used, fmt(serial), fmt(threaded), f"{threaded / serial:.2f}",
                         f"{best / res[ids[0]][0]:.2f}"))
    rep.table(("B", "env", "make_vec env-steps/s (best)", "(median)", "kernel chosen", "serial kernel alone",
               "threaded kernel alone", "threaded / serial", "/ LadleCrane-v0 (make_vec)"), rows)
    field_1024 = rates[("LadleCraneField-v0", 1024)]
    met = field_1024 >= TARGET_STEPS_PER_S
    rep(f"Target >= {fmt(TARGET_STEPS_PER_S)} env-steps/s for LadleCraneField-v0 at B = 1024 "
        f"(`gym.make_vec(\"LadleCraneField-v0\", num_envs=1024, vectorization_mode=\"vector_entry_point\")`): "
        f"**{'met' if met else 'NOT met'}** ({fmt(field_1024)}; LadleCrane-v0 {fmt(rates[('LadleCrane-v0', 1024)])}"
        f" in the same run).  Each timed window starts at a reset and covers the first "
        f"{steps_for(1024, seconds, 2e-6)} steps ({steps_for(1024, seconds, 2e-6) / 10:g} s) of the episodes, "
        "while most field episodes are still hoisting (a LadleCraneField-v0 episode runs up to 1200 steps).")
    rep()

    # -- each condition alone
    configs = field_configurations()
    b = 1024
    warm_steps = 100
    n_steps, rounds = (20, 5) if quick else (50, 15)
    count_b, count_steps = (2, 20) if quick else (4, 50)
    times = bench_configurations(configs, b, n_steps, rounds, warm_steps)
    counts = {label: count_solves(kw, count_b, count_steps, warm_steps) for label, kw in configs.items()}
    base = times[IDEAL_LABEL][0]
    base_ops = counts[IDEAL_LABEL][2]
    rows = []
    for label in configs:
        t, t_med = times[label]
        iters, solves, ops = counts[label]
        rows.append((label, fmt(1 / t), f"{t * 1e9:.0f}", f"{t_med * 1e9:.0f}", f"{t / base:.2f}",
                     f"{(t - base) * 1e9:+.0f}",
                     f"{iters:.2f}", f"{solves:.2f}", fmt(ops.flops()), f"{ops.flops() / base_ops.flops():.2f}",
                     f"{ops['div']:.0f}", f"{ops['sin/cos']:.0f}", f"{ops['exp/log/sqrt']:.0f}"))
    rep(f"### Where the time goes: each field condition alone (serial kernel alone, B = {b}, CPU time)")
    rep()
    rep.table(("configuration", "env-steps per CPU-s (best)", "ns per env-step (best)", "(median round)",
               "/ none", "extra ns",
               "Newton iterations per substep", "initial_acceleration solves per substep", "flops per env-step",
               "flops / none", "div", "sin/cos", "exp/log/sqrt"), rows)
    t_field = times[FIELD_LABEL][0]
    saved = {name: t_field - times[f"LadleCraneField-v0 without {name}"][0] for name in field_groups()}
    rep(f"LadleCraneField-v0 costs {(t_field - base) * 1e9:.0f} ns per env-step more than LadleCrane-v0 "
        f"({t_field / base:.2f}x).  Turning one condition off in LadleCraneField-v0 saves: "
        + ", ".join(f"{name} {ns * 1e9:+.0f} ns ({100 * ns / (t_field - base):.0f}% of that)"
                    for name, ns in sorted(saved.items(), key=lambda kv: -kv[1]))
        + f" (together {sum(saved.values()) * 1e9:.0f} ns of the {(t_field - base) * 1e9:.0f} ns; the difference "
        "is the conditions acting together, and noise).")
    rep()
    rep(f"Times: steps {warm_steps} to {warm_steps + n_steps} after a reset (seed 0, random commands, never "
        f"truncated: t = {warm_steps / 10:g} to {(warm_steps + n_steps) / 10:g} s of the episodes), the "
        f"configurations interleaved over {rounds} rounds, each step timed alone; best: each step's fastest "
        "round, summed; in CPU time (time taken by other processes does not count, but their sharing of the core, "
        "the caches and the memory bus does: on this shared machine bursts of load double the step time for a "
        "second or two, which the per-step best leaves out and the median round does not).  "
        f"Counts (load-independent): the kernel's own source run as Python on counting floats (`count_solves`: "
        f"the first {count_b} of those cranes over the same steps, under random commands of the same kind); a "
        "Newton iteration and an "
        "initial_acceleration solve are each one `_residual_and_solve` (~470 flops, see the operation counts "
        "below).")
    rep()
    unit, step_ns, knocks, nsub = bench_unit_costs(max(repeats, 3))
    rep.table(("kernel piece of the field conditions (one core, CPU time, best round)", "ns per call"),
              [(k, f"{v:.1f}") for k, v in unit.items()] + [("(the whole env-step of these cranes, serial kernel)",
                                                             f"{step_ns:.0f}")])
    it_field, solves_field, _ = counts[FIELD_LABEL]
    it_none, solves_none, _ = counts[IDEAL_LABEL]
    solve_ns = unit[UNIT_COSTS[6]]
    lag_label = next(label for label in configs if label.startswith("drive lag alone"))
    parts = (("the extra initial_acceleration re-solves", (solves_field - solves_none) * nsub * solve_ns,
              f"{solves_field:.2f} per substep against {solves_none:.2f} without field conditions and "
              f"{counts[lag_label][1]:.2f} with the drive lag alone, which changes the trolley's acceleration at "
              "every substep"),
             ("the extra Newton iterations", (it_field - it_none) * nsub * solve_ns,
              f"{it_field:.2f} against {it_none:.2f} per substep, each at the cost of a solve, an upper bound: "
              "iterations after the first reuse the mode shapes"),
             ("the sensors", unit[UNIT_COSTS[1]] + nsub * unit[UNIT_COSTS[2]], f"one _measure and {nsub} _record"),
             ("the drive's own arithmetic", nsub * unit[UNIT_COSTS[3]], f"{nsub} _drive"),
             ("the hoist move", nsub * unit[UNIT_COSTS[4]], f"{nsub} _trapezoid"),
             ("the knocks", nsub * unit[UNIT_COSTS[5]], f"{nsub} _knock_force"))
    rep(f"Pieces timed on a LadleCraneField-v0 crane's rows ({knocks} knocks in its episode), interleaved with the "
        f"whole serial env-step of its batch ({step_ns:.0f} ns).  The field conditions' additions to one env-step, "
        "from these unit costs and the counts above: "
        + "; ".join(f"{name} {ns:.0f} ns ({100 * ns / step_ns:.0f}% of the env-step; {how})"
                    for name, ns, how in parts)
        + f".  Together {sum(ns for _, ns, _ in parts):.0f} ns, "
        f"{100 * sum(ns for _, ns, _ in parts) / step_ns:.0f}% of the field env-step.")
    rep()
    return rates


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short timings")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--seconds", type=float, default=None, help="approximate length of one timed run")
    ap.add_argument("--ppo-timesteps", type=int, default=16384)
    ap.add_argument("--out", type=Path, default=None, help="write the report here too (e.g. docs/vector_env.md)")
    ap.add_argument("--update-readme", action="store_true",
                    help="write the summary into README.md's block bench_vector")
    ap.add_argument("--skip-ppo", action="store_true", help="leave out the PPO training timings (minutes)")
    args = ap.parse_args(argv)
    if args.skip_ppo and args.update_readme:
        ap.error("--update-readme needs the PPO timings (drop --skip-ppo)")
    repeats = args.repeats or (2 if args.quick else 5)
    seconds = args.seconds or (0.15 if args.quick else 0.6)
    rep = Report()
    # the layer the vector env picks when it first needs its threaded kernel; the kernel is called directly below
    select_threading_layer()

    import numba

    rep("# LadleCrane vector environment: benchmark")
    rep()
    rep(f"Generated by `benchmarks/bench_vector.py` on {time.strftime('%Y-%m-%d %H:%M')}: "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}, numba {numba.__version__}, gymnasium {gym.__version__}.  "
        f"Load average at start: {', '.join(f'{x:.2f}' for x in os.getloadavg())} (the machine is shared: "
        f"timings are the best of {repeats} runs, medians beside them).")
    rep()

    # -- serial vs parallel kernel
    rep("## Serial vs parallel kernel (compiled step alone, random actions every step)")
    rep()
    rows = []
    crossover = None
    first_table = {}
    for b in (1, 8, 32, 64, 128, 256, 512, 1024):
        s_rate, _ = bench_kernel_only(b, seconds / 2, repeats, kernel.env_step_serial)
        p_rate, _ = bench_kernel_only(b, seconds / 2, repeats, kernel.env_step_parallel)
        if crossover is None and p_rate > s_rate:
            crossover = b
        first_table[b] = max(s_rate, p_rate)
        rows.append((b, fmt(s_rate), fmt(p_rate), f"{p_rate / s_rate:.2f}"))
    rep.table(("B", "env_step_serial steps/s", "env_step_parallel steps/s", "parallel / serial"), rows)
    rep(f"First B where the threaded kernel wins in this run: {crossover}; the vector env switches at "
        f"`DEFAULT_PARALLEL_THRESHOLD = {DEFAULT_PARALLEL_THRESHOLD}` (numba threading layer "
        f"`{numba.threading_layer()}`, {numba.get_num_threads()} threads).")
    rep()

    # -- env-steps/s
    rep("## Env-steps per second (`gymnasium.make_vec(..., vectorization_mode=\"vector_entry_point\")`)")
    rep()
    rows = []
    crane_rates = {}
    cart_rates = {}
    kernel_rates = {}
    for b in BATCHES:
        c_best, c_med, used = bench_crane(b, seconds, repeats)
        k_rate, _ = bench_kernel_only(b, seconds, repeats,
                                      kernel.env_step_parallel if used == "parallel" else kernel.env_step_serial)
        cp_best, cp_med = bench_cartpole(b, seconds, repeats)
        crane_rates[b] = c_best
        cart_rates[b] = cp_best
        kernel_rates[b] = k_rate
        rows.append((b, fmt(c_best), fmt(c_med), used, fmt(k_rate), f"{100 * max(0.0, 1 - c_best / k_rate):.0f}%",
                     fmt(cp_best), fmt(cp_med), f"{cp_best / c_best:.0f}x"))
    rep.table(("B", "LadleCrane steps/s (best)", "(median)", "kernel chosen", "kernel alone", "Python share",
               "CartPole-v1 steps/s (best)", "(median)", "CartPole / LadleCrane"), rows)
    resets = bench_reset_row(repeats)
    rep("One LadleCrane env-step is 5 Newmark substeps of the coupled nonlinear model with a Newton solve each; "
        "one CartPole step is one explicit Euler step of 4 states.  \"Kernel alone\" times the compiled step on "
        "the same arrays without the Python wrapper (action checks, autoreset, info arrays).  The episodes here "
        "run 900 steps, so the timed windows hold few autoresets; one autoreset of a sub-env costs "
        + ", ".join(f"{v * 1e6:.0f} µs ({k})" for k, v in resets.items())
        + f", i.e. {100 * resets['LadleCrane-v0'] / 900 * crane_rates[1024]:.1f}% of the step time at B = 1024 "
        "when amortised over a 900-step episode.")
    rep()
    cpu_rate, _ = bench_kernel_only(1024, seconds, repeats, kernel.env_step_serial, clock=time.process_time)
    rep(f"Capacity of one core, in CPU time (which time taken by other processes on the machine does not "
        f"inflate): the serial kernel at B = 1024 runs {fmt(cpu_rate)} env-steps per CPU-second, so two idle "
        f"cores can give at most {fmt(2 * cpu_rate)} env-steps/s.")
    rep()
    met = crane_rates[1024] >= TARGET_STEPS_PER_S
    rep(f"Target >= {fmt(TARGET_STEPS_PER_S)} env-steps/s at B = 1024: "
        f"**{'met' if met else 'NOT met'}** ({fmt(crane_rates[1024])}).  The compiled step alone at B = 1024 ran "
        f"at {fmt(kernel_rates[1024])} here and at {fmt(first_table[1024])} (faster kernel) in the first table a "
        "minute earlier: on this shared machine such differences are the load changing between measurements.")
    rep()

    # -- field conditions
    field_rates = field_section(rep, seconds, repeats, args.quick)

    # -- the inline sine and cosine against libm's
    trig_section(rep, seconds, repeats)

    # -- substep cost vs arithmetic bound
    rep("## Cost of one physics substep against the scalar arithmetic bound (N = 5 modes)")
    rep()
    counts, by_iters = count_operations()
    rows = []
    for name, c in counts.items():
        rows.append((name, c.flops(), c["add"] + c["sub"], c["mul"], c["div"], c["neg"], c["sin/cos"],
                     c["exp/log/sqrt"], c["abs"], c["compare"]))
    rep.table(("operation count of", "flops", "add/sub", "mul", "div", "neg", "sin/cos", "exp/log/sqrt", "abs",
               "compare"), rows)
    rep("Counted by running the kernels' own source (numba `py_func`) on floats that count every operation "
        "(`count_operations` in the script): nothing is hand-copied.  Not counted: integer index arithmetic and "
        "the N products `(i + 1) * pi` per mode-shape evaluation.")
    rep()
    rates, packed = machine_rates(repeats)
    ns_sub, iters = bench_substep(repeats)
    lo = int(math.floor(iters))
    hi = min(lo + 1, max(by_iters))
    w = iters - lo
    c_lo, c_hi = by_iters.get(lo, by_iters[min(by_iters)]), by_iters[hi]

    def interp(key):
        return (1 - w) * (c_lo.flops() if key == "flops" else c_lo[key]) + \
            w * (c_hi.flops() if key == "flops" else c_hi[key])

    flops, divs, trig = interp("flops"), interp("div"), interp("sin/cos")
    other = flops - divs
    t_flop = rates["scalar mul+add (12 independent chains)"]
    t_div = rates["division (4 independent)"]
    t_trig = rates["sin or cos (libm call)"]
    bound_flops = flops * t_flop
    bound_mix = other * t_flop + divs * t_div + trig * t_trig
    rep.table(("machine rate (one core, measured)", "ns per operation"),
              [(k, f"{v:.3f}") for k, v in rates.items()])
    rep(f"The mul+add loop compiles to scalar instructions ({packed[0]} scalar and {packed[1]} packed SIMD "
        f"mul/add/fma instructions in its assembly), so {1 / t_flop:.1f} flop/ns is this core's scalar peak as "
        "numba reaches it.")
    rep()
    rep.table(("per substep (paper's trapezoid move, dt = 0.02 s, one core)", "value"), [
        ("measured time", f"{ns_sub:.0f} ns"),
        ("Newton iterations (mean)", f"{iters:.2f}"),
        ("flops (interpolated to that mean)", f"{flops:.0f}"),
        ("of which divisions / sin-cos calls", f"{divs:.0f} / {trig:.0f}"),
        ("achieved", f"{flops / ns_sub:.2f} flop/ns = {100 * bound_flops / ns_sub:.0f}% of the scalar flop peak"),
        ("bound: all flops at the mul+add rate", f"{bound_flops:.0f} ns"),
        ("bound: mul/add at peak + divisions + sin/cos at their measured cost", f"{bound_mix:.0f} ns "
         f"({100 * bound_mix / ns_sub:.0f}% of the measured time)"),
        ("sin/cos share of that bound", f"{100 * trig * t_trig / bound_mix:.0f}%"),
    ])
    per_it = next(iter(counts.values()))
    rep(f"Where the time goes: per Newton iteration `_residual_and_solve` makes {per_it['sin/cos']} libm sin/cos "
        f"calls (sin and cos of pi x_c / l_b for the mode shapes, sin and cos of theta) and {per_it['div']} "
        f"divisions (2N of them, k_i = (i + 1) pi / l_b and 1/(m_b + gamma dt C_i + beta dt^2 K_i), depend only "
        "on x_c and dt, which are fixed during the substep); at their measured costs they take "
        f"{100 * (divs * t_div + trig * t_trig) / ns_sub:.0f}% of the measured substep time, the {other:.0f} other "
        f"flops at the scalar peak {100 * other * t_flop / ns_sub:.0f}%.  Most of the remainder is not arithmetic: "
        "`perf record` of the serial kernel shows the atomic reference counting (NRT_incref/NRT_decref) of the "
        "array views the kernels create at every call (`pk[a:b]`, `work[a:b]`, `state[b]`, ...) as the largest "
        "single cost, ahead of libm sin/cos; the rest is the dependency chain of each Newton iteration (the 2x2 "
        "solve waits for all N-mode sums).  Dispatch and Python-side work are small at large B (the Python share above).  "
        "The kernels already evaluate the mode shapes, e_i and 1/Dg_i once per substep rather than per Newton "
        "iteration, index `pk` and `work` by offset instead of slicing views in `_residual_and_solve`, and inline "
        "the per-iteration functions; the views that remain are per-crane rows and the Newmark work vectors.")
    rep()

    # -- PPO
    if not args.skip_ppo:
        rep(f"## PPO training, {args.ppo_timesteps} timesteps, 16 envs, torch.set_num_threads(1)")
        rep()
        results, hyper = bench_ppo(args.ppo_timesteps, 1 if args.quick else 3)
        rows = []
        best, best_cpu = {}, {}
        for name, runs in results.items():
            fps = max(r[0] for r in runs)
            env_share = min(r[1] / r[2] for r in runs)
            best[name] = fps
            best_cpu[name] = max(r[4] for r in runs)
            rows.append((name, fmt(fps), fmt(statistics.median(r[0] for r in runs)), fmt(best_cpu[name]),
                         f"{100 * env_share:.0f}%", runs[0][3]))
        rep.table(("vec env", "frames/s (best)", "(median)", "frames per CPU-second (best)", "time in env.step",
                   "timesteps run"), rows)
        names = list(best)
        ratios = [best[nm] / best[names[-1]] for nm in names[:-1]]
        ratios_cpu = [best_cpu[nm] / best_cpu[names[-1]] for nm in names[:-1]]
        rep(f"PPO hyperparameters (all): {', '.join(f'{k}={v}' for k, v in hyper.items())}, MlpPolicy; runs "
            "alternate between the vec envs.  Batched / DummyVecEnv in wall-clock frames/s: "
            + ", ".join(f"**{r:.2f}x** ({nm})" for r, nm in zip(ratios, names))
            + "; in frames per CPU-second (not inflated by other processes): "
            + ", ".join(f"**{r:.2f}x**" for r in ratios_cpu)
            + f".  Target (no slower): **{'met' if min(ratios) >= 1.0 else 'NOT met'}** in wall-clock time, "
            f"**{'met' if min(ratios_cpu) >= 1.0 else 'NOT met'}** in CPU time.  At 16 envs the policy network's "
            "forward and backward passes, not the simulator, take most of the time.")
        rep()
    rep(f"Final load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())}.")

    if args.out is not None:
        out = args.out
        out.parent.mkdir(parents=True, exist_ok=True)
        head = ("<!-- generated by benchmarks/bench_vector.py; do not edit by hand -->\n")
        body = "\n".join(rep.lines).replace("# LadleCrane vector environment: benchmark", "## Benchmark", 1)
        body = re.sub(r"^(##+) ", r"#\1 ", body, flags=re.M).replace("### Benchmark", "## Benchmark", 1)
        intro = DOC_INTRO.replace("{threshold}", str(DEFAULT_PARALLEL_THRESHOLD))
        out.write_text(head + intro + body + "\n")
        print(f"\nwrote {out}")
    if args.update_readme:
        lines = ["| B | LadleCraneVectorEnv env-steps/s | CartPole-v1 vector env steps/s |", "|---|---|---|"]
        lines += [f"| {b} | {fmt(crane_rates[b])} | {fmt(cart_rates[b])} |" for b in BATCHES]
        lines += ["", f"Target >= {fmt(TARGET_STEPS_PER_S)} env-steps/s at B = 1024: "
                  f"**{'met' if met else 'NOT met'}** ({fmt(crane_rates[1024])}; one core's capacity "
                  f"{fmt(cpu_rate)} env-steps per CPU-second); with the field conditions (LadleCraneField-v0) "
                  f"{fmt(field_rates[('LadleCraneField-v0', 1024)])} at B = 1024 in the same run.  One physics "
                  f"substep: {ns_sub:.0f} ns for "
                  f"{flops:.0f} flops ({100 * bound_flops / ns_sub:.0f}% of the scalar flop peak; with divisions "
                  f"and sin/cos at their cost the arithmetic bound is {100 * bound_mix / ns_sub:.0f}% of the "
                  "measured time).  PPO with 16 envs, batched vs DummyVecEnv frames/s: "
                  + ", ".join(f"{r:.2f}x ({nm})" for r, nm in zip(ratios, names))
                  + " (target: no slower).  (from `benchmarks/bench_vector.py`, full report in "
                  "[docs/vector_env.md](docs/vector_env.md))"]
        if update_readme_block("bench_vector", "\n".join(lines)):
            print("updated README.md block bench_vector")
    return 0


if __name__ == "__main__":
    sys.exit(main())
