"""A small map and hyperparameters so a few hundred training steps run quickly (shared by tests)."""

from pathlib import Path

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


def fake_trial(calls, stop_at=None):
    """A stand-in for a trial (no training): its episodes on every suite, its model file; the
    run stopped at trial ``stop_at``."""
    def run(trial):
        calls.append(f"{trial['label']}-s{trial['seed']}")
        if trial["label"] == stop_at:
            raise KeyboardInterrupt
        Path(trial["out"]).mkdir(parents=True, exist_ok=True)
        (Path(trial["out"]) / "model.zip").write_bytes(b"")
        eps = [{"scenario": s["name"], "agent": trial["label"], "seed": 0, "success": True,
                "collision": False, "timeout": False, "steps": 40, "path_ratio": 1.25, "spl": 0.8,
                "train_seed": trial["seed"], "suite": suite}
               for suite, scens in trial["suites"].items() for s in scens]
        return {"label": trial["label"], "algo": trial["algo"], "mode": trial["mode"],
                "on_top": trial["mode"], "seed": trial["seed"], "timesteps": trial["timesteps"],
                "train": {"model": str(Path(trial["out"]) / "model.zip")}, "eval_seconds": 0.0,
                "episodes": eps, "curve": None}

    return run
