# SAC variant of ppo_field_gate_after.yml (issue 12 experiment, docs/training.md): the same env recipe
# (RivalResidual on TrackingLQGController, the benchmark's zv_fast_lqg, with the gate "after_plan": zero during the
# move and in the done band; episodes weighted toward the rival's weak families by VecEpisodeMix; 120 s episodes;
# the done-time reward), trained by SAC.
#   python train.py --algo sac --env LadleCraneField-v0 --hyperparams agents/hyperparams/sac_field_gate.yml
#     --vec batched --seed 5 --timesteps 300000
# SAC's cost on this CPU is managed, not avoided: 16 envs step together and each call of the batched env
# (16 frames) is followed by ONE gradient step (train_freq 1, gradient_steps 1: one update per 16 frames instead of
# one per frame), on a small network (2 x 64) and a batch of 256.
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
        residual_scale: 0.3
        residual_penalty: 0.5
        gate: after_plan
        gate_tolerance: 0.02
        gate_width: 1.0
    - agents.learning.vec_wrappers.VecEpisodeMix:
        p: {hoist: 0.2, knock_parked: 0.3, drive: 0.1, length_offset: 0.1}
        knock_time: [35.0, 100.0]
    - agents.learning.vec_wrappers.DoneTimeReward:
        done_cost: 1.0
        keep_env_reward: 0.0

default:
  n_envs: 1
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  learning_starts: 1000
