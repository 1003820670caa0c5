# Mutations the suite must kill: `make mutate` (python -m tests.mutate) applies each alone to a copy of
# the repository, runs its tests there and reports the ones that survive (docs/testing.md, "Mutations").
#
# Each entry: id; file (relative to the repository root); original (exact text, found exactly once in
# the file); replacement; tests (pytest node ids or files, run with -x); description (one line, the
# claim it breaks). A new claim in the docs gets a mutation here and a test that kills it.
#
# The first ten: issue 37's review (the ten that survived the default suite); then more of the same claims.

- id: stack-carry-ungated
  file: gantry_env/envs/tasks/stack.py
  original: '"carry": -w["carry"] * held * of_k(d),'
  replacement: '"carry": -w["carry"] * of_k(d),'
  tests: [tests/test_claims.py::test_stack_v1_holding_terms_are_zero_unless_a_box_is_held]
  description: stack Dense v1's carry term no longer gated on a box being held

- id: stack-release-high
  file: gantry_env/envs/tasks/stack.py
  original: 'return release_place(s["places"], s["boxes"], k)'
  replacement: 'return release_place(s["places"], s["boxes"], k) + [0.0, 0.0, 0.015]'
  tests: [tests/test_claims.py::test_stack_expert_releases_each_box_at_its_place]
  description: the stack expert lets go of a box 15 mm above its place

- id: pick-and-place-release-high
  file: gantry_env/envs/tasks/pick_and_place.py
  original: 'if floor_goal and np.linalg.norm(to_goal) < self.gate["place_tolerance"]:'
  replacement: 'if floor_goal and np.linalg.norm(to_goal + [0.0, 0.0, 0.015]) < self.gate["place_tolerance"]:'
  tests: [tests/test_claims.py::test_pick_and_place_expert_releases_at_a_floor_goal]
  description: the pick-and-place expert lets go 15 mm above a floor goal (README, 8 mm at release)

- id: default-threshold
  file: gantry_env/envs/tasks/base.py
  original: 'distance_threshold: float = 0.05, version: int = 0'
  replacement: 'distance_threshold: float = 0.08, version: int = 0'
  tests: [tests/test_claims.py::test_every_id_has_its_documented_success_threshold]
  description: the default success distance 0.05 -> 0.08 m (reach)

- id: pick-and-place-separation
  file: gantry_env/envs/tasks/pick_and_place.py
  original: 'MIN_SEPARATION = 0.5  #'
  replacement: 'MIN_SEPARATION = 0.3  #'
  tests: [tests/test_claims.py::test_pick_and_place_resets]
  description: pick-and-place's box-to-goal separation 0.5 -> 0.3 m

- id: air-goal-height
  file: gantry_env/envs/tasks/pick_and_place.py
  original: 'AIR_HEIGHT = (H + 0.04, 0.15)'
  replacement: 'AIR_HEIGHT = (H + 0.04, 0.20)'
  tests: [tests/test_claims.py::test_pick_and_place_resets]
  description: air goals up to 0.20 m instead of 0.15 m

- id: ik-converged-ignores-rotation
  file: gantry_env/kinematics/ik.py
  original: 'ok = pos <= tol_pos and rot <= tol_rot and _in_range(q, lo, hi)'
  replacement: 'ok = pos <= tol_pos and _in_range(q, lo, hi)'
  tests: [tests/test_claims.py::test_ik_converged_is_within_both_tolerances]
  description: IK's converged ignores the rotation error

- id: compare-missing-median-as-zero
  file: train/compare.py
  original: 'v = [r[key] for r in seed_rows if r[key] is not None]'
  replacement: 'v = [0.0 if r[key] is None else r[key] for r in seed_rows]'
  tests: [tests/test_claims.py::test_compare_row_of_seeds_skips_a_seed_that_never_succeeded]
  description: train.compare's row of several seeds counts a missing steps-to-success median as 0

- id: hold-rule-minus-x
  file: gantry_env/envs/robot.py
  original: 'held[:, 1] |= (n[:, :2] > HOLD_NORMAL).any(axis=0)'
  replacement: 'held[1:, 1] |= (n[:, 1:2] > HOLD_NORMAL).any(axis=0)'
  tests: [tests/test_claims_robot.py::test_the_hold_rule_stops_a_full_speed_run_into_the_frame]
  description: v1's hold rule no longer blocks the girder's motion in -x

- id: gripper-force-fifth
  file: assets/gantry.xml
  original: 'tendon="gripper_tendon" ctrlrange="0 0.04" forcerange="-30 30"'
  replacement: 'tendon="gripper_tendon" ctrlrange="0 0.04" forcerange="-6 6"'
  tests: [tests/test_claims_robot.py::test_the_experts_lift_holds_the_box]
  description: the gripper's force cut to a fifth (v0 model)

# more of the same claims

- id: pick-and-place-default-threshold
  file: gantry_env/envs/tasks/pick_and_place.py
  original: "distance_threshold: float = 0.05,"
  replacement: "distance_threshold: float = 0.08,"
  tests: [tests/test_claims.py::test_every_id_has_its_documented_success_threshold]
  description: pick-and-place's default success distance 0.05 -> 0.08 m

- id: gripper-force-fifth-v1
  file: assets/gantry_v1.xml
  original: 'tendon="gripper_tendon" ctrlrange="0 0.04" forcerange="-30 30"'
  replacement: 'tendon="gripper_tendon" ctrlrange="0 0.04" forcerange="-6 6"'
  tests: [tests/test_claims_robot.py::test_the_experts_lift_holds_the_box]
  description: the gripper's force cut to a fifth (v1 model)

- id: hold-rule-plus-y
  file: gantry_env/envs/robot.py
  original: 'held[:, 0] |= (n[:, :2] < -HOLD_NORMAL).any(axis=0)'
  replacement: 'held[:1, 0] |= (n[:, :1] < -HOLD_NORMAL).any(axis=0)'
  tests: [tests/test_claims_robot.py::test_the_hold_rule_stops_a_full_speed_run_into_the_frame]
  description: v1's hold rule no longer blocks the crab's motion in +y

- id: stack-box-separation
  file: gantry_env/envs/tasks/stack.py
  original: 'MIN_BOX_SEPARATION = 0.16  #'
  replacement: 'MIN_BOX_SEPARATION = 0.10  #'
  tests: [tests/test_claims.py::test_stack_resets]
  description: the stack's boxes 0.10 m apart instead of 0.16 m (the open gripper may meet two)

- id: rack-bottom-level
  file: gantry_env/envs/tasks/rack.py
  original: 'BOTTOM_LEVEL_PROBABILITY = 0.5  #'
  replacement: 'BOTTOM_LEVEL_PROBABILITY = 0.3  #'
  tests: [tests/test_claims.py::test_rack_resets]
  description: the rack's slot on the lowest level in 30 % of the resets instead of half

- id: rack-floor-separation
  file: gantry_env/envs/tasks/rack.py
  original: 'MIN_SEPARATION = 0.3  #'
  replacement: 'MIN_SEPARATION = 0.2  #'
  tests: [tests/test_claims.py::test_rack_resets]
  description: the rack's floor point 0.2 m from the slot instead of 0.3 m

- id: reach-goal-height
  file: gantry_env/envs/tasks/reach.py
  original: 'GOAL_HIGH = np.array([0.9, 0.55, 0.20])'
  replacement: 'GOAL_HIGH = np.array([0.9, 0.55, 0.30])'
  tests: [tests/test_claims.py::test_reach_resets]
  description: reach targets up to 0.30 m high instead of 0.20 m
