"""SAC + HER on the goal env against its untrained policy, on held-out starts and goals.

``python benchmarks/her_goal.py [--timesteps 10000] [--seeds 0 1 2] [--episodes 50]
[--goal-distance LO HI | --far] [--max-steps N] [--no-goal-frame] [--normalize]
[--hyperparams KEY=VALUE ...] [--json PATH]`` (``OMP_NUM_THREADS=1``; ``docs/study.md``,
"Goal-conditioned SAC + HER"). Without options it runs the README's settings and budget.

Trains ``SAC("MultiInputPolicy", ...)`` with ``HerReplayBuffer`` (the README's settings,
:data:`SETTINGS`, with :class:`agents.goal_frame.GoalFrameExtractor` in the policy unless
``--no-goal-frame``; ``--hyperparams`` changes them, ``key=value`` as Python literals) on
``FuzzyNavGoal-v0`` for each seed, and evaluates the deterministic policy before and after
training on the same held-out tasks: resets with seeds from ``EVAL_SEED_START`` up (a
training env is seeded with the model's seed, so its draws are other ones). Every env, the
training env and the evaluation env alike, is made with ``goal_distance=(LO, HI)`` (default
the README's 1 to 3 m; ``--far``: the id's own goals, far apart) and ``max_steps=N`` (default
the README's 50; the episodes' time limit), so the held-out tasks come from the distribution
trained on, at other seeds. ``--normalize`` puts SB3's ``VecNormalize`` on every key of the
observations (not the reward; HER relabels the raw goals, SB3 stores them so; not with the
extractor, which reads raw positions). Prints, per seed, the success count and the mean final
distance to the goal (m) of both, and the wall clock of the training; then the test: every
seed's trained count above its untrained one, and Fisher's exact test (one-sided) on the
pooled episodes.
"""

from __future__ import annotations

import argparse
import ast
import copy
import json
import sys
import time

import gymnasium as gym
import numpy as np

import fuzzy_gym  # noqa: F401  (registers the ids)

#: the first reset seed of the held-out tasks
EVAL_SEED_START = 10_000
#: the README's settings (the extractor is added unless --no-goal-frame)
SETTINGS = {"learning_starts": 1000, "batch_size": 512, "learning_rate": 1e-3, "gamma": 0.95,
            "tau": 0.05, "policy_kwargs": {"net_arch": [256, 256]},
            "replay_buffer_kwargs": {"n_sampled_goal": 4, "goal_selection_strategy": "future"}}
#: the README's task: goals 1 to 3 m from the start, 50-step episodes
GOAL_DISTANCE, MAX_STEPS = (1.0, 3.0), 50


def evaluate(model, env_id: str, episodes: int, norm=None,
             env_kwargs: dict | None = None) -> dict[str, float]:
    """Success rate, successes and mean final and start distance to the goal (m) over
    ``episodes`` held-out tasks (``norm``: the training VecNormalize, whose statistics scale
    the observations; ``env_kwargs``: the env's, as in training)."""
    env = gym.make(env_id, **(env_kwargs or {}))
    successes, distances, starts = [], [], []
    for i in range(episodes):
        obs, info = env.reset(seed=EVAL_SEED_START + i)
        starts.append(float(info["distance_to_goal"]))
        done = False
        while not done:
            seen = obs if norm is None else norm.normalize_obs(obs)
            action, _ = model.predict(seen, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        successes.append(bool(info["is_success"]))
        distances.append(float(info["distance_to_goal"]))
    env.close()
    return {"success": float(np.mean(successes)), "successes": int(np.sum(successes)),
            "final_distance": float(np.mean(distances)),
            "start_distance": float(np.mean(starts))}


def run(env_id: str, seed: int, timesteps: int, episodes: int, settings: dict,
        normalize: bool = False, env_kwargs: dict | None = None) -> dict:
    """The untrained and the trained policy of one seed on the held-out tasks; ``normalize``:
    SB3's VecNormalize on every key of the observation (not the reward); ``env_kwargs``: the
    training and evaluation envs' keywords."""
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    kw = dict(env_kwargs or {})
    env = gym.make(env_id, **kw)
    norm = None
    if normalize:
        env = norm = VecNormalize(DummyVecEnv([lambda: gym.make(env_id, **kw)]), norm_reward=False,
                                  norm_obs_keys=["observation", "achieved_goal",
                                                 "desired_goal"])
    # a copy: SB3 writes into the policy_kwargs it is given
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, seed=seed,
                device="cpu", **copy.deepcopy(settings))
    untrained = evaluate(model, env_id, episodes, norm, kw)
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    seconds = time.perf_counter() - t0
    if norm is not None:
        norm.training = False
    trained = evaluate(model, env_id, episodes, norm, kw)
    return {"seed": seed, "timesteps": timesteps, "train_s": round(seconds, 1),
            "untrained": untrained, "trained": trained}


