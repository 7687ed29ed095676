# PPO hyperparameters for LadleCrane, in rl-zoo3's format (sections keyed by env id, "default" as fallback).
# Read by train.py (python train.py --algo ppo) and by rl-zoo3:
#   python -m rl_zoo3.train --algo ppo --env LadleCrane-v0 --gym-packages crane_env \
#       --conf-file agents/hyperparams/ppo.yml
# This file is the recipe of agents/policies/ppo_direct.zip, the PPO policy that commands the trolley acceleration
# directly (no feed-forward); the shipped "ppo" is a residual policy (agents/hyperparams/ppo.yml).
#   python train.py --algo ppo --hyperparams agents/hyperparams/ppo_direct.yml --seed 1 --name ppo_seed1
#   python train.py --export runs/ppo_seed1 --export-name ppo_direct --export-model best
# docs/training.md explains every choice.  Training episodes are randomised (rope 3-12 m, payload mass, target,
# initial swing: crane_env.RANDOMIZED_KWARGS), a quarter of them ending at the rail end like the nominal move
# (TargetMix), and run to a fixed 40 s horizon without stopping on delivery, so the policy also learns to hold the
# payload still after arriving.  FineFeatures adds observation features that resolve centimetres; SettleReward
# prices distance to the target and the payload's free swing (down to millimetres) and pays for being settled.
LadleCrane-v0: &ladlecrane
  n_envs: 16
  n_timesteps: !!float 3e6
  policy: MlpPolicy
  normalize: "dict(norm_obs=True, norm_reward=True, clip_obs=10.0)"
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_1e-3
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=True, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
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

# The randomised registration gets the same recipe (its ranges are the same as the env_kwargs above).
LadleCraneRandom-v0:
  <<: *ladlecrane

# Any other env id (Pendulum-v1 in benchmarks/bench_training.py uses its own settings): plain PPO defaults.
default:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  normalize: true
  n_steps: 512
  batch_size: 256
  gamma: 0.99
  learning_rate: !!float 3e-4
