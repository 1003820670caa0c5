"""Learning from the scripted teacher: demonstrations, behaviour cloning (BC) and DAgger.

The scripted Jacobian-IK controller (:func:`gantry_env.policies.make_scripted_policy`) is stateless,
so it can label ANY state a student visits with the action it would take there. This module:

- :func:`rollout` runs episodes with a mixture of student and teacher (``beta`` = probability of
  executing the teacher's action at each step) and records every transition with the teacher's label;
- :func:`bc_train` regresses the SB3 actor's deterministic output on the teacher's actions
  (SAC/TQC: the squashed mean ``tanh(mu)``; PPO: the Gaussian mean), so the result stays an SB3
  model, loadable with ``SAC.load`` / ``PPO.load``, whose policy acts alone (observation in, action out);
- :func:`add_to_replay_buffer` puts the recorded transitions into an SB3 (HER) replay buffer, so an
  off-policy run afterwards samples the demonstrations in its batches.

Every env step taken here counts against the training budget (``Transitions.n_steps``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch as th

from gantry_env.fileio import atomic_path
from gantry_env.policies import make_scripted_policy

OBS_KEYS = ("observation", "achieved_goal", "desired_goal")


@dataclass
class Transitions:
    """Flat arrays of transitions (N = total env steps) plus per-episode summaries."""

    obs: dict[str, np.ndarray] = field(default_factory=dict)  # key -> (N, d)
    next_obs: dict[str, np.ndarray] = field(default_factory=dict)  # key -> (N, d)
    actions: np.ndarray | None = None  # (N, A) executed actions
    labels: np.ndarray | None = None  # (N, A) teacher actions in the visited states
    rewards: np.ndarray | None = None  # (N,)
    ends: np.ndarray | None = None  # (N,) 1.0 on the last step of an episode (a time-limit end)
    successes: list[float] = field(default_factory=list)  # per episode: success at its last step
    #: (N,) each step's info as ``step`` returned it, if the rollout kept them (``keep_infos``): what an
    #: off-policy run's HER needs to relabel a task whose reward reads the info (stack, rack); not saved
    infos: list[dict[str, Any]] | None = None

    @property
    def n_steps(self) -> int:
        return 0 if self.actions is None else len(self.actions)

    def extend(self, other: Transitions) -> Transitions:
        if other.n_steps == 0:
            return self
        if self.n_steps == 0:
            return other
        cat = np.concatenate
        return Transitions(
            obs={k: cat([self.obs[k], other.obs[k]]) for k in self.obs},
            next_obs={k: cat([self.next_obs[k], other.next_obs[k]]) for k in self.next_obs},
            actions=cat([self.actions, other.actions]),
            labels=cat([self.labels, other.labels]),
            rewards=cat([self.rewards, other.rewards]),
            ends=cat([self.ends, other.ends]),
            successes=self.successes + other.successes,
            infos=None if self.infos is None or other.infos is None else self.infos + other.infos,
        )

    def save(self, path: str | os.PathLike[str]) -> None:
        arrays = {f"obs_{k}": v for k, v in self.obs.items()}
        arrays |= {f"next_obs_{k}": v for k, v in self.next_obs.items()}
        arrays |= {"actions": self.actions, "labels": self.labels, "rewards": self.rewards, "ends": self.ends}
        arrays["successes"] = np.asarray(self.successes)
        with atomic_path(path) as tmp, open(tmp, "wb") as f:  # a file object: np.savez adds no suffix
            np.savez(f, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Transitions:
        d = np.load(path)
        return cls(
            obs={k: d[f"obs_{k}"] for k in OBS_KEYS},
            next_obs={k: d[f"next_obs_{k}"] for k in OBS_KEYS},
            actions=d["actions"],
            labels=d["labels"],
            rewards=d["rewards"],
            ends=d["ends"],
            successes=list(d["successes"]),
        )


def rollout(
    venv: Any,
    n_episodes: int,
    student: Any = None,
    beta: float = 1.0,
    hold_steps: int = 20,
    max_steps: int | None = None,
    rng: np.random.Generator | None = None,
    seed: int | None = None,
    keep_infos: bool = False,
    gates: Mapping[str, float] | None = None,
) -> Transitions:
    """Run ``n_episodes`` (at most ``max_steps`` env steps in all) and label every state with the teacher.

    ``venv``: the native vector env of the id (``GantryVectorEnv``; one world gives the single env's
    episodes): each world runs episodes one after another, world w's first from ``reset(seed=seed + w)``,
    its next ones continuing its own generator. ``student``: an SB3 model (``predict``, on the whole
    batch) or None (teacher only). At each step of each world the teacher's action is executed with
    probability ``beta``, the student's otherwise. An episode ends at the env's time limit or
    ``hold_steps`` steps after its first success (the budget counts every step: time spent holding a
    finished task teaches little), or when the budget is spent. Transitions are kept in step order,
    the worlds of one step in world order. ``keep_infos``: keep each step's info (``Transitions.infos``).
    ``gates``: the teacher's gates (``make_scripted_policy``'s; None: the expert's).
    """
    rng = rng or np.random.default_rng(seed)
    n = venv.num_envs
    teachers = [make_scripted_policy(w, **(gates or {})) for w in venv.envs]
    limit = int(venv.max_episode_steps)
    buf: dict[str, list] = {k: [] for k in ("obs", "next_obs", "act", "lab", "rew", "end", "info")}
    successes: list[float] = []
    steps = 0
    budget = max_steps if max_steps is not None else np.inf
    if n_episodes <= 0 or budget <= 0:
        return Transitions()
    k0 = min(n, n_episodes)
    seeds = [None if seed is None else seed + w for w in range(n)]
    obs, _ = venv.reset_worlds(np.arange(n) < k0, seeds, None)
    active = np.arange(n) < k0  # (n,) worlds running an episode
    started = k0
    t = np.zeros(n, dtype=int)  # step of each world's episode
    first: list[int | None] = [None] * n  # step of its first success
    last = [-1] * n  # index of each world's last transition in buf
    last_success = [0.0] * n  # its is_success there
    shape = venv.single_action_space.shape
    while active.any():
        world_obs = [{k: v[w] for k, v in obs.items()} for w in range(n)]
        labels = [teachers[w](world_obs[w]) if active[w] else np.zeros(shape, dtype=np.float32) for w in range(n)]
        actions = [lab.copy() for lab in labels]
        if student is not None:
            use_student = [bool(active[w]) and rng.uniform() >= beta for w in range(n)]
            if any(use_student):
                batch, _ = student.predict(obs, deterministic=True)
                batch = np.asarray(batch, dtype=np.float32).reshape(n, *shape)
                for w in np.flatnonzero(use_student):
                    actions[w] = batch[w]
        next_obs, rewards, terminated, truncated, infos, _ = venv.step_worlds(np.stack(actions))
        allowed = int(min(budget - steps, active.sum()))  # the budget may end the episodes of some worlds
        record = active & (np.cumsum(active) <= allowed)
        reset = np.zeros(n, dtype=bool)
        for w in np.flatnonzero(active).tolist():
            if not record[w]:  # no step left for this world: its episode ended at its last transition
                if t[w] > 0:  # (a world reset for a new episode and not stepped since has none)
                    buf["end"][last[w]] = 1.0
                    successes.append(last_success[w])
                active[w] = False
                continue
            steps += 1
            info = infos[w]
            if info.get("is_success", 0.0) and first[w] is None:
                first[w] = int(t[w])
            end = bool(
                terminated[w]
                or truncated[w]
                or t[w] == limit - 1
                or (first[w] is not None and t[w] - first[w] >= hold_steps)
                or steps >= budget
            )
            buf["obs"].append(world_obs[w])
            buf["next_obs"].append({k: v[w].copy() for k, v in next_obs.items()})  # a reset overwrites the row
            buf["act"].append(np.asarray(actions[w], dtype=np.float32))
            buf["lab"].append(np.asarray(labels[w], dtype=np.float32))
            buf["rew"].append(float(rewards[w]))
            buf["end"].append(float(end))
            if keep_infos:
                buf["info"].append(dict(info))
            last[w] = len(buf["end"]) - 1
            last_success[w] = float(info.get("is_success", 0.0))
            t[w] += 1
            if end:
                successes.append(float(info.get("is_success", 0.0)))
                if started < n_episodes and steps < budget:
                    reset[w] = True
                    started += 1
                else:
                    active[w] = False
        if reset.any():  # the next episode of each world that ended, unseeded: its own generator goes on
            fresh, _ = venv.reset_worlds(reset, [None] * n, None)
            for k in next_obs:
                next_obs[k][reset] = fresh[k][reset]
            t[reset] = 0
            for w in np.flatnonzero(reset).tolist():
                first[w] = None
        obs = next_obs
    if steps == 0:
        return Transitions()
    stack = lambda rows: {k: np.stack([np.asarray(r[k], dtype=np.float64) for r in rows]) for k in OBS_KEYS}  # noqa: E731
    return Transitions(
        obs=stack(buf["obs"]),
        next_obs=stack(buf["next_obs"]),
        actions=np.stack(buf["act"]),
        labels=np.stack(buf["lab"]),
        rewards=np.asarray(buf["rew"]),
        ends=np.asarray(buf["end"]),
        successes=successes,
        infos=buf["info"] if keep_infos else None,
    )


def _deterministic_action(model: Any, obs_t: dict[str, th.Tensor]) -> th.Tensor:
    """The policy's deterministic action as a differentiable function of the observation."""
    if hasattr(model, "actor") and model.actor is not None:  # SAC, TQC: tanh(mu)
        return model.actor(obs_t, deterministic=True)
    policy = model.policy  # PPO (on-policy ActorCriticPolicy): the Gaussian mean
    return policy.get_distribution(obs_t).distribution.mean


