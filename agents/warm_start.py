"""A warm start from the scripted expert: behaviour cloning of
:class:`~agents.fuzzy_policy.FuzzyPolicy`.

``fuzzy-gym train --warm-start bc`` (``train(..., warm_start="bc")``) runs, before RL:

1. :func:`collect_demonstrations`: the planner drives its own env (the training env id
   and map settings, a seed of its own) for ``warm_start_steps`` env steps; every
   observation, the planner's action and the reward are kept.
2. :func:`behaviour_clone`: the SB3 policy's deterministic action is regressed onto the
   planner's (mean squared error, Adam), on the observations as the policy sees them
   (through the run's ``VecNormalize``, whose statistics the demonstrations seed). For
   an actor-critic policy (PPO) the value head is fitted to the demonstrations'
   discounted returns in the same loop, so the first PPO update does not start from a
   critic that knows nothing of the cloned behaviour. For SAC and TD3 the actor is
   cloned and the critics are left to RL.

This is SB3's own pretraining loop (a few lines of torch on the policy's modules), not
the ``imitation`` library: imitation 1.0 pins gymnasium 0.29 and stable-baselines3 2.2,
older than the versions this project runs on.

The demonstration steps are extra env steps the learned agent profits from; ``train``
records them (``warm_start`` in ``config.yml``) and the study reports them beside the
RL budget.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from agents.fuzzy_policy import FuzzyPolicy

__all__ = [
    "Demonstrations",
    "collect_demonstrations",
    "behaviour_clone",
    "WARM_STARTS",
    "DART_NOISE",
]

WARM_STARTS = ("none", "bc")
DART_NOISE = 0.3  # std of the noise on the executed action while demonstrating (actions in [-1, 1])


@dataclasses.dataclass
class Demonstrations:
    """The planner's transitions, in the order it drove them.

    ``observations`` (N, obs_dim) as the env returns them (not normalised),
    ``actions`` (N, act_dim) the planner's, ``rewards`` (N,), ``ends`` (N,) 1 where
    the transition ends an episode (terminated or truncated), ``terminated`` (N,) 1
    where it ends it for good (goal or collision: no value after it).
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    ends: np.ndarray
    terminated: np.ndarray
    episodes: int
    successes: int
    seconds: float

    def __len__(self) -> int:
        return len(self.actions)

    def returns(self, gamma: float, rewards: np.ndarray | None = None) -> np.ndarray:
        """Discounted return from each step to its episode's end (0 after a terminal step;
        a truncated or unfinished episode is cut there, also with 0)."""
        r = self.rewards if rewards is None else rewards
        out = np.zeros(len(r))
        acc = 0.0
        for i in range(len(r) - 1, -1, -1):
            if self.ends[i]:
                acc = 0.0
            acc = r[i] + gamma * acc
            out[i] = acc
        return out


def collect_demonstrations(
    env: Any, steps: int, seed: int = 0, noise: float = DART_NOISE
) -> Demonstrations:
    """``steps`` env steps of :class:`FuzzyPolicy` driving ``env`` (a Gymnasium env, reset
    with ``seed`` then unseeded, as a training env is).

    The env is stepped with the planner's action plus Gaussian noise of standard deviation
    ``noise`` (clipped to the action space), while the planner's own action is kept as the
    label (DART, Laskey et al. 2017): the demonstrations then cover the states just off the
    planner's paths, where a clone's small errors take it, and the planner's field gives the
    right action there too. ``noise=0`` records the planner's paths only.
    """
    steps = int(steps)
    if steps < 1:
        raise ValueError(f"warm_start_steps: must be positive, got {steps}")
    if not (np.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise: must be a finite number >= 0, got {noise!r}")
    policy = FuzzyPolicy(env)
    rng = np.random.default_rng(int(seed))
    low, high = env.action_space.low, env.action_space.high
    obs_buf = np.empty((steps, *env.observation_space.shape), dtype=np.float32)
    act_buf = np.empty((steps, *env.action_space.shape), dtype=np.float32)
    rew = np.empty(steps)
    ends = np.zeros(steps, dtype=np.int8)
    term = np.zeros(steps, dtype=np.int8)
    episodes = successes = 0
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=int(seed))
    policy.reset()
    for i in range(steps):
        action, _ = policy.predict(obs)
        obs_buf[i] = obs
        act_buf[i] = action
        if noise > 0:
            action = np.clip(action + rng.normal(0.0, noise, size=action.shape), low, high).astype(
                np.float32
            )
        obs, reward, terminated, truncated, info = env.step(action)
        rew[i] = reward
        if terminated or truncated:
            ends[i], term[i] = 1, int(terminated)
            episodes += 1
            successes += int(bool(info.get("is_success")))
            obs, _ = env.reset()
            policy.reset()
    return Demonstrations(
        obs_buf, act_buf, rew, ends, term, episodes, successes, time.perf_counter() - t0
    )


