# Variant of ppo_field_gate_after.yml (issue 12 experiment, docs/training.md) aimed at the one place the learned
# corrections gained (the recovery from a knock while parked): half the episodes get a knock while parked, the
# residual penalty is 0.2 (was 0.5) and the correction's range 0.5 a_max (was 0.3).
# Run: python train.py --algo ppo --env LadleCraneField-v0 --hyperparams agents/hyperparams/ppo_field_gate_knock.yml
#   --vec batched --seed 5 --timesteps 700000
# From ppo_field_gate_after.yml:
# Variant of ppo_field_gate_mix.yml (issue 12 experiment, docs/training.md) with gate="after_plan": the correction is
# also zero before the end of the rival's plan, so the rival moves the payload alone and the policy only helps its
# regulation (the end of the move, knocks) while the estimate is outside the done band.
# From ppo_field_gate_mix.yml:
# Variant of ppo_field_gate.yml (issue 12 experiment, docs/training.md): the done-band gate, plus training episodes
# weighted toward the rival's weak families (agents.learning.vec_wrappers.VecEpisodeMix, reset options at the ends of
# LadleCraneField-v0's own ranges, the env's own seeds: hoist 4 <-> 8 m 20 %, a knock of 850-1500 N s while parked
# at 35-100 s 30 %, the slowest drive 10 %, the largest length offset 10 %, the plain field draw 40 %) and
# 120 s episodes, the field suite's horizon (the 'time' input is scaled by the episode limit, so a 60 s training
# episode showed the network a time input twice the suite's; the knock while parked comes at 70 s in the suite).
# From ppo_field_done.yml: the reward is the done time (DoneTimeReward) instead of SettleReward, residual_penalty 0.5.
# From ppo_field.yml:
# PPO on LadleCraneField-v0 as a residual on the best classical rival (issue 12): groundwork recipe, not yet
# trained to a shipped policy.  rl-zoo3's format (sections keyed by env id).
#   python train.py --algo ppo --env LadleCraneField-v0 --hyperparams agents/hyperparams/ppo_field.yml --vec batched
# The policy adds a correction to the command of agents.control.field_controllers.TrackingLQGController (the
# benchmark's zv_fast_lqg), a = clip(u_rival + residual_scale * u_rl, -1, 1), and sees the observation, the rival's
# command, its estimator's state and identified drive / pendulum, the last two commands sent and the time
# (agents.learning.rival_residual: RivalResidual, FEATURES).  The estimator is the memory under the camera's latency
# and the unknown drive and length: no frame stack.  SB3 initialises the policy's output near zero, so training
# starts at the rival's own behaviour; residual_penalty keeps it there where the rival needs no help.
# Training episodes are LadleCraneField-v0's own draws (start, target, rope, hoist, payload, drive, sensors, offset,
# knocks), never the benchmark's seeds; 60 s without stopping on delivery, so that holding still after arriving
# (and recovering from knocks while parked) is learned as well; SettleReward prices distance and swing and pays
# for being settled.
LadleCraneField-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.5, ortho_init=True, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  env_kwargs:
    terminate_on_delivery: false
    episode_time_limit: 120.0
    final_error_weight: 0.0
  vec_env_wrapper:
    - agents.learning.rival_residual.RivalResidual:
        controller: agents.control.field_controllers:TrackingLQGController
        residual_scale: 0.5
        residual_penalty: 0.2
        gate: after_plan
        gate_tolerance: 0.02
        gate_width: 1.0
    - agents.learning.vec_wrappers.VecEpisodeMix:
        p: {hoist: 0.1, knock_parked: 0.5, drive: 0.1, length_offset: 0.1}
        knock_time: [35.0, 100.0]
    - agents.learning.vec_wrappers.DoneTimeReward:
        done_cost: 1.0
        keep_env_reward: 0.0

default:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true