def _actor_parameters(model: Any) -> list[th.nn.Parameter]:
    if hasattr(model, "actor") and model.actor is not None:
        return list(model.actor.parameters())
    policy = model.policy
    skip = {id(p) for p in policy.value_net.parameters()}
    return [p for p in policy.parameters() if id(p) not in skip]


def bc_train(
    model: Any,
    data: Transitions,
    n_updates: int = 2000,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    seed: int = 0,
    optimizer: th.optim.Optimizer | None = None,
) -> tuple[float, th.optim.Optimizer]:
    """Behaviour cloning: ``n_updates`` Adam steps of MSE(actor(obs), teacher label). Returns (last loss, optimizer).

    The learning rate decays linearly from ``learning_rate`` to a tenth of it over the call.

    Targets are clipped to +-0.995 (a tanh-squashed actor can't reach +-1; the env clips anyway).
    """
    device = model.device
    obs_t = {k: th.as_tensor(v, dtype=th.float32, device=device) for k, v in data.obs.items()}
    y = th.as_tensor(np.clip(data.labels, -0.995, 0.995), dtype=th.float32, device=device)
    params = _actor_parameters(model)
    opt = optimizer or th.optim.Adam(params, lr=learning_rate)
    model.policy.set_training_mode(True)
    gen = th.Generator().manual_seed(seed)
    n = len(y)
    loss_value = float("nan")
    for k in range(n_updates):
        for g in opt.param_groups:  # linear decay to 10 % within each call: less noisy final weights
            g["lr"] = learning_rate * (1.0 - 0.9 * k / max(1, n_updates - 1))
        idx = th.randint(0, n, (min(batch_size, n),), generator=gen)
        pred = _deterministic_action(model, {k: v[idx] for k, v in obs_t.items()})
        loss = th.mean((pred - y[idx]) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
        loss_value = float(loss.item())
    model.policy.set_training_mode(False)
    return loss_value, opt


def set_exploration_std(model: Any, log_std: float) -> None:
    """After BC: a state-independent, small exploration noise for RL fine-tuning (log of std)."""
    if hasattr(model, "actor") and model.actor is not None and hasattr(model.actor, "log_std"):
        layer = model.actor.log_std
        if isinstance(layer, th.nn.Linear):
            with th.no_grad():
                layer.weight.zero_()
                layer.bias.fill_(log_std)
    elif hasattr(model.policy, "log_std"):
        with th.no_grad():
            model.policy.log_std.fill_(log_std)


def critic_parameters(model: Any) -> list[th.nn.Parameter]:
    """A PPO model's value function alone: its hidden layers (``mlp_extractor.value_net``) and its head."""
    policy = model.policy
    return [*policy.mlp_extractor.value_net.parameters(), *policy.value_net.parameters()]


def warm_up_critic(model: Any, rollouts: int, callback: Any = None) -> list[tuple[float, float]]:
    """PPO after cloning: ``rollouts`` rollouts of the cloned policy on the model's training env
    (``n_steps`` x ``n_envs`` env steps each, counted in ``model.num_timesteps``) on which only the value
    function is fitted, ``n_epochs`` passes of minibatches, to the rollouts' GAE(lambda) returns; the actor
    is not changed. PPO's first updates then weigh the cloned actions by advantages of the policy it has,
    not of an untrained critic. Returns each rollout's mean value loss of its first and of its last pass."""
    import torch.nn.functional as F

    if not hasattr(model, "rollout_buffer"):
        raise ValueError(f"warm_up_critic is for on-policy models (PPO); got {type(model).__name__}")
    steps = rollouts * model.n_steps * model.n_envs
    _, cb = model._setup_learn(steps, callback, reset_num_timesteps=False, tb_log_name="critic_warmup")
    cb.on_training_start(locals(), globals())
    opt = th.optim.Adam(critic_parameters(model), lr=float(model.lr_schedule(1.0)))
    losses: list[tuple[float, float]] = []
    for _ in range(rollouts):
        if not model.collect_rollouts(model.env, cb, model.rollout_buffer, n_rollout_steps=model.n_steps):
            break
        model.policy.set_training_mode(True)
        passes: list[float] = []
        for _ in range(model.n_epochs):
            epoch: list[float] = []
            for batch in model.rollout_buffer.get(model.batch_size):
                loss = F.mse_loss(batch.returns, model.policy.predict_values(batch.observations).flatten())
                opt.zero_grad()
                loss.backward()
                opt.step()
                epoch.append(float(loss.item()))
            passes.append(float(np.mean(epoch)))
        model.policy.set_training_mode(False)
        losses.append((passes[0], passes[-1]))
    cb.on_training_end()
    return losses


def add_to_replay_buffer(model: Any, data: Transitions) -> None:
    """Append the transitions to an off-policy model's (HER) replay buffer, one env at a time.

    Each transition carries its step's info where the rollout kept them (``keep_infos``), so HER can
    relabel a reward that reads the info; otherwise only the time-limit flag."""
    rb = model.replay_buffer
    for i in range(data.n_steps):
        obs = {k: data.obs[k][i : i + 1] for k in OBS_KEYS}
        nxt = {k: data.next_obs[k][i : i + 1] for k in OBS_KEYS}
        done = np.array([data.ends[i] > 0.5])
        # episodes end on a time limit (or a success hold): not a true terminal state
        info = {"is_success": 0.0} if data.infos is None else dict(data.infos[i])
        info["TimeLimit.truncated"] = bool(done[0])
        infos = [info]
        rb.add(obs, nxt, data.actions[i : i + 1], np.array([data.rewards[i]]), done, infos)
