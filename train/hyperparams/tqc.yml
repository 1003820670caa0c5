# TQC (sb3-contrib) per env id. The RL Zoo's Fetch setting ([512,512,512], batch 2048) runs at
# ~4 env steps/s on 2 cores; this is the same algorithm sized like sac.yml.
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
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: {net_arch: [256, 256], n_critics: 2, n_quantiles: 25}
  teacher: {demo_episodes: 50, bc_updates: 1000, dagger_iterations: 2, dagger_episodes: 30, dagger_updates: 500}

GantryReachDense-v0:
  <<: *her

GantryPickAndPlace-v0: &pnp
  <<: *her
  buffer_size: 200000
  train_freq: 2
  policy_kwargs: {net_arch: [256, 256, 256], n_critics: 2, n_quantiles: 25}
  # measured: runs/pnp_sac_dagger_hold (held-out 1.000 at 200k env steps)
  teacher: {demo_episodes: 200, hold_steps: 100, bc_updates: 6000, dagger_iterations: 14, dagger_episodes: 100,
            dagger_updates: 4000, bc_batch_size: 512, final_updates: 10000}

GantryPickAndPlaceDense-v0:
  <<: *pnp

# v2 (the two-state gripper, the staged dense reward): plain TQC+HER, no teacher. RL Zoo's Fetch recipe
# (TQC, HER future with 4 goals, lr 1e-3, tau 0.05) sized for 2 cores: [256, 256], batch 256, 4 worlds
# and 2 gradient steps per 4 env steps (22 ms each here) (RL Zoo: [512]x3, batch 2048, one per env step); gamma 0.98
# for the ~65-step task (0.98^65 = 0.27; 0.95^65 = 0.04); a curriculum from near boxes and goals.
GantryPickAndPlace-v2: &pnp2
  policy: MultiInputPolicy
  env_kwargs: {control_type: ee}
  n_envs: 4
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: future}
  buffer_size: 500000
  learning_starts: 2000
  batch_size: 256
  learning_rate: 1.0e-3
  gamma: 0.98
  tau: 0.05
  train_freq: 1
  gradient_steps: 2
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: {net_arch: [256, 256], n_critics: 2, n_quantiles: 25}
  curriculum: pick_and_place_held  # train/curriculum.py

GantryPickAndPlaceDense-v2:
  <<: *pnp2
  # the staged reward reads the step's info (held, the tcp's distance): HER must keep the infos
  replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: future, copy_info_dict: true}

GantryReach-v2:
  <<: *her
  gamma: 0.98

GantryReachDense-v2:
  <<: *her
  gamma: 0.98
