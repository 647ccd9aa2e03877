"""The state of a multibody system and the body kinematics derived from it.

State of ``n`` moving bodies (the ground is not part of it):

- positions ``q`` (n, 7): CoM ``r`` (global, m) and Euler parameters ``p`` (body → global);
- velocities ``u`` (n, 6): CoM velocity ``ṙ`` (global, m/s) and angular velocity ``ω'`` in
  *body* axes (rad/s) — the velocity variables of the equations of motion, docs/conventions.md §3.2.

Flat vector used by the integrators: ``y = [q.ravel(), u.ravel()]`` (length 13 n).
:class:`Kinematics` holds per-body arrays with one extra last row for the ground (identity
rotation, zero position and velocity), so body index ``-1`` always means the ground.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from mbsim import rotations


@dataclass(frozen=True)
class State:
    """Time ``t`` (s), positions ``q`` (n, 7) and velocities ``u`` (n, 6)."""

    t: float
    q: np.ndarray
    u: np.ndarray

    @property
    def n_bodies(self) -> int:
        return self.q.shape[0]

    @property
    def r(self) -> np.ndarray:
        """CoM positions (n, 3), global, m."""
        return self.q[:, :3]

    @property
    def p(self) -> np.ndarray:
        """Euler parameters (n, 4)."""
        return self.q[:, 3:]

    @property
    def v(self) -> np.ndarray:
        """CoM velocities (n, 3), global, m/s."""
        return self.u[:, :3]

    @property
    def w_body(self) -> np.ndarray:
        """Angular velocities in body axes (n, 3), rad/s."""
        return self.u[:, 3:]

    def flat(self) -> np.ndarray:
        """``y = [q.ravel(), u.ravel()]``."""
        return np.concatenate([self.q.ravel(), self.u.ravel()])

    @classmethod
    def from_flat(cls, t: float, y: np.ndarray, n: int) -> "State":
        y = np.asarray(y, dtype=float)
        return cls(float(t), y[: 7 * n].reshape(n, 7).copy(), y[7 * n:].reshape(n, 6).copy())

    def with_(self, *, t=None, q=None, u=None) -> "State":
        """A copy with some fields replaced."""
        return State(self.t if t is None else float(t), self.q if q is None else q,
                     self.u if u is None else u)


@dataclass(frozen=True)
class Kinematics:
    """Per-body kinematics, ``n + 1`` rows (the last is the ground).

    ``r`` CoM (global, m), ``A`` rotation body → global, ``v`` CoM velocity (global, m/s),
    ``w`` angular velocity (global, rad/s), ``w_body`` angular velocity (body axes, rad/s).
    With a batch of states the arrays carry leading batch axes (``r`` is (..., n + 1, 3)).
    """

    @property
    def batch(self) -> tuple[int, ...]:
        return self.r.shape[:-2]

    def member(self, k: int) -> "Kinematics":
        """State ``k`` of a batch of one leading axis."""
        return Kinematics(self.r[k], self.A[k], self.v[k], self.w[k], self.w_body[k])

    r: np.ndarray
    A: np.ndarray
    v: np.ndarray
    w: np.ndarray
    w_body: np.ndarray

    @functools.cached_property
    def stacked(self) -> tuple[np.ndarray, ...]:
        """``(r, A, v, w, w_body)`` as C-contiguous arrays with one flat batch axis,
        ``(B, n + 1, 3)`` and ``(B, n + 1, 3, 3)`` (B = 1 for a single state): what the compiled
        force kernels take. Computed once per :class:`Kinematics`."""
        rows = self.r.shape[-2]
        return tuple(np.ascontiguousarray(x, dtype=float).reshape((-1, rows) + x.shape[-1 - k:])
                     for x, k in ((self.r, 0), (self.A, 1), (self.v, 0), (self.w, 0), (self.w_body, 0)))


def kinematics(q: np.ndarray, u: np.ndarray) -> Kinematics:
    """Body kinematics from ``q`` (..., n, 7) and ``u`` (..., n, 6) — leading axes are a batch of
    states; Euler parameters are normalised first. Arrays get ``n + 1`` rows (ground last)."""
    n = q.shape[-2]
    batch = q.shape[:-2]
    qf = np.ascontiguousarray(q, dtype=float).reshape(-1, n, 7)
    uf = np.ascontiguousarray(u, dtype=float).reshape(-1, n, 6)
    nb = qf.shape[0]
    r, v, w, wb = (np.empty((nb, n + 1, 3)) for _ in range(4))
    a = np.empty((nb, n + 1, 3, 3))
    rotations.body_kinematics(qf, uf, r, a, v, w, wb)
    if len(batch) == 1:                             # a flat batch: the arrays as they are
        kin = Kinematics(r, a, v, w, wb)
    else:
        rows = batch + (n + 1,)
        kin = Kinematics(r.reshape(rows + (3,)), a.reshape(rows + (3, 3)), v.reshape(rows + (3,)),
                         w.reshape(rows + (3,)), wb.reshape(rows + (3,)))
    kin.__dict__["stacked"] = (r, a, v, w, wb)      # the cached property, already at hand
    return kin
