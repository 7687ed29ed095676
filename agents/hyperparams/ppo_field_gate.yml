# Variant of ppo_field_done.yml (issue 12 experiment, docs/training.md): the same recipe with the done-band gate
# (RivalResidual gate="band": the correction is multiplied by a factor that falls to 0 while the rival's estimate has
# the payload in the 0.02 m done band after its plan's end), so the policy cannot disturb a payload the rival holds still.
# Run: python train.py --algo ppo --env LadleCraneField-v0 --hyperparams agents/hyperparams/ppo_field_gate.yml
#   --vec batched --seed 5 --timesteps 1000000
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
    episode_time_limit: 60.0
    final_error_weight: 0.0
  vec_env_wrapper:
    - agents.learning.rival_residual.RivalResidual:
        controller: agents.control.field_controllers:TrackingLQGController
        residual_scale: 0.3
        residual_penalty: 0.5
        gate: band
        gate_tolerance: 0.02
        gate_width: 1.0
    - agents.learning.vec_wrappers.DoneTimeReward:
        done_cost: 1.0
        keep_env_reward: 0.0

default:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true
