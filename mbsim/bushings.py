"""Bushing joints: vectorised force kernels for n bushings of one type (docs/conventions.md §5).

A bushing joins a point and frame of body i to a point and frame of body j; both coincide
in the configuration the set is built in (undeformed). Global vectors throughout:
``A`` body→global rotations, ``r`` centres of mass, ``v`` their velocities, ``ω`` global
angular velocities. With ``P_i = r_i + A_i s'_i``, ``P_j = r_j + A_j s'_j``:

    d = P_j − P_i                                     (m)
    ρ = v_j + ω_j × (P_i − r_j) − v_i − ω_i × (P_i − r_i)

``ρ`` is the velocity of the material point of j at ``P_i`` relative to that of i; every
translational rate below is a projection of it (``ḋ − ω_j × d = ρ``, so the rotation of the
axes, ``ṡ = ω × s``, is included exactly).

Types and deformations (unit vectors ``x/|x|`` are taken as 0 at ``x = 0``):

* **spherical** — ``δ = |d|``, ``δ̇ = (d/δ)·ρ``.
* **cylindrical** — axis ``s_j`` of body j: ``δ_t = d·s_j``, ``d_n = d − δ_t s_j``,
  ``δ_n = |d_n|``, ``δ̇_n = (d_n/δ_n)·ρ``; misalignment of the axes
  ``θ = atan2(|s_i × s_j|, s_i·s_j)``, ``u_M = (s_i × s_j)/|s_i × s_j|``,
  ``θ̇ = u_M·(ω_j − ω_i)``. Sliding along and rotation about the axis are free.
* **revolute** — cylindrical plus the axial deformation ``δ_t``, ``δ̇_t = s_j·ρ``.
* **general** — bushing frames ``C = A Φ'`` (columns x, y, z): translations
  ``u = C_jᵀ d``, ``u̇ = C_jᵀ ρ``; rotations: the rotation vector ``φ`` of
  ``R = C_iᵀ C_j = exp([φ]×)`` (components along the bushing axes, equal in both frames;
  for small angles ``rx, ry, rz`` are the rotations of frame j relative to frame i about
  x, y, z), ``φ̇ = J_r⁻¹(φ) C_jᵀ (ω_j − ω_i)`` with the right Jacobian inverse
  ``J_r⁻¹ = I + ½[φ]× + β [φ]×²``, ``β = 1/θ² − (1 + cos θ)/(2 θ sin θ)``, ``θ = |φ| < π``.

Loads. Each component q with law F_q and damping factor b_q (s) carries the generalised
force ``Q_q = F_q(q) + b_q K_q(q) q̇`` (``K = dF/dq``).

Damping is stiffness-proportional in the matrix sense: damping matrix = b × the elastic
tangent stiffness. Along a magnitude (δ, δ_n, θ) that is ``b K(δ) δ̇`` (docs/conventions.md §5.5); across
it — sliding of the radial deformation at constant δ_n (the rate ``ρ_slide``, ⟂ s_j and
⟂ d_n), swinging of the spherical deformation at constant δ, or of the misalignment axis u_M
at constant θ (the rate ``ω_swing`` of ``ω_j − ω_i`` ⟂ u_M and ⟂ the mean axis) — the tangent
stiffness is the secant ``S = F(δ)/δ``, so the damping there is ``b S ρ_slide`` (force, the
pair acting at P_j with ρ_slide measured there, so that rotation of body j about its
attachment point stays free) and ``b S_θ ω_swing`` (couple). Without it the magnitude-only law leaves every direction
perpendicular to the current deformation undamped (and undefined at zero deformation); with
it the damping is continuous through zero, where it is ``b K(0)`` times the relative velocity. The elastic part derives from the
potential ``V = Σ_q V_q(q)``: the translational force ``g`` (on i, along ``d_n/δ_n``,
``s_j`` or the frame-j axes; for the elastic part in secant form ``F(δ)/δ · d``) acts on i
at ``P_i`` and ``−g`` on j at the same place, and the rotational components act as a pure
couple ``±c``:

    f_i = g,   n_i = (P_i − r_i) × g + c,   f_j = −g,   n_j = −(P_i − r_j) × g − c,

    cylindrical/revolute:  c = (F_θ + b K_θ θ̇) u_M         (restoring moment on j is −c)
    general:               c = C_j J_r⁻ᵀ(φ) (F_φ + b K_φ φ̇)  (componentwise in the bushing axes)

So ``f_i + f_j = 0`` and the moments about any point cancel (no spurious couple ``d × g``),
the elastic loads are minus the gradient of V with respect to the body poses (the variation
of ``s_j`` in ``d_n`` and ``δ_t``, and of ``C_j`` in ``u``, is what places the pair at
``P_i``), and the damping power is ``−Σ b K q̇² − b S |ρ_slide|² − b S_θ |ω_swing|² ≤ 0``.
At zero deformation the loads are finite and continuous.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from bushride.table import StiffnessLaw, StiffnessTable, TableError
from mbsim.kernels.compiled import entry, inner
from mbsim.kernels.vec3 import (add, cross, dot, mat, matmul, matvec, matvec_t, neg, norm,
                                positive, row, scale, sub, transpose)
from mbsim.laws import LawSet, law_at
from mbsim.rotations import log_map


class BushingType(enum.Enum):
    """Kinds of bushing joint (model-file names)."""

    SPHERICAL = "spherical"
    CYLINDRICAL = "cylindrical"
    REVOLUTE = "revolute"
    GENERAL = "general"

    @classmethod
    def from_name(cls, name: str) -> "BushingType":
        """The type called ``name``; ValueError listing the valid names otherwise."""
        try:
            return cls(name)
        except ValueError:
            raise ValueError(f"unknown bushing type {name!r}; valid: "
                             f"{', '.join(t.value for t in cls)}") from None


_S, _C, _R, _G = (BushingType.SPHERICAL, BushingType.CYLINDRICAL, BushingType.REVOLUTE,
                  BushingType.GENERAL)

COMPONENTS: dict[BushingType, tuple[str, ...]] = {
    _S: ("radial",),
    _C: ("radial", "angular"),
    _R: ("radial", "axial", "angular"),
    _G: ("x", "y", "z", "rx", "ry", "rz"),
}
"""Elastic components of each type, in the order the kernels use."""

DEFAULT_TABLE_CASE: dict[tuple[BushingType, str], str] = {
    (_S, "radial"): "spherical",
    (_C, "radial"): "radial", (_R, "radial"): "radial",
    (_R, "axial"): "axial",
    (_C, "angular"): "conical", (_R, "angular"): "conical",
    (_G, "x"): "radial", (_G, "y"): "radial", (_G, "z"): "axial",
    (_G, "rx"): "conical", (_G, "ry"): "conical", (_G, "rz"): "torsional",
}
"""Stiffness-table load case feeding each component (docs/stiffness-table.md, docs/conventions.md §5.2)."""
DIRECTIONAL_CASE: dict[tuple[BushingType, str], str] = {(_G, "y"): "radial_y", (_G, "ry"): "conical_y"}
"""The load case that feeds a general bushing's y and ry components in preference, when a table by
case has it (a part that is not axisymmetric, e.g. read from a ``.bus`` file's Y and RY)."""


def table_case(kind: BushingType, component: str, cases) -> str:
    """The load case of a table by case (its case names ``cases``) that feeds ``component`` of
    a ``kind`` bushing: :data:`DIRECTIONAL_CASE` if the table has it, else
    :data:`DEFAULT_TABLE_CASE`."""
    directional = DIRECTIONAL_CASE.get((kind, component))
    return directional if directional in cases else DEFAULT_TABLE_CASE[(kind, component)]


def table_key(kind: BushingType, component: str, table: StiffnessTable) -> str:
    """The law of ``table`` that feeds ``component`` of a ``kind`` bushing by default: the
    component's own law of a six-component table (general bushings only), else its load case
    (:data:`DIRECTIONAL_CASE` if the table has it, else :data:`DEFAULT_TABLE_CASE`).

    Raises
    ------
    TableError
        a six-component table for another type than general (naming the file).
    """
    if not table.six_component:
        return table_case(kind, component, table.laws)
    if kind is not BushingType.GENERAL:
        where = f"{table.source}: " if table.source else ""
        raise TableError(f"{where}a six-component table (x, y, z, rx, ry, rz) feeds only a "
                         f"general bushing, not the {component!r} component of a {kind.value} "
                         f"bushing")
    return component


OUTPUT_NAMES: dict[str, str] = {
    "radial": "radial", "axial": "axial", "angular": "angle",
    "x": "x", "y": "y", "z": "z", "rx": "rx", "ry": "ry", "rz": "rz",
}
"""Deformation output name of each component, written as ``<bushing>.<name>``."""

ROTATIONAL = frozenset({"angular", "rx", "ry", "rz"})
"""Components whose deformation is an angle (rad; law in N·m/rad)."""


@dataclass(frozen=True, eq=False)
class BushingSet:
    """n bushings of one type, packed; geometry in body coordinates.

    Attributes
    ----------
    kind : the bushing type.
    names : n bushing names.
    point_i, point_j : ``(n, 3)`` attachment points from the CoM of body i / j, body axes (m).
    frame_i, frame_j : ``(n, 3, 3)`` bushing frames in body axes, columns x, y, z (z = axis).
    laws : per component of ``COMPONENTS[kind]``, the n laws (unscaled).
    damping : per component, ``(n,)`` nominal stiffness-proportional damping factors b (s).
    scale : per component, ``(n,)`` nominal law scales s (the law acts as ``s F``).
    packed : all components' laws in one LawSet, component-major (entry ``e = k·n + m`` is
        component k of bushing m); derived.
    packed_damping, packed_scale : b and s in the same order; derived.
    kernel_arguments : the type code and the geometry in the order :func:`_loads` takes them;
        derived.
    """

    kind: BushingType
    names: tuple[str, ...]
    point_i: np.ndarray
    point_j: np.ndarray
    frame_i: np.ndarray
    frame_j: np.ndarray
    laws: dict[str, LawSet]
    damping: dict[str, np.ndarray]
    scale: dict[str, np.ndarray]
    packed: LawSet = field(init=False, repr=False)
    packed_damping: np.ndarray = field(init=False, repr=False)
    packed_scale: np.ndarray = field(init=False, repr=False)
    kernel_arguments: tuple = field(init=False, repr=False)

    def __post_init__(self):
        n = len(self.names)
        components = COMPONENTS[self.kind]
        for key, mapping in (("laws", self.laws), ("damping", self.damping), ("scale", self.scale)):
            if set(mapping) != set(components):
                raise ValueError(f"{self.kind.value} bushings need {key} for components "
                                 f"{components}, got {tuple(mapping)}")
        for c in components:
            if (len(self.laws[c]) != n or np.shape(self.damping[c]) != (n,)
                    or np.shape(self.scale[c]) != (n,)):
                raise ValueError(f"component {c!r}: need {n} laws, damping factors and scales "
                                 f"(one per bushing {self.names})")
        for name, shape in (("point_i", (n, 3)), ("point_j", (n, 3)),
                            ("frame_i", (n, 3, 3)), ("frame_j", (n, 3, 3))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"{name} must have shape {shape}, "
                                 f"got {np.shape(getattr(self, name))}")
        for key, mapping in (("packed_damping", self.damping), ("packed_scale", self.scale)):
            packed = np.concatenate([np.asarray(mapping[c], dtype=float) for c in components])
            packed.setflags(write=False)
            object.__setattr__(self, key, packed)
        object.__setattr__(self, "packed", LawSet.concatenate([self.laws[c] for c in components]))
        object.__setattr__(self, "kernel_arguments", (
            _KIND_CODES[self.kind], self.point_i, self.point_j, self.frame_i, self.frame_j))

    def __len__(self) -> int:
        return len(self.names)

    @property
    def entries(self) -> int:
        """Number of (component, bushing) entries ``N = components × n``."""
        return self.packed_scale.size


@dataclass(frozen=True, eq=False)
class Factors:
    """What the kernel :func:`_loads` evaluates for each law entry ``e = c n + m`` in V variants
    of the same states (variant 0 alone: the loads; one variant per parameter: their
    derivatives). With ``(F, K, V)`` of law row ``law[v, e]`` of the packed laws whose piece
    coefficients are ``blocks`` (the laws' own, or with law directions added,
    :meth:`mbsim.forces.BushingForces.prepare`), the component carries

        elastic ``elastic[v, e] · s F``,   damping ``b · s K q̇`` (and ``b · s S`` across),
        energy ``s V``,    with ``s = scale[v, e]``, ``b = damping[v, e]``.
    """

    scale: np.ndarray
    elastic: np.ndarray
    damping: np.ndarray
    law: np.ndarray
    blocks: np.ndarray


def nominal_factors(bset: BushingSet) -> Factors:
    """The factors of the set's nominal scales and damping, its own laws."""
    n_e = bset.entries
    return Factors(bset.packed_scale[None], np.ones((1, n_e)), bset.packed_damping[None],
                   np.arange(n_e, dtype=np.int64)[None], bset.packed.blocks)


@dataclass(frozen=True, eq=False)
class BushingLoads:
    """Loads of n bushings on their two bodies, all global.

    Attributes
    ----------
    force_i, torque_i : ``(n, 3)`` resultant force (N) and moment about the CoM (N·m) on body i.
    force_j, torque_j : the same on body j.
    deformations : output name (``OUTPUT_NAMES``) → ``(n,)`` deformation (m or rad).
    rates : output name → ``(n,)`` deformation rate (m/s or rad/s).
    energy : ``(n,)`` elastic energy (J).
    power_damping : ``(n,)`` power of the damping loads on the bodies (W, ≤ 0; module docstring).
    """

    force_i: np.ndarray
    torque_i: np.ndarray
    force_j: np.ndarray
    torque_j: np.ndarray
    deformations: dict[str, np.ndarray]
    rates: dict[str, np.ndarray]
    energy: np.ndarray
    power_damping: np.ndarray


def bushing_set_from_global(kind: BushingType, names: Sequence[str], points, axes, x_axes,
                            A_i, r_i, A_j, r_j,
                            laws: dict[str, Sequence[StiffnessLaw]],
                            damping: dict[str, Sequence[float]],
                            scale: dict[str, Sequence[float]] | None = None) -> BushingSet:
    """Build a set from global geometry in the (undeformed) initial configuration.

    Parameters
    ----------
    kind : bushing type.
    names : n bushing names (used in error messages and outputs).
    points : ``(n, 3)`` global bushing points (m).
    axes : ``(n, 3)`` global bushing axes (any length > 0); may be None for spherical bushings.
    x_axes : ``(n, 3)`` global bushing x axes (made orthogonal to the axis) or None: then any
        unit vector ⟂ axis. Required for general bushings, whose rx/ry laws depend on it.
    A_i, A_j : ``(n, 3, 3)`` body→global rotation of body i / j in that configuration.
    r_i, r_j : ``(n, 3)`` CoM of body i / j (m).
    laws : component → n elastic laws.
    damping : component → n damping factors b ≥ 0 (s).
    scale : component → n nominal law scales s > 0 (default 1): the law acts as ``s F``, its
        stiffness ``s K``; b unchanged. The law itself is stored unscaled and s is a parameter.

    Raises
    ------
    ValueError
        naming the bushing: zero-length axis, x axis parallel to the axis, missing x axis of a
        general bushing, bad damping or scale, wrong shapes or components.
    """
    names = tuple(names)
    n = len(names)
    if len(set(names)) != n:
        raise ValueError(f"duplicate bushing names in {names}")
    points = _array(points, (n, 3), "points")
    A_i, A_j = _rotations(A_i, n, "A_i"), _rotations(A_j, n, "A_j")
    r_i, r_j = _array(r_i, (n, 3), "r_i"), _array(r_j, (n, 3), "r_j")
    components = COMPONENTS[kind]
    for key, mapping in (("laws", laws), ("damping", damping)):
        if set(mapping) != set(components):
            raise ValueError(f"{kind.value} bushings {names}: {key} must be given for exactly "
                             f"{components}, got {tuple(mapping)}")
    scale = {} if scale is None else scale
    if not set(scale) <= set(components):
        raise ValueError(f"{kind.value} bushings {names}: scale for unknown components "
                         f"{sorted(set(scale) - set(components))}; valid: {components}")
    frames = _global_frames(kind, names, axes, x_axes)
    packed_laws, packed_damping, packed_scale = {}, {}, {}
    for c in components:
        b = np.asarray(damping[c], dtype=float)
        if b.shape != (n,) or len(laws[c]) != n:
            raise ValueError(f"component {c!r}: need {n} laws and damping factors, one per bushing")
        bad = np.flatnonzero(~(np.isfinite(b) & (b >= 0)))
        if bad.size:
            raise ValueError(f"bushing {names[bad[0]]!r}: damping of {c!r} must be >= 0 s, "
                             f"got {b[bad[0]]!r}")
        s = np.ones(n) if scale.get(c) is None else np.array(scale[c], dtype=float)
        if s.shape != (n,):
            raise ValueError(f"component {c!r}: need {n} scales, one per bushing")
        bad = np.flatnonzero(~(np.isfinite(s) & (s > 0)))
        if bad.size:
            raise ValueError(f"bushing {names[bad[0]]!r}: scale of {c!r} must be positive and "
                             f"finite, got {s[bad[0]]!r}")
        packed_laws[c] = LawSet.from_laws(laws[c])
        b.setflags(write=False)
        s.setflags(write=False)
        packed_damping[c] = b
        packed_scale[c] = s
    A_iT, A_jT = np.swapaxes(A_i, 1, 2), np.swapaxes(A_j, 1, 2)
    return BushingSet(kind, names,
                      point_i=_matvec(A_iT, points - r_i), point_j=_matvec(A_jT, points - r_j),
                      frame_i=A_iT @ frames, frame_j=A_jT @ frames,
                      laws=packed_laws, damping=packed_damping, scale=packed_scale)


def evaluate(bset: BushingSet, A_i, r_i, v_i, w_i, A_j, r_j, v_j, w_j) -> BushingLoads:
    """Loads of the bushings of ``bset`` at the given body states (module docstring).

    Parameters
    ----------
    A_i, A_j : ``(..., n, 3, 3)`` body→global rotations of body i / j (identity for ground).
    r_i, r_j : ``(..., n, 3)`` CoM positions (m); v_i, v_j CoM velocities (m/s);
    w_i, w_j : ``(..., n, 3)`` global angular velocities (rad/s); zeros for ground.
    Leading axes are a batch of states; the results carry them too.
    """
    n = len(bset)
    shape = np.shape(r_i)[:-1]
    if shape[-1:] != (n,):
        raise ValueError(f"need states of {n} bushings (..., {n}, 3), got {np.shape(r_i)}")
    # one "body" row per bushing side: rows m (body i of bushing m) and n + m (its body j)
    r, v, w = (np.concatenate((x_i, x_j), axis=-2, dtype=float).reshape(-1, 2 * n, 3)
               for x_i, x_j in ((r_i, r_j), (v_i, v_j), (w_i, w_j)))
    a = np.concatenate((A_i, A_j), axis=-3, dtype=float).reshape(-1, 2 * n, 3, 3)
    loads = np.zeros((r.shape[0], 2 * n, 2, 3))
    slots = np.arange(2 * n, dtype=np.int64)
    q, q_rate, energy, power = add_loads(bset, bset.packed, nominal_factors(bset), slots[:n],
                                         slots[n:], r, a, v, w, loads)
    vec = shape + (3,)
    names = _OUTPUTS[bset.kind]
    return BushingLoads(force_i=loads[:, :n, 0].reshape(vec), torque_i=loads[:, :n, 1].reshape(vec),
                        force_j=loads[:, n:, 0].reshape(vec), torque_j=loads[:, n:, 1].reshape(vec),
                        deformations={k: q[c].reshape(shape) for c, k in enumerate(names)},
                        rates={k: q_rate[c].reshape(shape) for c, k in enumerate(names)},
                        energy=energy.reshape(shape), power_damping=power.reshape(shape))


def add_loads(bset: BushingSet, laws: LawSet, factors: Factors, body_i, body_j, r, A, v, w,
              loads):
    """Add the loads of the bushings of ``bset`` between bodies ``body_i`` and ``body_j`` (n,)
    (int64 rows of the kinematics, ``-1`` = last row), for the kinematics ``r, v, w``
    (B, rows, 3) and ``A`` (B, rows, 3, 3) of B states, to ``loads`` (B·V, rows, 2, 3) (global
    force and moment about the CoM per body; row ``b V + v`` is variant v of state b, see
    :class:`Factors`; compiled, :func:`_loads`). ``laws``: the set's packed laws followed by any
    direction laws (their pieces; the coefficients are ``factors.blocks``). Returns the
    deformations and rates (components, B·V·n), the elastic energy and the damping power
    (B·V·n), entry ``(b V + v) n + m``."""
    nl = len(bset.laws)
    out = np.empty((2 * nl + 2, loads.shape[0] * len(bset)))      # q, q̇, energy, power rows
    q, q_rate, energy, power = out[:nl], out[nl:2 * nl], out[2 * nl], out[2 * nl + 1]
    _loads(*bset.kernel_arguments[:1], body_i, body_j, *bset.kernel_arguments[1:], laws.starts,
           laws.piece_start, factors.blocks, laws.first_row, factors.scale, factors.elastic,
           factors.damping, factors.law, r, A, v, w, loads, q, q_rate, energy, power)
    return q, q_rate, energy, power


_KIND_CODES = {_S: 0, _C: 1, _R: 2, _G: 3}
_OUTPUTS = {kind: tuple(OUTPUT_NAMES[c] for c in components)
            for kind, components in COMPONENTS.items()}


@inner
def _secant(f, k, x):
    """``F(x)/x`` with its limit ``K(0)`` at ``x = 0``."""
    return f / x if x != 0.0 else k


@inner
def _transverse(c, rho, w_rel, d, e1, e2):
    """Damping ``c ρ_t`` (c = b S, N·s/m) of the relative velocity ``ρ_t`` across the deformation.

    The rate is measured at P_j, ``ρ' = ρ + (ω_j − ω_i) × d`` (ρ is at P_i), so that rotation of
    body j about its own attachment point — free in these joints — and rigid motions of the
    pair are not damped; ``ρ_t`` is ``ρ'`` less its components along the orthonormal directions
    ``e1`` then ``e2`` (the deformation direction, and the axis if any; zero vectors add
    nothing). The pair acts at P_j: as loads at P_i that is the force ``g`` plus the couple
    ``d × g`` (on i; the opposite on j). Returns ``g`` (on i), the couple and the power
    ``−c |ρ_t|²``.
    """
    rate = add(rho, cross(w_rel, d))
    rate = sub(rate, scale(dot(e1, rate), e1))
    rate = sub(rate, scale(dot(e2, rate), e2))
    g = scale(c, rate)
    return g, cross(d, g), -c * dot(rate, rate)


@inner
def _silent(scale_, v, m, n, components):
    """Whether every scale of bushing m (entries ``c n + m``) is zero in variant v."""
    for c in range(components):
        if scale_[v, c * n + m] != 0.0:
            return False
    return True


@inner(inline="always")
def _law(v, e, x, starts, piece_start, blocks, first_row, scale_, law):
    """``s (F, K, V)`` of entry e in variant v at x: law row ``law[v, e]``, ``s = scale_[v, e]``."""
    f, k, w = law_at(law[v, e], x, starts, piece_start, blocks, first_row)
    s = scale_[v, e]
    return s * f, s * k, s * w


@entry("void(i8, i8[::1], i8[::1], f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, "
       "::1], f8[::1], f8[:, :, ::1], i8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], i8[:, ::1], "
       "f8[:, :, ::1], f8[:, :, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], f8[:, "
       "::1], f8[:, ::1], f8[::1], f8[::1])")
def _loads(kind, body_i, body_j, point_i, point_j, frame_i, frame_j, starts, piece_start, blocks,
           first_row, scale_, elastic, damping, law, pos, rot, vel, omega, loads, q_out, rate_out,
           energy_out, power_out):
    """Loads of n bushings (kind 0–3 = spherical, cylindrical, revolute, general) between bodies
    ``body_i[m]`` and ``body_j[m]`` at B states (kinematics rows) in V variants of the factors
    (:class:`Factors`, entry ``c n + m`` for component c of bushing m). Adds the force ``g`` on i
    and ``−g`` on j and the moments about the CoMs (module docstring) to ``loads[b V + v]``;
    writes, at ``e = (b V + v) n + m``, the deformations and rates per component, the elastic
    energy and the damping power. Of several variants (derivatives), one in which every scale
    of bushing m is zero skips it: every term carries its scale, so its loads are zero (its
    outputs there are written as zero)."""
    zero = (0.0, 0.0, 0.0)
    n = body_i.shape[0]
    n_v = scale_.shape[0]
    components = scale_.shape[1] // n
    for st in range(pos.shape[0]):
        for vv in range(n_v):
            for m in range(n):
                e = (st * n_v + vv) * n + m
                if n_v > 1 and _silent(scale_, vv, m, n, components):
                    for c in range(q_out.shape[0]):
                        q_out[c, e], rate_out[c, e] = 0.0, 0.0
                    energy_out[e], power_out[e] = 0.0, 0.0
                    continue
                i, j = body_i[m], body_j[m]
                a_i, a_j = mat(rot[st], i), mat(rot[st], j)
                arm_i = matvec(a_i, row(point_i, m))
                p_i = add(row(pos[st], i), arm_i)
                d = sub(add(row(pos[st], j), matvec(a_j, row(point_j, m))), p_i)
                arm_j = sub(p_i, row(pos[st], j))
                w_rel = sub(row(omega[st], j), row(omega[st], i))
                rho = add(sub(row(vel[st], j), row(vel[st], i)), sub(cross(row(omega[st], j), arm_j), cross(row(omega[st], i), arm_i)))
                if kind == 0:
                    delta = norm(d)
                    unit = scale(1.0 / positive(delta), d)
                    rate = dot(unit, rho)
                    f, k, v = _law(vv, m, delta, starts, piece_start, blocks, first_row, scale_, law)
                    b = damping[vv, m]
                    damp = b * k * rate
                    sec = _secant(f, k, delta)
                    g_swing, couple, power_swing = _transverse(b * sec, rho, w_rel, d, unit, zero)
                    g = add(add(scale(elastic[vv, m] * sec, d), scale(damp, unit)), g_swing)
                    q_out[0, e], rate_out[0, e] = delta, rate
                    energy_out[e] = v
                    power_out[e] = -damp * rate + power_swing
                elif kind <= 2:
                    axial = kind == 2
                    last = 2 if axial else 1
                    s_i = matvec(a_i, (frame_i[m, 0, 2], frame_i[m, 1, 2], frame_i[m, 2, 2]))
                    s_j = matvec(a_j, (frame_j[m, 0, 2], frame_j[m, 1, 2], frame_j[m, 2, 2]))
                    d_t = dot(d, s_j)
                    d_n = sub(d, scale(d_t, s_j))
                    delta_n = norm(d_n)
                    n_hat = scale(1.0 / positive(delta_n), d_n)
                    rate_n = dot(n_hat, rho)
                    c = cross(s_i, s_j)
                    sin_theta = norm(c)
                    theta = math.atan2(sin_theta, dot(s_i, s_j))
                    u_m = scale(1.0 / positive(sin_theta), c)
                    rate_theta = dot(u_m, w_rel)
                    f0, k0, v0 = _law(vv, m, delta_n, starts, piece_start, blocks, first_row, scale_, law)
                    fa, ka, va = _law(vv, last * n + m, theta, starts, piece_start, blocks, first_row, scale_, law)
                    b0, ba = damping[vv, m], damping[vv, last * n + m]
                    damp0, damp_a = b0 * k0 * rate_n, ba * ka * rate_theta
                    sec0, sec_a = _secant(f0, k0, delta_n), _secant(fa, ka, theta)
                    g_slide, couple, power_slide = _transverse(b0 * sec0, rho, w_rel, d, s_j, n_hat)
                    s_mean = add(s_i, s_j)
                    s_mean = scale(1.0 / norm(s_mean), s_mean)
                    swing = sub(sub(w_rel, scale(dot(s_mean, w_rel), s_mean)), scale(rate_theta, u_m))
                    c_swing = ba * sec_a
                    g = add(add(scale(elastic[vv, m] * sec0, d_n), scale(damp0, n_hat)), g_slide)
                    couple = add(couple, add(scale(elastic[vv, last * n + m] * fa + damp_a, u_m),
                                             scale(c_swing, swing)))
                    q_out[0, e], rate_out[0, e] = delta_n, rate_n
                    q_out[last, e], rate_out[last, e] = theta, rate_theta
                    energy = v0 + va
                    dissipated = damp0 * rate_n + damp_a * rate_theta
                    if axial:
                        rate_t = dot(s_j, rho)
                        f1, k1, v1 = _law(vv, n + m, d_t, starts, piece_start, blocks, first_row, scale_, law)
                        damp1 = damping[vv, n + m] * k1 * rate_t
                        g = add(g, scale(elastic[vv, n + m] * f1 + damp1, s_j))
                        q_out[1, e], rate_out[1, e] = d_t, rate_t
                        energy = energy + v1
                        dissipated = dissipated + damp1 * rate_t
                    energy_out[e] = energy
                    power_out[e] = -dissipated + power_slide - c_swing * dot(swing, swing)
                else:
                    c_i = matmul(a_i, mat(frame_i, m))
                    c_j = matmul(a_j, mat(frame_j, m))
                    u = matvec_t(c_j, d)
                    u_rate = matvec_t(c_j, rho)
                    phi, j_inv = log_map(matmul(transpose(c_i), c_j))
                    phi_rate = matvec(j_inv, matvec_t(c_j, w_rel))
                    load_u = [0.0, 0.0, 0.0]
                    load_phi = [0.0, 0.0, 0.0]
                    energy = 0.0
                    dissipated = 0.0
                    for c in range(6):
                        x = u[c] if c < 3 else phi[c - 3]
                        x_rate = u_rate[c] if c < 3 else phi_rate[c - 3]
                        f, k, v = _law(vv, c * n + m, x, starts, piece_start, blocks, first_row, scale_, law)
                        damp = damping[vv, c * n + m] * k * x_rate
                        if c < 3:
                            load_u[c] = elastic[vv, c * n + m] * f + damp
                        else:
                            load_phi[c - 3] = elastic[vv, c * n + m] * f + damp
                        q_out[c, e], rate_out[c, e] = x, x_rate
                        energy += v
                        dissipated += damp * x_rate
                    g = matvec(c_j, (load_u[0], load_u[1], load_u[2]))
                    couple = matvec(c_j, matvec_t(j_inv, (load_phi[0], load_phi[1], load_phi[2])))
                    energy_out[e] = energy
                    power_out[e] = -dissipated
                t_i = add(cross(arm_i, g), couple)
                t_j = sub(neg(cross(arm_j, g)), couple)
                row_ = st * n_v + vv
                for h in range(3):
                    loads[row_, i, 0, h] += g[h]
                    loads[row_, j, 0, h] -= g[h]
                    loads[row_, i, 1, h] += t_i[h]
                    loads[row_, j, 1, h] += t_j[h]


# --- small vector algebra on stacks of 3-vectors (building the sets) ---

def _cross(a, b):
    """Row-wise ``a × b`` for ``(n, 3)`` arrays."""
    return np.cross(a, b)


def _dot(a, b):
    return (a * b).sum(axis=1)


def _norm(a):
    return np.sqrt((a * a).sum(axis=1))


def _matvec(a, x):
    """``a @ x`` row-wise: ``(n, 3, 3)``, ``(n, 3)`` → ``(n, 3)``."""
    return (a @ x[:, :, None])[:, :, 0]


def _array(value, shape, name):
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _rotations(value, n, name):
    a = _array(value, (n, 3, 3), name)
    error = np.abs(np.swapaxes(a, 1, 2) @ a - np.eye(3)).max(axis=(1, 2))
    for m in np.flatnonzero((error > 1e-9) | (np.linalg.det(a) < 0)):
        raise ValueError(f"{name}[{m}] is not a rotation matrix (|AᵀA − I| = {error[m]:.1e})")
    return a


def _global_frames(kind, names, axes, x_axes):
    """``(n, 3, 3)`` global orthonormal bushing frames, columns x, y, z = axis."""
    n = len(names)
    if axes is None:
        if kind is not _S:
            raise ValueError(f"{kind.value} bushings {names} need an axis")
        axes = np.tile([0.0, 0.0, 1.0], (n, 1))
    axes = _array(axes, (n, 3), "axes")
    length = _norm(axes)
    for m in np.flatnonzero(length < 1e-12):
        raise ValueError(f"bushing {names[m]!r}: axis {axes[m].tolist()} has zero length")
    z = axes / length[:, None]
    if x_axes is None:
        if kind is _G:
            raise ValueError(f"general bushings {names} need an x_axis (their rx/ry laws act "
                             "about it)")
        trial = np.where((np.abs(z[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    else:
        trial = _array(x_axes, (n, 3), "x_axes")
    x = trial - _dot(trial, z)[:, None] * z
    x_length = _norm(x)
    for m in np.flatnonzero(x_length <= 1e-8 * _norm(trial)):
        raise ValueError(f"bushing {names[m]!r}: x_axis {trial[m].tolist()} is zero or parallel "
                         f"to the axis {axes[m].tolist()}")
    x = x / x_length[:, None]
    return np.stack((x, _cross(z, x), z), axis=2)


def parameter_factors(base: Factors, which: np.ndarray, direction_entry: np.ndarray,
                      direction_law: np.ndarray) -> Factors:
    """Factors whose loads are ``∂(loads)/∂p_j`` for the set's parameters ``which`` (J,), local
    indices in the order: N scales, N damping factors, the direction amplitudes (directions on
    entries ``direction_entry``, their laws at rows ``direction_law``). The loads are linear in
    each of them (:class:`Factors`), so:

    - scale s_e: s = 1 at e, 0 elsewhere (b and laws, with any directions, as in ``base``);
    - damping b_e: s = s_e at e, 0 elsewhere, no elastic part, b = 1 at e;
    - amplitude ε_d of a direction on entry e: s = s_e at e, 0 elsewhere, the law row of e the
      direction's own (δF alone).
    """
    n_e = base.scale.shape[1]
    which = np.asarray(which, dtype=np.int64)
    count = which.size
    entry = np.concatenate([np.arange(n_e), np.arange(n_e), direction_entry]).astype(np.int64)[which]
    is_s, is_b, is_d = which < n_e, (which >= n_e) & (which < 2 * n_e), which >= 2 * n_e
    rows = np.arange(count)
    scale = np.zeros((count, n_e))
    scale[rows, entry] = np.where(is_s, 1.0, base.scale[0, entry])
    elastic = np.ones((count, n_e))
    elastic[is_b] = 0.0
    damping = np.repeat(base.damping, count, axis=0)
    damping[is_b] = 0.0
    damping[rows[is_b], entry[is_b]] = 1.0
    law = np.repeat(base.law, count, axis=0)
    law[rows[is_d], entry[is_d]] = direction_law[which[is_d] - 2 * n_e]
    return Factors(scale, elastic, damping, law, base.blocks)
