"""The env's lidar scene: obstacle edges that an added obstacle extends, never rebuilds.

:class:`GrowingScene` is a :class:`~fuzzy_gym.geometry.SegmentScene` (the same segments, in
the same order, as one built from every part at once) to which :meth:`GrowingScene.add`
appends an obstacle's edges: an event costs its own edges, not the map's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fuzzy_gym.geometry import SegmentScene, ccw, polygon_segments

__all__ = ["GrowingScene"]


def _keys(edges: np.ndarray) -> list[tuple[float, float, float, float]]:
    """Each edge's identity: its end points rounded to 1e-9 m (as ``SegmentScene`` pairs them)."""
    return list(map(tuple, np.round(edges, 9).tolist()))


class GrowingScene(SegmentScene):
    """A lidar scene that obstacles can be added to.

    ``SegmentScene`` drops the edges two parts share in opposite directions (a diagonal
    inside a polygon). :meth:`add` keeps that rule: the new parts' edges are paired among
    themselves; where one pairs with an edge already in the scene (two obstacles sharing an
    edge exactly), the scene is rebuilt from every part, so the segments always equal those of
    ``SegmentScene(all parts)``. ``edges_built`` counts the part edges processed since the
    scene was made (the scene's own, each added obstacle's, every part's again on a rebuild).
    """

    def __init__(self, parts: Sequence[np.ndarray], arena: Sequence[float],
                 beam_angles: np.ndarray, max_range: float, owners: Sequence[int] | None = None):
        self._parts = [ccw(np.asarray(p, dtype=float)) for p in parts]
        self._build(self._parts, arena, beam_angles, max_range, owners)  # SegmentScene's
        # every part edge's key (_keys), made when an obstacle is first added (None: not yet)
        self._edge_keys: set | None = None
        self._arena = tuple(arena)
        self._owners = list(range(len(parts)) if owners is None else owners)
        self.edges_built = sum(len(p) for p in self._parts)
        self._store(self.segments, self.owner, capacity=2 * len(self.segments) + 16)

    def add(self, parts: Sequence[np.ndarray], owner: int) -> None:
        """Append the edges of obstacle ``owner``'s convex parts (CCW ``(k, 2)`` arrays)."""
        if self._edge_keys is None:
            self._edge_keys = set(_keys(polygon_segments(self._parts)))
        parts = [ccw(np.asarray(p, dtype=float)) for p in parts]
        self._parts.extend(parts)
        self._owners.extend([owner] * len(parts))
        edges = polygon_segments(parts)
        self.edges_built += len(edges)
        keys = _keys(edges)
        if any((k[2], k[3], k[0], k[1]) in self._edge_keys for k in keys):
            self._rebuild()
            return
        new = set(keys)
        keep = np.asarray([(k[2], k[3], k[0], k[1]) not in new for k in keys], dtype=bool)
        self._edge_keys.update(new)
        self._append(edges[keep], owner)

    def _append(self, edges: np.ndarray, owner: int) -> None:
        """Put ``edges`` after the obstacle edges, before the four walls (amortised growth)."""
        n, k = self._n_obstacle_edges, len(edges)
        if n + k + 4 > len(self._seg_buf):
            self._store(self.segments, self.owner, capacity=2 * (n + k + 4))
        seg, own = self._seg_buf, self._own_buf
        seg[n + k:n + k + 4] = seg[n:n + 4]  # the walls move up
        own[n + k:n + k + 4] = -1
        seg[n:n + k] = edges
        own[n:n + k] = owner
        self._n_obstacle_edges = n + k
        self._expose()

    def _rebuild(self) -> None:
        """Every edge again, from every part (``SegmentScene``'s construction)."""
        full = SegmentScene(self._parts, self._arena, self.beam_angles, self.max_range,
                            self._owners)
        self.edges_built += sum(len(p) for p in self._parts)
        self._edge_keys = set(_keys(polygon_segments(self._parts)))
        self._store(full.segments, full.owner, capacity=2 * len(full.segments) + 16)

    def _store(self, segments: np.ndarray, owner: np.ndarray, capacity: int) -> None:
        self._seg_buf = np.zeros((capacity, 4))
        self._own_buf = np.full(capacity, -1, dtype=np.int64)
        self._seg_buf[:len(segments)] = segments
        self._own_buf[:len(owner)] = owner
        self._n_obstacle_edges = len(segments) - 4
        self._expose()

    def _expose(self) -> None:
        """``segments`` and ``owner``: read-only views of the used rows."""
        m = self._n_obstacle_edges + 4
        self.segments = self._seg_buf[:m]
        self.segments.flags.writeable = False
        self.owner = self._own_buf[:m]
        self.owner.flags.writeable = False

    def copy(self) -> GrowingScene:
        """An independent scene with the same segments (for an episode to grow)."""
        clone = object.__new__(GrowingScene)
        clone.__setstate__(self.__getstate__())
        clone._parts = list(self._parts)
        clone._owners = list(self._owners)
        clone._edge_keys = None if self._edge_keys is None else set(self._edge_keys)
        clone._seg_buf = self._seg_buf.copy()
        clone._own_buf = self._own_buf.copy()
        clone._expose()
        return clone

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["segments"], state["owner"]  # views of the buffers, rebuilt on load
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._expose()
