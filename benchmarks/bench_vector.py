"""Throughput of the batched LadleCrane vector env, side by side with Gymnasium's numpy-batched CartPole, PPO
training speed with the batched SB3 adapter against DummyVecEnv, and the kernel's cost per physics substep
against the machine's scalar arithmetic bound.  Prints everything; writes docs/vector_env.md and README.md's
block only when asked.

    .venv/bin/python benchmarks/bench_vector.py --out docs/vector_env.md --update-readme   # the committed figures
    .venv/bin/python benchmarks/bench_vector.py --quick    # shorter timings, same tables, print only

Every timing is the best of ``--repeats`` runs (the machine is shared; the best run is the least disturbed one)
and the median is printed beside it.  Actions are sampled before the timed loops.
"""

from __future__ import annotations

import argparse
import collections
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


def bench_crane(b, seconds, repeats, **kwargs):
    env = gym.make_vec("LadleCrane-v0", num_envs=b, vectorization_mode="vector_entry_point", **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, size=(64, b, 1)).astype(np.float32)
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


def bench_kernel_only(b, seconds, repeats, kern, clock=time.perf_counter):
    """The compiled step alone on the vector env's arrays (no Python-side work), same kind of actions."""
    env = LadleCraneVectorEnv(b)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    cmds = rng.uniform(-1.0, 1.0, size=(64, b)) * env.max_acceleration
    env._batch.settings[:, kernel.SET_MAX_STEPS] = 1e12  # never truncate inside the timing
    n = steps_for(b, seconds, 2e-6 if b > 8 else 2e-5)
    args = env._batch.kernel_args  # (pk, state, cmd, settings, ...): cmd is replaced by the sampled commands

    def run():
        for i in range(n):
            kern(args[0], args[1], cmds[i & 63], *args[3:])

    kern(args[0], args[1], cmds[0], *args[3:])
    best, med = best_of(run, repeats, clock)
    return n * b / best, best / n


def bench_reset_row(repeats):
    """Cost of one sub-env autoreset (``_reset_rows``: draw_episode from the row's generator + reset_row)."""
    out = {}
    for env_id in ("LadleCrane-v0", "LadleCraneRandom-v0"):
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
    def isfinite(x):
        _COUNT["isfinite"] += 1
        return math.isfinite(x)


def _obj(a):
    o = np.empty(a.shape, dtype=object)
    for idx in np.ndindex(a.shape):
        o[idx] = _F(a[idx])
    return o


