"""A small map and hyperparameters so a few hundred training steps run quickly (shared by tests)."""

SMALL = {
    "name": "small",
    "arena": [0, 0, 8, 8],
    "robot": {"radius": 0.2, "start": [1.0, 4.0, 0.0]},
    "goal": [7.0, 4.0],
    "obstacles": [[[3.5, 3.0], [4.5, 3.0], [4.5, 5.0], [3.5, 5.0]]],
    "max_steps": 50,
}
#: the small map with time for the scripted agents to arrive
SMALL_300 = {**SMALL, "max_steps": 300}
_SMALL_NET = "dict(net_arch=[32, 32])"
TINY = {  # hyperparameter overrides so 256 steps do some learning, quickly
    "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1},
    "sac": {"learning_starts": 64, "batch_size": 32, "buffer_size": 1000,
            "policy_kwargs": _SMALL_NET},
    "td3": {"learning_starts": 64, "batch_size": 32, "buffer_size": 1000,
            "policy_kwargs": _SMALL_NET},
}
