r"""Void closure: do the faces of a void touch or cross in the deformed state?

No contact between void faces is modelled: once the faces of a void meet, the FE lets them
pass through each other and the curve beyond is not physical. :class:`VoidOutline` detects it
after each converged increment (:func:`fecharac.loadcases.run_case` then stops the case, keeping
the increments before).

The outline. In the structured cylindrical mesh (:mod:`fecharac.mesh`) every void is a block of
left-out grid cells, so its boundary at each axial node level ``k`` is a closed polygon of mesh
edges: the inner arc, the two end faces and the outer arc (through the fillet nodes where the
ends are rounded). Its segments are the in-plane edges, at level ``k``, of the cell faces
between a void cell and a rubber cell; a segment with a node no cell uses (a void bounded by a
bonded member: the member's own face) is left out, so there only the rubber faces are checked
against each other.

The test, per void (each kidney of a pair on its own) and level: the deformed polygon, its
nodes at ``x = X + u`` projected on the cross-section (x, y), must stay simple and keep its
orientation. Its signed area (the segments run counterclockwise about the void) must stay
positive (a face passed whole through the opposite one, without any two sides crossing, turns
it over; checked where the outline is a whole loop), and two of its
segments that share no node must neither cross (each straddles the other's line, the
orientations, divided by the square of the longer of the segment's length and the
outline's shortest undeformed segment, beyond ``1e-9``) nor touch (an end point
within :data:`TOUCH` × the outline's shortest undeformed segment of the other segment). All
pairs of a level are tested at once (a few thousand pairs for a 2000-hex voided part:
microseconds against the increment's Newton solve). The axial motion is ignored: exact for
motions normal to the axis (radial, torsional), the closure of each cross-section for a tilt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TOUCH = 1e-6
"""Faces closer than this fraction of the outline's shortest undeformed segment touch."""
_STRADDLE = 1e-9
"""Normalised orientation beyond which a point lies clearly on one side of a segment's line."""


@dataclass(frozen=True)
class VoidOutline:
    """The void outlines of a mesh as segments, and the segment pairs to test.

    Attributes
    ----------
    segments : (n, 2) node indices of each outline segment, the void on its left.
    hole : (n,) the kidney each belongs to (0, 1, ...: the voids in file order, a mirrored
        void's two kidneys in turn).
    void : (n,) the ``[[geometry.void]]`` each belongs to (from 0).
    pairs : (m, 2) segment indices of the same kidney and level that share no node.
    scale : m, the shortest undeformed segment (the length scale of :data:`TOUCH`).
    loop : (n,) index of each segment's (kidney, level) outline if that outline is a whole
        loop (every node starts one segment and ends one), else −1.
    """

    segments: np.ndarray
    hole: np.ndarray
    void: np.ndarray
    pairs: np.ndarray
    scale: float
    loop: np.ndarray

    @classmethod
    def build(cls, segments: np.ndarray, hole: np.ndarray, void: np.ndarray, level: np.ndarray,
              X: np.ndarray) -> "VoidOutline":
        """From the segments (n, 2), their kidney, void and axial level (n,) and the reference
        node coordinates ``X`` (n_nodes, 3) (m)."""
        segments = np.asarray(segments, dtype=np.int64).reshape(-1, 2)
        pairs, loop = [], np.full(segments.shape[0], -1)
        for number, group in enumerate(np.unique(np.stack([hole, level]), axis=1).T):
            members = np.flatnonzero((hole == group[0]) & (level == group[1]))
            i, j = np.triu_indices(members.size, 1)
            a, b = segments[members[i]], segments[members[j]]
            apart = (a[:, :, None] != b[:, None, :]).all(axis=(1, 2))
            pairs.append(np.stack([members[i][apart], members[j][apart]], axis=1))
            starts, ends = (np.sort(segments[members, k]) for k in (0, 1))
            if np.array_equal(starts, ends) and np.unique(starts).size == starts.size:
                loop[members] = number
        lengths = np.linalg.norm(X[segments[:, 1], :2] - X[segments[:, 0], :2], axis=1)
        return cls(segments, np.asarray(hole), np.asarray(void),
                   np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=np.int64),
                   float(lengths.min()) if lengths.size else 0.0, loop)

    def areas(self, x: np.ndarray) -> np.ndarray:
        """Signed area (m²) of each whole loop at the node positions ``x`` (n_nodes, 3) (m),
        by :attr:`loop` number (0 for a number that is no whole loop)."""
        a, b = x[self.segments[:, 0], :2], x[self.segments[:, 1], :2]
        whole = self.loop >= 0
        twice = a[whole, 0] * b[whole, 1] - a[whole, 1] * b[whole, 0]
        return 0.5 * np.bincount(self.loop[whole], weights=twice,
                                 minlength=int(self.loop.max()) + 1)

    def closed(self, x: np.ndarray) -> int | None:
        """The ``[[geometry.void]]`` (from 0) whose faces touch or cross at the node positions
        ``x`` (n_nodes, 3) (m), or None if every outline is still simple."""
        if not self.segments.size:
            return None
        whole = self.loop >= 0
        if whole.any():
            turned = np.flatnonzero(self.areas(x)[self.loop[whole]] <= 0.0)
            if turned.size:
                return int(self.void[np.flatnonzero(whole)[turned[0]]])
        if not self.pairs.size:
            return None
        xy = x[:, :2]
        s = self.segments
        p1, p2 = xy[s[self.pairs[:, 0], 0]], xy[s[self.pairs[:, 0], 1]]
        q1, q2 = xy[s[self.pairs[:, 1], 0]], xy[s[self.pairs[:, 1], 1]]
        dp, dq = p2 - p1, q2 - q1
        lp, lq = np.linalg.norm(dp, axis=1), np.linalg.norm(dq, axis=1)

        def side(d, length, origin, point):
            return (d[:, 0] * (point[:, 1] - origin[:, 1]) - d[:, 1] * (point[:, 0] - origin[:, 0])) \
                / np.maximum(length, self.scale) ** 2

        a1, a2 = side(dp, lp, p1, q1), side(dp, lp, p1, q2)
        b1, b2 = side(dq, lq, q1, p1), side(dq, lq, q1, p2)
        crossing = ((a1 * a2 < 0) & (np.minimum(abs(a1), abs(a2)) > _STRADDLE)
                    & (b1 * b2 < 0) & (np.minimum(abs(b1), abs(b2)) > _STRADDLE))
        gap = np.min([_distance(q1, p1, dp), _distance(q2, p1, dp), _distance(p1, q1, dq),
                      _distance(p2, q1, dq)], axis=0)
        found = np.flatnonzero(crossing | (gap <= TOUCH * self.scale))
        return None if found.size == 0 else int(self.void[self.pairs[found[0], 0]])


def _distance(point: np.ndarray, start: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Distance (m) of each point (m, 2) from the segment ``start + t d``, ``0 ≤ t ≤ 1``."""
    squared = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", point - start, d) / np.where(squared > 0, squared, 1.0),
                0.0, 1.0)
    return np.linalg.norm(point - start - t[:, None] * d, axis=1)
