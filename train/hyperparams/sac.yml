# SAC hyperparameters per env id (RL Zoo style), sized for 2 CPU cores.
# Reference (RL Zoo, TQC+HER on Fetch): gamma 0.95, batch 2048, lr 1e-3, tau 0.05, net [512,512,512],
# HER future with 4 goals: ~4 env steps/s here. These: [256,256], batch 256 (~76 env steps/s).
# `teacher:` holds the defaults of --teacher demos|bc|dagger (see train/train.py TEACHER_DEFAULTS).
GantryReach-v0: &her
  policy: MultiInputPolicy
  env_kwargs: {control_type: ee}
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: future}
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  learning_rate: 1.0e-3
  gamma: 0.95
  tau: 0.05
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [256, 256]}
  teacher: {demo_episodes: 50, bc_updates: 1000, dagger_iterations: 2, dagger_episodes: 30, dagger_updates: 500}

GantryReachDense-v0:
  <<: *her

GantryPickAndPlace-v0: &pnp
  <<: *her
  buffer_size: 200000
  learning_starts: 1000
  train_freq: 2
  gradient_steps: 1
  policy_kwargs: {net_arch: [256, 256, 256]}
  # measured: runs/pnp_sac_dagger_hold (held-out 1.000 at 200k env steps)
  teacher: {demo_episodes: 200, hold_steps: 100, bc_updates: 6000, dagger_iterations: 14, dagger_episodes: 100,
            dagger_updates: 4000, bc_batch_size: 512, final_updates: 10000}

GantryPickAndPlaceDense-v0:
  <<: *pnp
