# PPO per env id: on the dense variants (no HER); MultiInputPolicy on the Dict observation.
GantryReachDense-v0: &ppo
  policy: MultiInputPolicy
  env_kwargs: {control_type: ee}
  n_envs: 4
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.98
  gae_lambda: 0.95
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: {net_arch: [256, 256]}
  teacher: {demo_episodes: 50, bc_updates: 1000, dagger_iterations: 2, dagger_episodes: 30, dagger_updates: 500}

GantryReach-v0:
  <<: *ppo

GantryPickAndPlaceDense-v0: &pnp
  <<: *ppo
  policy_kwargs: {net_arch: [256, 256, 256]}
  teacher: {demo_episodes: 300, bc_updates: 6000, dagger_iterations: 8, dagger_episodes: 100, dagger_updates: 3000}

GantryPickAndPlace-v0:
  <<: *pnp

# v1 (collisions, any yaw, gripper orientation control): the same settings; ee control turns the gripper
GantryReachDense-v1:
  <<: *ppo

GantryReach-v1:
  <<: *ppo

GantryPickAndPlaceDense-v1:
  <<: *pnp

GantryPickAndPlace-v1:
  <<: *pnp

GantryStackDense-v1: &stack
  <<: *pnp
  teacher: {demo_episodes: 300, bc_updates: 8000, dagger_iterations: 8, dagger_episodes: 100, dagger_updates: 4000}

GantryStack-v1:
  <<: *pnp

# the rack ids: their default control (ee_pose: the gripper comes in tilted or level through the open face)
GantryRackRetrieveDense-v1: &rack
  <<: *pnp
  env_kwargs: {control_type: ee_pose}

GantryRackRetrieve-v1:
  <<: *rack

GantryRackStoreDense-v1:
  <<: *rack

GantryRackStore-v1:
  <<: *rack

# v2 (the two-state gripper, the staged dense reward in [0, 1]): plain PPO on 16 worlds, the same
# curriculum as the off-policy recipe; gamma 0.99 for the ~65-step task.
GantryPickAndPlaceDense-v2: &pnp2
  <<: *ppo
  n_envs: 16
  n_steps: 256
  batch_size: 512
  gamma: 0.99
  policy_kwargs: {net_arch: [256, 256, 256]}
  curriculum: pick_and_place_held  # train/curriculum.py

GantryPickAndPlace-v2:
  <<: *pnp2

GantryReachDense-v2:
  <<: *ppo

GantryReach-v2:
  <<: *ppo

# v2 of the stack and the rack (the two-state gripper, the staged dense reward in [0, 1]): v1's settings
GantryStackDense-v2:
  <<: *stack

GantryStack-v2:
  <<: *pnp

GantryRackRetrieveDense-v2:
  <<: *rack

GantryRackRetrieve-v2:
  <<: *rack

GantryRackStoreDense-v2:
  <<: *rack

GantryRackStore-v2:
  <<: *rack
