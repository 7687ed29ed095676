# SAC on ppo_field_after_knock.yml's env recipe (issue 12 experiment, docs/training.md): RivalResidual on
# TrackingLQGController (zv_fast_lqg) with gate="after_knock" (the correction acts only in the recovery after a knock
# the rival's estimator has seen), knock while parked in 70 % of the episodes, hoist 10 %, range 0.5 a_max, residual
# penalty 0.1; SAC's cost managed as in sac_field_gate.yml (one gradient step per batched step of 16 frames, 2 x 64).
#   python train.py --algo sac --env LadleCraneField-v0 --hyperparams agents/hyperparams/sac_field_after_knock.yml
#     --vec batched --seed 5 --timesteps 300000
LadleCraneField-v0:
  n_envs: 16
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0)"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.995
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[64, 64])"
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
  n_envs: 1
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  learning_starts: 1000
