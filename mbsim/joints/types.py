"""Ideal joint types and the vectorised set of joints of one type.

Geometry is given globally in the initial configuration (``point``, ``axis``, ...) and stored in
body coordinates: attachment points ``s'`` (from the CoM) and frames ``[f, g, h]'`` (columns,
``h`` = joint axis). With global ``s = A s'`` and ``d = r_j + s_j − r_i − s_i``:

============== ===== ==================================================================
type           eqs   constraints
============== ===== ==================================================================
spherical      3     ``d = 0``
revolute       5     ``d = 0``, ``f_i·h_j = 0``, ``g_i·h_j = 0``
cylindrical    4     ``f_i·h_j = g_i·h_j = 0``, ``f_i·d = g_i·d = 0``
translational  5     cylindrical + ``f_i·g_j = 0``
universal      4     ``d = 0``, ``h_i·h_j = 0`` (``axis`` on body i ⟂ ``axis_j`` on body j)
fixed          6     ``d = 0``, ``f_i·h_j = g_i·h_j = f_i·g_j = 0``
distance       1     ``½(d·d − L²) = 0`` (``point`` on i, ``point_j`` on j)
driver         1     translation: ``h_i·d − f(t) = 0``; rotation: ``θ(f_j about h_i) − f(t) = 0``
============== ===== ==================================================================

A joint set returns ``phi`` (n, m), the Jacobian ``jac`` (n, m, 12) with respect to
``(δr_i, δπ'_i, δr_j, δπ'_j)`` (global virtual translations, body-frame virtual rotations),
``gamma`` (n, m) with ``Φ_q u̇ = γ``, and ``nu`` (n, m) with ``Φ_q u = ν`` (``ν = ḟ`` for drivers,
else 0).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from mbsim import rotations
from mbsim.joints import primitives as prim
from mbsim.motion import Motion, motion_values
from mbsim.state import Kinematics


class JointType(enum.Enum):
    SPHERICAL = "spherical"
    REVOLUTE = "revolute"
    CYLINDRICAL = "cylindrical"
    TRANSLATIONAL = "translational"
    UNIVERSAL = "universal"
    FIXED = "fixed"
    DISTANCE = "distance"
    DRIVER = "driver"


class DriverCoordinate(enum.Enum):
    TRANSLATION = "translation"
    ROTATION = "rotation"


@dataclass(frozen=True)
class JointSpec:
    """One ideal joint as given by the user (global geometry, initial configuration).

    ``point`` (m); ``axis`` (unit after normalisation; revolute, cylindrical, translational,
    universal (on body i), fixed (optional), driver); ``x_axis`` (optional reference direction ⟂
    axis: fixes f); ``axis_j`` (universal: cross axis on body j); ``point_j`` and ``length``
    (distance; length defaults to the initial distance); ``coordinate`` and ``motion`` (driver).
    """

    name: str
    kind: JointType
    bodies: tuple[str, str]
    point: tuple[float, float, float] | None = None
    axis: tuple[float, float, float] | None = None
    x_axis: tuple[float, float, float] | None = None
    axis_j: tuple[float, float, float] | None = None
    point_j: tuple[float, float, float] | None = None
    length: float | None = None
    coordinate: DriverCoordinate | None = None
    motion: Motion | None = None


@dataclass(frozen=True)
class JointTerms:
    phi: np.ndarray
    jac: np.ndarray
    gamma: np.ndarray
    nu: np.ndarray


def _unit(v, what, name):
    v = np.asarray(v, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"joint {name!r}: {what} must be 3 finite numbers, got {v.tolist()}")
    n = np.linalg.norm(v)
    if not n > 1e-12:
        raise ValueError(f"joint {name!r}: {what} has zero length")
    return v / n


_SPHERICAL_ROWS = ((prim.ROW_SPHERICAL, 0, 0), (prim.ROW_SPHERICAL, 1, 0), (prim.ROW_SPHERICAL, 2, 0))
_PARALLEL_ROWS = ((prim.ROW_DOT1, 0, 2), (prim.ROW_DOT1, 1, 2))          # f_i·h_j = g_i·h_j = 0
_IN_LINE_ROWS = ((prim.ROW_DOT2, 0, 0), (prim.ROW_DOT2, 1, 0))           # f_i·d = g_i·d = 0
_NO_TWIST_ROW = ((prim.ROW_DOT1, 0, 1),)                                 # f_i·g_j = 0


class _Kind:
    """Base of a joint type: required keys, its equations as a row program (module table;
    codes :data:`mbsim.joints.primitives.ROW_SPHERICAL` …) and its geometry."""

    rows: tuple[tuple[int, int, int], ...]
    required: tuple[str, ...] = ("point",)
    optional: tuple[str, ...] = ()

    @property
    def n_eq(self) -> int:
        return len(self.rows)

    def program(self, spec: JointSpec) -> tuple[tuple[int, int, int], ...]:
        """Row codes and frame-axis indices of one joint (``rows`` unless the spec changes them)."""
        return self.rows

    def frames(self, spec: JointSpec) -> tuple[np.ndarray, np.ndarray]:
        """Global frames ``[f, g, h]`` (columns) attached to body i and body j at t = 0."""
        axis = _unit(spec.axis, "axis", spec.name)
        x = None if spec.x_axis is None else _unit(spec.x_axis, "x_axis", spec.name)
        if x is not None and abs(x @ axis) > 1.0 - 1e-9:
            raise ValueError(f"joint {spec.name!r}: x_axis is parallel to axis")
        frame = rotations.perpendicular_frame(axis, x)
        return frame, frame


class _Spherical(_Kind):
    rows = _SPHERICAL_ROWS

    def frames(self, spec):
        return np.eye(3), np.eye(3)


class _Revolute(_Kind):
    rows = _SPHERICAL_ROWS + _PARALLEL_ROWS
    required = ("point", "axis")
    optional = ("x_axis",)


class _Cylindrical(_Kind):
    rows = _PARALLEL_ROWS + _IN_LINE_ROWS
    required = ("point", "axis")
    optional = ("x_axis",)


class _Translational(_Cylindrical):
    rows = _PARALLEL_ROWS + _IN_LINE_ROWS + _NO_TWIST_ROW


class _Universal(_Kind):
    rows = _SPHERICAL_ROWS + ((prim.ROW_DOT1, 2, 2),)                      # h_i·h_j = 0
    required = ("point", "axis", "axis_j")

    def frames(self, spec):
        a = _unit(spec.axis, "axis", spec.name)
        b = _unit(spec.axis_j, "axis_j", spec.name)
        if abs(a @ b) > 1e-6:
            raise ValueError(f"joint {spec.name!r}: axis and axis_j must be perpendicular "
                             f"(cosine {a @ b:.3g})")
        return rotations.perpendicular_frame(a), rotations.perpendicular_frame(b)


class _Fixed(_Kind):
    rows = _SPHERICAL_ROWS + _PARALLEL_ROWS + _NO_TWIST_ROW
    optional = ("axis", "x_axis")

    def frames(self, spec):
        if spec.axis is None:
            return np.eye(3), np.eye(3)
        return super().frames(spec)


class _Distance(_Kind):
    rows = ((prim.ROW_DISTANCE, 0, 0),)
    required = ("point", "point_j")
    optional = ("length",)

    def frames(self, spec):
        return np.eye(3), np.eye(3)


class _Driver(_Kind):
    rows = ((prim.ROW_DRIVE_TRANSLATION, 2, 0),)                           # h_i·d − f(t)
    required = ("point", "axis", "coordinate", "motion")
    optional = ("x_axis",)

    def program(self, spec):
        if spec.coordinate is DriverCoordinate.ROTATION:
            return ((prim.ROW_DRIVE_ROTATION, 0, 0),)                     # θ(f_j about h_i) − f(t)
        return self.rows


JOINT_KINDS: dict[JointType, _Kind] = {
    JointType.SPHERICAL: _Spherical(), JointType.REVOLUTE: _Revolute(),
    JointType.CYLINDRICAL: _Cylindrical(), JointType.TRANSLATIONAL: _Translational(),
    JointType.UNIVERSAL: _Universal(), JointType.FIXED: _Fixed(), JointType.DISTANCE: _Distance(),
    JointType.DRIVER: _Driver(),
}

MAX_ROWS = max(k.n_eq for k in JOINT_KINDS.values())


@dataclass(frozen=True, eq=False)
class JointSet:
    """All joints of one type, geometry in body coordinates; ``body_*`` index the moving bodies
    (``-1`` = ground). ``program`` (n, MAX_ROWS, 3): each joint's rows (``-1`` padding);
    ``length`` (n,): distance-joint lengths (0 for other types); ``motions``: driver motions."""

    kind: JointType
    names: tuple[str, ...]
    body_i: np.ndarray
    body_j: np.ndarray
    sp_i: np.ndarray
    sp_j: np.ndarray
    frame_i: np.ndarray
    frame_j: np.ndarray
    program: np.ndarray
    length: np.ndarray
    motions: tuple = ()

    @property
    def n_eq(self) -> int:
        return JOINT_KINDS[self.kind].n_eq

    def drive(self, t) -> np.ndarray:
        """``(Bd, n, 3)`` driver value, rate and acceleration at ``t`` (scalar or (B,))."""
        if not self.motions:
            return np.zeros((1, len(self.names), 3))
        out = np.stack([motion_values(self.motions, t, which) for which in ("value", "rate", "accel")],
                       axis=-1)
        return np.ascontiguousarray(out.reshape(-1, len(self.names), 3))

    def evaluate(self, kin: Kinematics, t) -> JointTerms:
        """Φ (..., n, m), Jacobian (..., n, m, 12) w.r.t. ``(δr_i, δπ'_i, δr_j, δπ'_j)``, γ and ν
        of every joint of the set (leading axes: a batch of states)."""
        batch = kin.batch
        nj, m = len(self.names), self.n_eq
        r, a, v, w = kin.stacked[:4]
        nb = r.shape[0]
        phi, gamma, nu = (np.empty((nb, nj * m)) for _ in range(3))
        jac = np.zeros((nb, nj * m, 12))
        zero, six = np.zeros(nj, dtype=np.int64), np.full(nj, 6, dtype=np.int64)
        prim.joint_terms(r, a, v, w, self.body_i, self.body_j, self.sp_i, self.sp_j, self.frame_i,
                         self.frame_j, self.program, self.length, self.drive(t),
                         np.arange(nj, dtype=np.int64) * m, zero, six, phi, jac, gamma, nu)
        shape = batch + (nj, m)
        return JointTerms(phi.reshape(shape), jac.reshape(shape + (12,)), gamma.reshape(shape),
                          nu.reshape(shape))


@dataclass(frozen=True, eq=False)
class JointTable:
    """The joints of all sets packed for one compiled evaluation into the global Φ_q.

    Joint k occupies rows ``row0[k] …`` in the order of the sets; its body-i / body-j blocks of
    six columns start at ``col_i[k]``, ``col_j[k]`` (``-1`` for the ground: not stored).
    """

    sets: tuple[JointSet, ...]
    n_rows: int
    body_i: np.ndarray
    body_j: np.ndarray
    sp_i: np.ndarray
    sp_j: np.ndarray
    frame_i: np.ndarray
    frame_j: np.ndarray
    program: np.ndarray
    length: np.ndarray
    row0: np.ndarray
    col_i: np.ndarray
    col_j: np.ndarray
    drivers: tuple[tuple[JointSet, np.ndarray], ...]

    @classmethod
    def pack(cls, sets) -> "JointTable":
        sets = tuple(sets)
        cat = lambda key, empty: (np.ascontiguousarray(np.concatenate([getattr(s, key) for s in sets]))  # noqa: E731
                                  if sets else empty)
        rows = [np.arange(len(s.names)) * s.n_eq for s in sets]
        offsets = np.cumsum([0] + [len(s.names) * s.n_eq for s in sets])
        row0 = (np.concatenate([r + o for r, o in zip(rows, offsets)]) if sets else np.zeros(0)).astype(np.int64)
        body_i = cat("body_i", np.zeros(0, dtype=np.int64)).astype(np.int64)
        body_j = cat("body_j", np.zeros(0, dtype=np.int64)).astype(np.int64)
        first = np.cumsum([0] + [len(s.names) for s in sets])
        drivers = tuple((s, np.arange(first[q], first[q + 1])) for q, s in enumerate(sets) if s.motions)
        return cls(sets, int(offsets[-1]), body_i, body_j, cat("sp_i", np.zeros((0, 3))),
                   cat("sp_j", np.zeros((0, 3))), cat("frame_i", np.zeros((0, 3, 3))),
                   cat("frame_j", np.zeros((0, 3, 3))), cat("program", np.zeros((0, MAX_ROWS, 3), dtype=np.int64)),
                   cat("length", np.zeros(0)), row0, np.where(body_i < 0, -1, 6 * body_i),
                   np.where(body_j < 0, -1, 6 * body_j), drivers)

    def select(self, rows) -> "JointTable":
        """The table restricted to the equations ``rows`` (indices into this table's rows): each
        joint keeps its selected equations in their order, renumbered consecutively (a joint
        left with none is skipped by the kernel)."""
        keep = np.zeros(self.n_rows, dtype=bool)
        keep[np.asarray(rows, dtype=np.int64)] = True
        e = np.arange(self.program.shape[1])
        valid = self.program[:, :, 0] >= 0
        kept = valid & keep[np.where(valid, self.row0[:, None] + e, 0)]
        order = np.argsort(~kept, axis=1, kind="stable")
        program = np.take_along_axis(self.program, order[:, :, None], axis=1)
        count = kept.sum(axis=1)
        program[e[None, :] >= count[:, None]] = -1
        return replace(self, n_rows=int(count.sum()), program=np.ascontiguousarray(program),
                       row0=(np.cumsum(count) - count).astype(np.int64))

    def drive(self, t) -> np.ndarray:
        """``(Bd, nj, 3)`` driver value, rate and acceleration of every joint (0 for non-drivers;
        one shared array of zeros without drivers: the kernels only read it)."""
        if not self.drivers:
            return self._no_drive
        parts = [(s.drive(t), idx) for s, idx in self.drivers]
        out = np.zeros((max(p.shape[0] for p, _ in parts), self.body_i.size, 3))
        for p, idx in parts:
            out[:, idx] = p
        return out

    def terms(self, kin: Kinematics, t, n_cols: int):
        """Φ (B, rows), Φ_q (B, rows, n_cols), γ, ν at the flattened batch of ``kin``."""
        return self._terms(kin, t, n_cols, self.col_i, self.col_j)

    def block_terms(self, kin: Kinematics, t):
        """:meth:`terms` with Φ_q as its nonzero blocks (B, rows, 12): columns 0–5 on body i,
        6–11 on body j (zero for the ground), whose places in the 6n columns are ``col_i``,
        ``col_j`` of the row's joint."""
        return self._terms(kin, t, 12, self._block_i, self._block_j)

    def fused_arguments(self) -> tuple[np.ndarray, ...]:
        """The fixed arrays the kernel of :meth:`block_terms` takes, in its order, for joints
        without drivers (:mod:`mbsim.kernels.fused`)."""
        return (self.body_i, self.body_j, self.sp_i, self.sp_j, self.frame_i, self.frame_j,
                self.program, self.length, self._no_drive, self.row0, self._block_i, self._block_j)

    @cached_property
    def _no_drive(self) -> np.ndarray:
        return np.zeros((1, self.body_i.size, 3))

    @cached_property
    def _block_i(self) -> np.ndarray:
        return np.where(self.col_i < 0, -1, 0).astype(np.int64)

    @cached_property
    def _block_j(self) -> np.ndarray:
        return np.where(self.col_j < 0, -1, 6).astype(np.int64)

    def _terms(self, kin, t, n_cols, col_i, col_j):
        r, a, v, w = kin.stacked[:4]
        nb = r.shape[0]
        rows = self.n_rows
        phi, gamma, nu = np.empty((nb, rows)), np.empty((nb, rows)), np.empty((nb, rows))
        jac = np.zeros((nb, rows, n_cols))
        prim.joint_terms(r, a, v, w, self.body_i, self.body_j, self.sp_i, self.sp_j, self.frame_i,
                         self.frame_j, self.program, self.length, self.drive(t), self.row0,
                         col_i, col_j, phi, jac, gamma, nu)
        return phi, jac, gamma, nu


def build_joint_sets(specs, body_index: dict[str, int], r0: np.ndarray, a0: np.ndarray) -> tuple[JointSet, ...]:
    """Group joint specs by type into vectorised :class:`JointSet` objects.

    ``r0`` (n+1, 3) and ``a0`` (n+1, 3, 3) are the initial CoMs and rotations (last row ground);
    ``body_index`` maps body names to rows (``ground`` → -1). Raises ValueError naming the joint.
    """
    groups: dict[JointType, list] = {}
    for spec in specs:
        kind = JOINT_KINDS[spec.kind]
        for key in kind.required:
            if getattr(spec, key) is None:
                raise ValueError(f"joint {spec.name!r} ({spec.kind.value}) needs key {key!r}")
        i, j = (body_index[b] for b in spec.bodies)
        if i == j:
            raise ValueError(f"joint {spec.name!r} connects body {spec.bodies[0]!r} to itself")
        p_i = np.asarray(spec.point, dtype=float)
        p_j = p_i if spec.point_j is None else np.asarray(spec.point_j, dtype=float)
        fr_i, fr_j = kind.frames(spec)
        sp_i = a0[i].T @ (p_i - r0[i])
        sp_j = a0[j].T @ (p_j - r0[j])
        extra = {"program": kind.program(spec)}
        if spec.kind is JointType.DISTANCE:
            length = float(np.linalg.norm(p_j - p_i)) if spec.length is None else float(spec.length)
            if not length > 0:
                raise ValueError(f"joint {spec.name!r}: distance length must be positive, got {length}")
            extra["length"] = length
        if spec.kind is JointType.DRIVER:
            extra["motion"] = spec.motion
        groups.setdefault(spec.kind, []).append(
            (spec.name, i, j, sp_i, sp_j, a0[i].T @ fr_i, a0[j].T @ fr_j, extra))
    sets = []
    for kind, items in groups.items():
        names, bi, bj, spi, spj, fi, fj, extras = zip(*items)
        program = np.full((len(names), MAX_ROWS, 3), -1, dtype=np.int64)
        for k, e in enumerate(extras):
            program[k, :len(e["program"])] = e["program"]
        motions = tuple(e["motion"] for e in extras) if kind is JointType.DRIVER else ()
        sets.append(JointSet(kind, tuple(names), np.array(bi, dtype=np.int64), np.array(bj, dtype=np.int64),
                             np.array(spi), np.array(spj), np.array(fi), np.array(fj), program,
                             np.array([e.get("length", 0.0) for e in extras]), motions))
    return tuple(sets)