def _normalised(model: Any, demos: Demonstrations, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """The observations and rewards as the policy and critic see them in training: the run's
    ``VecNormalize`` statistics are first updated with the demonstrations (as if its envs
    had driven them), then applied."""
    vn = model.get_vec_normalize_env()
    obs, rew = demos.observations, demos.rewards
    if vn is None:
        return obs, rew
    if vn.norm_obs:
        vn.obs_rms.update(obs)
        obs = vn.normalize_obs(obs)
    if vn.norm_reward:
        running = np.zeros(len(rew))
        acc = 0.0
        for i, r in enumerate(rew):  # VecNormalize's running discounted return, its own gamma
            acc = acc * vn.gamma + r
            running[i] = acc
            if demos.ends[i]:
                acc = 0.0
        vn.ret_rms.update(running)
        rew = vn.normalize_reward(rew)
    return np.asarray(obs, dtype=np.float32), np.asarray(rew)


def behaviour_clone(
    model: Any,
    demos: Demonstrations,
    epochs: int = 20,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    seed: int = 0,
) -> dict[str, Any]:
    """Regress ``model``'s policy (an SB3 PPO, A2C, SAC or TD3) onto ``demos`` in place.

    Returns ``{"epochs", "updates", "action_mse", "value_mse", "seconds"}`` (the last
    epoch's mean losses; ``value_mse`` None where no value head is fitted).
    """
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    policy = model.policy
    gamma = float(getattr(model, "gamma", 0.99))
    obs, rew = _normalised(model, demos, gamma)
    low, high = model.action_space.low, model.action_space.high
    target = np.clip(demos.actions, low, high)
    actor_critic = isinstance(policy, ActorCriticPolicy)
    if not actor_critic:
        target = policy.scale_action(target)  # SAC/TD3 actors act in [-1, 1] (squashed)
    obs_t = torch.as_tensor(obs, dtype=torch.float32)
    act_t = torch.as_tensor(target, dtype=torch.float32)
    ret_t = torch.as_tensor(demos.returns(gamma, rew), dtype=torch.float32)
    params = list(policy.parameters()) if actor_critic else list(policy.actor.parameters())
    opt = torch.optim.Adam(params, lr=float(learning_rate))
    gen = torch.Generator().manual_seed(int(seed))
    n = len(demos)
    t0 = time.perf_counter()
    policy.set_training_mode(True)
    updates = 0
    action_loss = value_loss = float("nan")
    for _ in range(int(epochs)):
        perm = torch.randperm(n, generator=gen)
        a_sum = v_sum = 0.0
        for start in range(0, n, int(batch_size)):
            idx = perm[start : start + int(batch_size)]
            if actor_critic:
                pred = policy.get_distribution(obs_t[idx]).mode()
                a_loss = torch.nn.functional.mse_loss(pred, act_t[idx])
                v_loss = torch.nn.functional.mse_loss(
                    policy.predict_values(obs_t[idx]).flatten(), ret_t[idx]
                )
                loss = a_loss + 0.5 * v_loss
                v_sum += float(v_loss.detach()) * len(idx)
            else:
                pred = (
                    policy.actor(obs_t[idx], deterministic=True)
                    if hasattr(policy.actor, "action_dist")
                    else policy.actor(obs_t[idx])
                )
                loss = a_loss = torch.nn.functional.mse_loss(pred, act_t[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            updates += 1
            a_sum += float(a_loss.detach()) * len(idx)
        action_loss = a_sum / n
        value_loss = v_sum / n if actor_critic else None
    policy.set_training_mode(False)
    if hasattr(policy, "actor_target"):  # TD3: the target actor starts where the actor is
        policy.actor_target.load_state_dict(policy.actor.state_dict())
    return {
        "epochs": int(epochs),
        "updates": updates,
        "action_mse": action_loss,
        "value_mse": value_loss,
        "seconds": time.perf_counter() - t0,
    }