def count_operations():
    """Run the source of newmark_substep / _residual_and_solve / the env step as plain Python on counting floats.

    Every numba function of the core modules is swapped for its ``py_func`` and their ``math`` for a counting
    shim for the duration, then restored.  Counted: + - * / and negation on floating-point values, sin/cos,
    abs, comparisons.  Not counted: integer index arithmetic, and products of an integer loop index with pi
    (``(i + 1) * math.pi`` in the mode shapes: N products per mode evaluation that the compiler may hoist)."""
    env = crane_env.LadleCraneEnv()
    env.reset(seed=0)
    batch = env._batch
    for _ in range(3):  # compiled, to a state in motion
        batch.cmd[0] = 0.5 * env.max_acceleration
        batch.step()
    mods = (params_mod, model, newmark, spec, rewards, kernel)
    saved = []
    for mod in mods:
        for name, val in list(vars(mod).items()):
            if hasattr(val, "py_func"):
                saved.append((mod, name, val))
                setattr(mod, name, val.py_func)
        if hasattr(mod, "math"):
            saved.append((mod, "math", mod.math))
            mod.math = _Math
    try:
        n = env.params.n_modes
        m = n + 2
        pk = _obj(batch.pk[0])
        s = batch.state[0]
        y, dy, ddy = (_obj(c) for c in kernel._coordinates(s, m))
        work = _obj(np.zeros(model.work_size(n)))
        res, delta = _obj(np.zeros(m)), _obj(np.zeros(m))
        dt, beta, gamma = 0.02, 0.25, 0.5
        counts = {}
        _COUNT.clear()
        x, v = s[kernel.S_X], s[kernel.S_V]
        model._residual_and_solve(pk, n, _F(x), _F(v), _F(0.25), y, dy, ddy, _F(gamma * dt),
                                  _F(beta * dt * dt), work, res, delta)
        counts["residual_and_solve (one Newton iteration's residual + structured solve)"] = _Counter(_COUNT)
        by_iters = {}
        for target_iters in (2, 3):
            # pick a tolerance that stops after the wanted number of iterations
            for tol in (1e-4, 1e-6, 1e-8, 1e-10, 1e-12):
                yy, dyy, ddyy = (_obj(c) for c in kernel._coordinates(s, m))
                _COUNT.clear()
                it = model.newmark_substep(pk, _F(x + v * dt), _F(v + 0.25 * dt), _F(0.25), yy, dyy, ddyy,
                                           _F(dt), _F(beta), _F(gamma), _F(tol), 25, work)
                if it == target_iters:
                    by_iters[it] = _Counter(_COUNT)
                    break
        for it, c in sorted(by_iters.items()):
            counts[f"newmark_substep converging in {it} iterations"] = c
        _COUNT.clear()
        model.initial_acceleration(pk, _F(x), _F(v), _F(0.25), y, dy, ddy, work)
        counts["initial_acceleration (on a change of trolley acceleration)"] = _Counter(_COUNT)
        # a whole control step (5 substeps, new command) through the kernel's row function
        ctrl = batch.ctrl.copy()
        obs = np.zeros_like(batch.obs)
        flags = np.zeros_like(batch.flags)
        args = (_obj(batch.pk), _obj(batch.state), _obj(np.array([-0.3 * env.max_acceleration])),
                _obj(batch.settings), _obj(batch.episode), ctrl, _obj(batch.weights), obs,
                _obj(np.zeros_like(batch.out)), flags, _obj(np.zeros_like(batch.work)),
                _obj(np.zeros_like(batch.backup)))
        out = args[8]
        _COUNT.clear()
        kernel._env_step_one(0, *args)
        counts[f"whole env step (_env_step_one: {int(ctrl[kernel.C_NSUB])} substeps, new command, max "
               f"{int(out[0, kernel.O_ITERS])} iterations)"] = _Counter(_COUNT)
        return counts, by_iters
    finally:
        for mod, name, val in saved:
            setattr(mod, name, val)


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
        done = simulate_kernel(pk, xs, vs, accs, dt, 0.25, 0.5, 1e-10, 25, y, dy, ddy, oy, ody, oddy, iters)
        run.iters = iters[1:done + 1]

    run()
    reps = 20

    def many():
        for _ in range(reps):
            run()

    best, _ = best_of(many, repeats)
    return best / (reps * k) * 1e9, float(run.iters.mean())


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
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short timings")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--seconds", type=float, default=None, help="approximate length of one timed run")
    ap.add_argument("--ppo-timesteps", type=int, default=16384)
    ap.add_argument("--out", type=Path, default=None, help="write the report here too (e.g. docs/vector_env.md)")
    ap.add_argument("--update-readme", action="store_true",
                    help="write the summary into README.md's block bench_vector")
    args = ap.parse_args(argv)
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

    # -- substep cost vs arithmetic bound
    rep("## Cost of one physics substep against the scalar arithmetic bound (N = 5 modes)")
    rep()
    counts, by_iters = count_operations()
    rows = []
    for name, c in counts.items():
        rows.append((name, c.flops(), c["add"] + c["sub"], c["mul"], c["div"], c["neg"], c["sin/cos"],
                     c["abs"], c["compare"]))
    rep.table(("operation count of", "flops", "add/sub", "mul", "div", "neg", "sin/cos", "abs", "compare"), rows)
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
        body = re.sub(r"^## ", "### ", body, flags=re.M).replace("### Benchmark", "## Benchmark", 1)
        intro = DOC_INTRO.replace("{threshold}", str(DEFAULT_PARALLEL_THRESHOLD))
        out.write_text(head + intro + body + "\n")
        print(f"\nwrote {out}")
    if args.update_readme:
        lines = ["| B | LadleCraneVectorEnv env-steps/s | CartPole-v1 vector env steps/s |", "|---|---|---|"]
        lines += [f"| {b} | {fmt(crane_rates[b])} | {fmt(cart_rates[b])} |" for b in BATCHES]
        lines += ["", f"Target >= {fmt(TARGET_STEPS_PER_S)} env-steps/s at B = 1024: "
                  f"**{'met' if met else 'NOT met'}** ({fmt(crane_rates[1024])}; one core's capacity "
                  f"{fmt(cpu_rate)} env-steps per CPU-second).  One physics substep: {ns_sub:.0f} ns for "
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
