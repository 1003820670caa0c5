# Five training seeds of SAC+HER on GantryReach-v0 with the hyperparameters of train/hyperparams/sac.yml.
#   python -m train.sweep train/sweeps/reach_sac_seeds.yaml            # local Ray: 2 trials at a time on 2 cores
name: reach_sac_seeds
env: GantryReach-v0
algo: sac
timesteps: 20000
seeds: [0, 1, 2, 3, 4]
train: {eval_freq: 5000, eval_episodes: 50, test_episodes: 200, checkpoint_freq: 10000}
resources: {cpu: 1}
