# SAC hyperparameters for LadleCrane, in rl-zoo3's format (sections keyed by env id, "default" as fallback).
#   python train.py --algo sac
#   python -m rl_zoo3.train --algo sac --env LadleCrane-v0 --gym-packages crane_env \
#       --conf-file agents/hyperparams/sac.yml
# SAC runs about 150-180 frames/s on this project's 2-core CPU (one gradient step per env step), some 40 times
# slower per frame than PPO: no SAC policy is shipped (docs/training.md).  Same env recipe as ppo.yml.
LadleCrane-v0: &ladlecrane
  n_envs: 1
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0)"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.995
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=[64, 64])"
  env_kwargs:
    rope_length_range: [3.0, 12.0]
    payload_mass_range: [5000.0, 40000.0]
    target_range: [8.0, 26.25]
    initial_swing_range: [-0.05, 0.05]
    terminate_on_delivery: false
    episode_time_limit: 40.0
    final_error_weight: 0.0
  env_wrapper:
    - agents.learning.wrappers.TargetMix:
        p_rail_end: 0.25
  vec_env_wrapper:
    - agents.learning.vec_wrappers.FineFeatures:
        position_scale: 0.25
        speed_scale: 0.1
        offset_scale: 0.02
        offset_rate_scale: 0.02
    - agents.learning.vec_wrappers.SettleReward:
        arrive_weight: 1.0
        swing_weight: 0.1
        distance_scale: 2.0
        position_scale: 0.2
        swing_scale: 0.002
        settle_bonus: 2.0
        settle_tolerance: 0.02

LadleCraneRandom-v0:
  <<: *ladlecrane

default:
  n_envs: 1
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  learning_starts: 1000
