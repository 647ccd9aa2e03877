"""Redundant joint equations: found once, when a model is built, and removed from its equations.

A planar linkage made of revolute joints in 3-D has more joint equations than independent
constraints (a planar four-bar: 20 equations, rank 17). The equations are consistent, but the
constraint Jacobian ``Φ_q`` (m × 6n) is rank deficient, so the Schur complement
``Φ_q M⁻¹ Φ_qᵀ`` is singular and the multipliers are not unique. As in Adams and Chrono, the
dependent equations are detected once and dropped; the model keeps them on record
(:attr:`mbsim.model.Model.removed_constraints`) and the compiled kernels evaluate only the rest.

Detection: a QR factorisation ``Φ_qᵀ = Q R`` by Gram–Schmidt with reorthogonalisation, the columns
(joint equations) taken in the order the joints were defined and each scaled to unit length
(rows of ``Φ_q`` mix metres and radians; scaling does not change the rank). An equation is kept
when its residual ``|R_kk|``, the distance of its gradient from the span of the equations kept
before it, exceeds :data:`TOLERANCE`; since the largest possible diagonal is 1, the tolerance is
relative to the largest diagonal. Thus the equations of the joint that closes a loop are the ones
removed. Driver equations are taken last and never removed: a driver that depends on the other
joints drives a coordinate they already fix, and :func:`mbsim.assembly.assemble` refuses it. This
is a pivoted QR whose pivot rule is "the next column in order that is independent".

The Jacobian is evaluated at the configuration in which the geometry was given (the bodies'
initial positions): every joint holds exactly there except distance joints with a given length
and drivers with ``f(0) ≠ 0``. :func:`mbsim.assembly.assemble` checks again, at the assembled
configuration, that the remaining equations are independent (a linkage at a dead point is not).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from mbsim.joints import primitives as prim
from mbsim.joints.types import JointTable
from mbsim.state import kinematics

TOLERANCE = 1e-9
"""An equation whose unit gradient lies within this distance of the span of the equations kept
before it is redundant. Exactly redundant equations leave round-off (the four-bar of
``data/models``: 6e-33); the equations kept in the shipped vehicle (both joint variants) and the
examples leave 0.12 or more. A constraint independent by less than 1e-9 would need reactions
~1e9 times its load to act, which no physical model means."""


class Redundant(enum.Enum):
    """What :meth:`mbsim.model.ModelBuilder.build` does with redundant joint equations."""

    REMOVE = "remove"
    """Drop them and record them in ``Model.removed_constraints`` (default)."""
    ERROR = "error"
    """Raise :class:`mbsim.model.ModelError` naming the joint."""


_AXES = "fgh"


@dataclass(frozen=True)
class ConstraintRow:
    """One joint equation: ``row`` in the model's full list of joint equations, the joint's
    ``name``, the equation's ``index`` within that joint (0-based, the order of
    :mod:`mbsim.joints.types`) and its ``meaning`` (the equation, in the notation of
    ``docs/mbsim-model.md``: ``d = P_j − P_i`` global, ``f, g, h`` the joint frame axes on body i
    or j)."""

    row: int
    joint: str
    index: int
    meaning: str
    driven: bool = False
    """A driver's equation ``… = f(t)``."""

    def __str__(self) -> str:
        return f"{self.joint}[{self.index}] ({self.meaning})"


def meaning(code: int, x: int, y: int) -> str:
    """The equation of one row of a joint program (codes of :mod:`mbsim.joints.primitives`)."""
    if code == prim.ROW_SPHERICAL:
        return f"d_{'xyz'[x]} = 0"
    if code == prim.ROW_DOT1:
        return f"{_AXES[x]}_i·{_AXES[y]}_j = 0"
    if code == prim.ROW_DOT2:
        return f"{_AXES[x]}_i·d = 0"
    if code == prim.ROW_DISTANCE:
        return "|d| = L"
    if code == prim.ROW_DRIVE_TRANSLATION:
        return "h_i·d = f(t)"
    return "θ = f(t)"


def constraint_rows(joint_sets) -> tuple[ConstraintRow, ...]:
    """Every joint equation of the sets, in the row order of
    :meth:`mbsim.joints.types.JointTable.pack`."""
    rows: list[ConstraintRow] = []
    for s in joint_sets:
        for k, name in enumerate(s.names):
            for e in range(s.n_eq):
                code, x, y = (int(v) for v in s.program[k, e])
                rows.append(ConstraintRow(len(rows), name, e, meaning(code, x, y),
                                          code in (prim.ROW_DRIVE_TRANSLATION, prim.ROW_DRIVE_ROTATION)))
    return tuple(rows)


def dependent(jac: np.ndarray, order: np.ndarray | None = None, tol: float = TOLERANCE) -> np.ndarray:
    """Rows of ``jac`` (m, c) that depend on the rows before them in ``order`` (default: row order).

    Gram–Schmidt with one reorthogonalisation on the unit-scaled rows (module docstring); a row of
    zeros is dependent. Returns the dependent row indices, ascending.
    """
    m = jac.shape[0]
    order = np.arange(m) if order is None else np.asarray(order)
    norms = np.linalg.norm(jac, axis=1)
    unit = jac / np.where(norms > 0, norms, 1.0)[:, None]
    basis = np.zeros((0, jac.shape[1]))
    out = []
    for k in order:
        r = unit[k] - basis.T @ (basis @ unit[k])
        r = r - basis.T @ (basis @ r)
        size = np.linalg.norm(r)
        if norms[k] > 0 and size > tol:
            basis = np.vstack([basis, r / size])
        else:
            out.append(int(k))
    return np.array(sorted(out), dtype=np.int64)


def redundant_rows(model) -> tuple[ConstraintRow, ...]:
    """Joint equations of a :class:`mbsim.model.Model` (all of its joints) that depend on
    equations defined before them, at the model's initial configuration (module docstring).

    Driver equations come last in the order, so that a driver that depends on the other joints
    (it drives a coordinate they already fix) is the one found: it is reported, but removing it
    would silently ignore the driver, so the model's equations keep it (see
    :meth:`mbsim.model.ModelBuilder.build`).
    """
    rows = model.constraint_rows
    if not rows:
        return ()
    kin = kinematics(model.q0, np.zeros_like(model.u0))
    jac = JointTable.pack(model.joint_sets).terms(kin, 0.0, 6 * model.n_bodies)[1][0]
    defined = {j.name: k for k, j in enumerate(model.joints)}
    order = sorted(range(len(rows)), key=lambda k: (rows[k].driven, defined[rows[k].joint], rows[k].index))
    return tuple(rows[k] for k in dependent(jac, np.array(order)))


def drivers_last(rows) -> np.ndarray:
    """Indices of ``rows`` with the driver equations moved to the end (stable)."""
    return np.array(sorted(range(len(rows)), key=lambda k: rows[k].driven), dtype=np.int64)


def listing(rows) -> str:
    """``joint 'D' equations 2 (d_z = 0), 3 (f_i·h_j = 0); joint 'E' ...`` for ``rows``."""
    by_joint: dict[str, list[str]] = {}
    for r in rows:
        by_joint.setdefault(r.joint, []).append(f"{r.index} ({r.meaning})")
    return "; ".join(f"joint {name!r} equations {', '.join(eqs)}" for name, eqs in by_joint.items())


def summary(removed, n_rows: int) -> str:
    """One line naming the removed equations joint by joint ('' if none)."""
    if not removed:
        return ""
    return (f"removed {len(removed)} redundant joint equations of {n_rows} (rank "
            f"{n_rows - len(removed)}): {listing(removed)}")
