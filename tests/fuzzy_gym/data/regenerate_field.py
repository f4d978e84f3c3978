"""Regenerate ``tests/fuzzy_gym/data/field_golden.npz``: the planner's field on fixed points of
fixed maps.

    python tests/fuzzy_gym/data/regenerate_field.py

The fixture pins the reference velocity of eq. 17 (with the guide's floor,
:mod:`fuzzy_gym.fuzzy.guide`) and the four rule weights (``avoid``, ``goal``,
``drift``, ``shift``) at about 2,000 points per map on the
12 bundled maps of ``BUNDLED`` and on 10 generated maps (seeds 0-4 with 10 obstacles, seeds
5-9 with 30), so a rewrite of the field can be checked against the field it
replaces (``tests/fuzzy_gym/fuzzy/test_field_golden.py``). Where the floor changes the
velocity, the rules' own (``guide_floor=0``) is recorded too (``floored``: the
points, ``velocity_rules``). Regenerate it only for a deliberate change of the
field, and say so in the commit.

Points: 1,400 uniform in the arena (inside obstacles too), 600 within 0.6 m of a
crisp-graph piece (where Rule III and the junction rules act). Coordinates are
rounded to float32 values, so the file stays small and reloads bit-exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fuzzy_gym import FuzzyPlanner, generate_scenario, load_scenario

OUT = Path(__file__).with_name("field_golden.npz")
N_UNIFORM, N_RIDGE = 1400, 600
GENERATED = [(seed, 10 if seed < 5 else 30) for seed in range(10)]
# the bundled maps of the recording, by name (maps bundled later are not in it: a map's points
# are drawn with a seed from its position in this list)
BUNDLED = ("clutter_a", "clutter_b", "corridor", "default", "fig9_s1", "fig9_s2",
           "goal_in_pocket", "indoor", "narrow_gap", "nested_trap", "start_in_pocket", "u_trap")


def maps() -> list[tuple[str, object]]:
    """``(label, scenario)`` of every map in the fixture, in a fixed order."""
    out = [(name, load_scenario(name)) for name in BUNDLED]
    out += [(f"generated:{seed}:{n}", generate_scenario(seed, n_obstacles=n))
            for seed, n in GENERATED]
    return out


def scenario_for(label: str):
    """The scenario a fixture label names (a bundled name or ``generated:SEED:N``)."""
    if label.startswith("generated:"):
        _, seed, n = label.split(":")
        return generate_scenario(int(seed), n_obstacles=int(n))
    return load_scenario(label)


def sample_points(planner: FuzzyPlanner, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = planner.arena
    uni = rng.uniform([xmin, ymin], [xmax, ymax], size=(N_UNIFORM, 2))
    pieces = planner.crisp.pieces
    if len(pieces):
        k = rng.integers(len(pieces), size=N_RIDGE)
        t = rng.uniform(size=(N_RIDGE, 1))
        ridge = (pieces[k, :2] + t * (pieces[k, 2:] - pieces[k, :2])
                 + rng.normal(scale=0.3, size=(N_RIDGE, 2)))
    else:
        ridge = rng.uniform([xmin, ymin], [xmax, ymax], size=(N_RIDGE, 2))
    pts = np.concatenate([uni, ridge]).astype(np.float32).astype(np.float64)
    return np.clip(pts, [xmin, ymin], [xmax, ymax])


def main() -> None:
    labels, points, velocity, weights, offsets = [], [], [], [], [0]
    floored, velocity_rules = [], []
    for i, (label, scenario) in enumerate(maps()):
        planner = FuzzyPlanner.from_scenario(scenario)
        pts = sample_points(planner, seed=1000 + i)
        w = planner.rule_weights(pts)
        labels.append(label)
        points.append(pts.astype(np.float32))
        v = planner.velocity(pts)
        velocity.append(v)
        weights.append(np.stack([w["avoid"], w["goal"], w["drift"], w["shift"]], axis=1))
        # the rules' field alone (guide_floor=0) where the guide's floor changed it
        v_rules = planner.replace(guide_floor=0.0).velocity(pts)
        changed = np.flatnonzero(np.any(v_rules != v, axis=1))
        floored.append(offsets[-1] + changed)
        velocity_rules.append(v_rules[changed])
        offsets.append(offsets[-1] + len(pts))
        print(f"{label}: {len(pts)} points, the floor changes {len(changed)}")
    np.savez_compressed(OUT, labels=np.array(labels), offsets=np.array(offsets),
                        points=np.concatenate(points),
                        velocity=np.concatenate(velocity), weights=np.concatenate(weights),
                        weight_names=np.array(["avoid", "goal", "drift", "shift"]),
                        floored=np.concatenate(floored),
                        velocity_rules=np.concatenate(velocity_rules))
    print(f"wrote {OUT} ({OUT.stat().st_size / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
