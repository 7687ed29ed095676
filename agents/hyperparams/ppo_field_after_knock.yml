# Variant of ppo_field_gate_after.yml (issue 12 experiment, docs/training.md) with gate="after_knock": the correction
# is zero until the rival's estimator has taken a camera sample as a knock (and, as after_plan, before the plan's
# end and inside the done band), so the policy is the rival everywhere except in the recovery after a knock, the
# one place the rival is far from what the drive allows (8-11 s after a 1500 N s knock while parked).  Knock while
# parked in 70 % of the episodes (850-1500 N s at 35-100 s), hoist 10 %; the correction's range 0.5 a_max, residual
# penalty 0.1.  Measured: no false knock in 16 x 120 s knock-free field episodes.
# Run: python train.py --algo ppo --env LadleCraneField-v0 --hyperparams agents/hyperparams/ppo_field_after_knock.yml
#   --vec batched --seed 5 --timesteps 1000000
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
        residual_penalty: 0.1
        gate: after_knock
        gate_tolerance: 0.02
        gate_width: 1.0
    - agents.learning.vec_wrappers.VecEpisodeMix:
        p: {knock_parked: 0.7, hoist: 0.1}
        knock_time: [35.0, 100.0]
    - agents.learning.vec_wrappers.DoneTimeReward:
        done_cost: 1.0
        keep_env_reward: 0.0

default:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true
