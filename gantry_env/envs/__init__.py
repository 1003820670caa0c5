"""The environments: the one env class (:mod:`gantry_env.envs.gantry`), the robot command interface, MuJoCo
accessors, the tasks. Nothing is imported here: ``import gantry_env`` stays light (the env class, and
gymnasium's MuJoCo env under it, load at the first ``gymnasium.make``)."""
