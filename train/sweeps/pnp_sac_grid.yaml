# A grid over SAC's learning rate and batch size, a random search over tau and gamma, three seeds each:
# 2 x 2 grid points x 2 draws x 3 seeds = 24 trials of DAgger-then-SAC on GantryPickAndPlace-v0.
#   python -m train.sweep train/sweeps/pnp_sac_grid.yaml --address auto --storage /shared/sweeps
name: pnp_sac_grid
env: GantryPickAndPlace-v0
algo: sac
timesteps: 200000
seeds: [0, 1, 2]
train: {teacher: dagger, eval_freq: 20000, eval_episodes: 50, test_episodes: 200}
hp: {buffer_size: 200000}
grid:
  learning_rate: [3.0e-4, 1.0e-3]
  batch_size: [256, 512]
search:
  tau: {loguniform: [0.005, 0.05]}
  gamma: {uniform: [0.9, 0.98]}
num_samples: 2
resources: {cpu: 1}
