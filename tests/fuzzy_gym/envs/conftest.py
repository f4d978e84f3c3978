"""Shared fixtures: headless pygame and tiny hand-built worlds."""

from __future__ import annotations

import pytest

import fuzzy_gym  # noqa: F401  (registers the ids)


@pytest.fixture(autouse=True)
def _headless_pygame(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_AUDIODRIVER", "dummy")


def world(obstacles=(), start=(2.0, 5.0, 0.0), goal=(8.0, 8.0), arena=(0, 0, 10, 10), **extra):
    """A scenario dict: a 10 x 10 m arena, robot radius 0.2."""
    return {
        "name": "test_world",
        "arena": list(arena),
        "robot": {"radius": 0.2, "start": list(start)},
        "goal": list(goal),
        "obstacles": [list(map(list, o)) for o in obstacles],
        **extra,
    }


@pytest.fixture
def make_world():
    return world
