# SAC on LadleCraneField-v0 as a residual on the best classical rival (issue 12): groundwork recipe, not yet
# trained to a shipped policy.  Same env recipe as ppo_field.yml (RivalResidual on TrackingLQGController, the
# benchmark's zv_fast_lqg; 60 s episodes; SettleReward).
#   python train.py --algo sac --env LadleCraneField-v0 --hyperparams agents/hyperparams/sac_field.yml --vec batched
# The cost of SAC on this CPU is managed by the number of gradient steps per frame: 16 envs step together and
# each call of the batched env (16 frames) is followed by gradient_steps gradient steps (here 2, i.e. one per 8
# frames instead of one per frame).
LadleCraneField-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0)"
  learning_rate: !!float 3e-4
  buffer_size: 500000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.995
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[64, 64])"
  env_kwargs:
    terminate_on_delivery: false
    episode_time_limit: 60.0
    final_error_weight: 0.0
  vec_env_wrapper:
    - agents.learning.rival_residual.RivalResidual:
        controller: agents.control.field_controllers:TrackingLQGController
        residual_scale: 0.3
        residual_penalty: 2.0
    - agents.learning.vec_wrappers.SettleReward:
        arrive_weight: 1.0
        swing_weight: 0.03
        distance_scale: 2.0
        position_scale: 0.2
        swing_scale: 0.002
        settle_bonus: 3.0
        settle_tolerance: 0.01

default:
  n_envs: 1
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  learning_starts: 1000