def fisher_greater(trained: int, untrained: int, episodes: int) -> float:
    """One-sided p-value of Fisher's exact test that ``trained`` successes in ``episodes``
    are more than ``untrained`` in as many (scipy's ``fisher_exact``)."""
    from scipy.stats import fisher_exact

    table = [[trained, episodes - trained], [untrained, episodes - untrained]]
    return float(fisher_exact(table, alternative="greater").pvalue)


def verdict(rows: list[dict]) -> dict:
    """The stated test over the seeds' rows: every seed's trained count above its untrained
    count, and Fisher's one-sided p on the pooled episodes."""
    trained = sum(r["trained"]["successes"] for r in rows)
    untrained = sum(r["untrained"]["successes"] for r in rows)
    episodes = sum(r["episodes"] for r in rows)
    every = all(r["trained"]["successes"] > r["untrained"]["successes"] for r in rows)
    return {"trained": trained, "untrained": untrained, "episodes": episodes,
            "every_seed_above": every, "fisher_p": fisher_greater(trained, untrained, episodes)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="FuzzyNavGoal-v0")
    p.add_argument("--timesteps", type=int, default=10_000)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--hyperparams", nargs="*", default=[], metavar="KEY=VALUE")
    p.add_argument("--no-goal-frame", action="store_true",
                   help="without GoalFrameExtractor in the policy")
    p.add_argument("--normalize", action="store_true",
                   help="VecNormalize on the observations (not the reward)")
    p.add_argument("--goal-distance", type=float, nargs=2, default=GOAL_DISTANCE,
                   metavar=("LO", "HI"),
                   help="goals LO to HI m from the start, in training and evaluation "
                        "(default: %(default)s)")
    p.add_argument("--far", action="store_true",
                   help="the id's own goals (no goal_distance)")
    p.add_argument("--max-steps", type=int, default=MAX_STEPS, metavar="N",
                   help="the episodes' time limit, in training and evaluation "
                        "(default: %(default)s; 0: the id's)")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    settings = dict(SETTINGS)
    for item in args.hyperparams:
        key, _, value = item.partition("=")
        settings[key] = ast.literal_eval(value)
    if not args.no_goal_frame:
        if args.normalize:
            p.error("--normalize: the goal frame extractor reads raw positions "
                    "(add --no-goal-frame)")
        from agents.goal_frame import GoalFrameExtractor

        settings["policy_kwargs"] = {**settings.get("policy_kwargs", {}),
                                     "features_extractor_class": GoalFrameExtractor}
    env_kwargs: dict = {}
    if not args.far:
        env_kwargs["goal_distance"] = tuple(args.goal_distance)
    if args.max_steps:
        env_kwargs["max_steps"] = args.max_steps
    rows = []
    for seed in args.seeds:
        row = run(args.env, seed, args.timesteps, args.episodes, settings, args.normalize,
                  env_kwargs)
        row["episodes"] = args.episodes
        rows.append(row)
        print(json.dumps(row), flush=True)
    test = verdict(rows)
    print(json.dumps({"test": test}), flush=True)
    result = {"env": args.env, "env_kwargs": env_kwargs, "settings": repr(settings),
              "normalize": args.normalize, "eval_seeds": [EVAL_SEED_START,
                                                          EVAL_SEED_START + args.episodes - 1],
              "episodes": args.episodes, "runs": rows, "test": test}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
