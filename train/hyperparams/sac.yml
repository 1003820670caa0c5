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

# v1 reach and pick-and-place (collisions, any yaw, the gripper's yaw commanded): v0's settings
GantryReach-v1:
  <<: *her

GantryReachDense-v1:
  <<: *her

GantryPickAndPlace-v1:
  <<: *pnp

GantryPickAndPlaceDense-v1:
  <<: *pnp

# v1 families of the report's application (#10): the pick-and-place network and DAgger recipe, 4 worlds
# (the teacher's rollouts and the student's predictions batched over them; a plain run takes one
# gradient step per 4 env steps). Longer episodes (stack 2 boxes: ~240 expert steps, rack: ~150), so
# fewer DAgger episodes per iteration within the 500,000-step budget.
GantryStack-v1: &stack
  <<: *pnp
  env_kwargs: {control_type: ee}
  # + quarter-turn yaw features of the boxes (train/features.py): the teacher's yaw command is a
  # 90-degree sawtooth of each box's yaw that the plain MLP did not learn (runs/stack_sac_dagger_try1);
  # since try 5 they also hold the positions relative to the servo targets' tcp, and since
  # runs/stack_sac_dagger_phase the stacking's phase by the task's rules (stack_phase; box_yaw: best 0.18)
  policy_kwargs: {net_arch: [256, 256, 256], features_extractor_class: stack_phase}
  n_envs: 4
  buffer_size: 500000
  learning_starts: 4000  # > 4 worlds x the 600-step episode limit (HER samples whole episodes)
  # the success of these tasks reads the step's info (box held, at rest): HER must keep the infos
  replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: future, copy_info_dict: true}
  train_freq: 1
  gradient_steps: 1
  # the teacher's gates widened (the expert's: yaw 0.03 rad, 6 mm, release within 8 mm): a student's yaw
  # error straddled 0.03 rad, where the expert flips from holding its height to descending
  # (runs/stack_sac_dagger_try2); its share of the rollouts decays as the rack's. Best validation 0.18
  # (runs/stack_sac_dagger_try3); adding funnel: 0.04 did worse (0.04, runs/stack_sac_dagger_try4)
  # (with stack_phase, validation 1.00 from the fifth DAgger iteration on: 6 iterations); the funnel off
  # (the expert's default is 0.02 now): the teacher runs/stack_sac_dagger_phase was trained with
  teacher: {demo_episodes: 200, hold_steps: 100, bc_updates: 6000, dagger_iterations: 6, dagger_episodes: 60,
            dagger_updates: 5000, bc_batch_size: 512, final_updates: 10000, dagger_beta_decay: 0.8,
            gates: {yaw_align: 0.15, xy_align: 0.012, place_tolerance: 0.015, funnel: 0.0}}

GantryStackDense-v1:
  <<: *stack

GantryRackRetrieve-v1: &rack
  <<: *stack
  env_kwargs: {control_type: ee_pose}
  # + the scene in the rack's frame (train/features.py): the rack stands at a random yaw; without them,
  # best validation 0.42 (runs/rack_sac_dagger)
  policy_kwargs: {net_arch: [256, 256, 256], features_extractor_class: rack_frame}
  # the teacher's share of the rollouts decays slowly (0.5 x 0.8^i): with 0.5^i the student took over
  # too soon, its rollouts failed and validation fell from 0.16 to 0.01 (runs/rack_sac_dagger_try1)
  # 18 iterations: held-out 0.960 (runs/rack_sac_dagger_ref; with 12, 0.855)
  teacher: {demo_episodes: 200, hold_steps: 100, bc_updates: 6000, dagger_iterations: 18, dagger_episodes: 80,
            dagger_updates: 5000, bc_batch_size: 512, final_updates: 10000, dagger_beta_decay: 0.8}

GantryRackRetrieveDense-v1:
  <<: *rack

GantryRackStore-v1:
  <<: *rack

GantryRackStoreDense-v1:
  <<: *rack

# v2 (the two-state gripper, the staged dense reward): plain SAC+HER, no teacher. RL Zoo's Fetch recipe
# (TQC, HER future with 4 goals, lr 1e-3, tau 0.05) sized for 2 cores: [256, 256], batch 256, 4 worlds
# and 2 gradient steps per 4 env steps (13 ms each here) (RL Zoo: [512]x3, batch 2048, one per env step); gamma 0.98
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
  policy_kwargs: {net_arch: [256, 256]}
  curriculum: pick_and_place_held  # train/curriculum.py
  # --teacher dagger: v0's pick-and-place recipe, the teacher's gates widened as for the stack (a
  # student's yaw error straddles the expert's 0.03 rad gate); run it with the box_yaw features
  teacher: {demo_episodes: 200, hold_steps: 100, bc_updates: 6000, dagger_iterations: 14, dagger_episodes: 100,
            dagger_updates: 4000, bc_batch_size: 512, final_updates: 10000, dagger_beta_decay: 0.8,
            gates: {yaw_align: 0.15, xy_align: 0.012, place_tolerance: 0.015}}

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

# v2 of the stack and the rack (the two-state gripper, the staged dense reward in [0, 1]): v1's settings
GantryStack-v2:
  <<: *stack

GantryStackDense-v2:
  <<: *stack

GantryRackRetrieve-v2:
  <<: *rack

GantryRackRetrieveDense-v2:
  <<: *rack

GantryRackStore-v2:
  <<: *rack

GantryRackStoreDense-v2:
  <<: *rack
