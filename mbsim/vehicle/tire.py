"""Tyre forces: enveloping effective-road-plane contact, radial spring–damper, Magic Formula slip.

Vectorised over the wheels and over a batch of states (arrays of shape ``(..., n)``/``(..., n, 3)``;
all vectors global, SI).

Contact with the road surface (not a point under the wheel centre)
------------------------------------------------------------------
The road is sampled at ``N`` points ``s_k ∈ [−ℓ, ℓ]`` along the wheel's heading ``f = (a × e_z)/|·|``
(``a`` = spin axis) around the point below the centre ``c``; a Hann window ``w_k ∝ cos²(π s_k/2ℓ)``
(``Σ w_k = 1``) gives the effective road height and slope

    z_e = Σ_k w_k z(c + s_k f),        ∇z_e = Σ_k w_k ∇z(c + s_k f),

the exact derivative of ``z_e`` with respect to the centre's horizontal position. This is the
moving-window form of the enveloping "effective road" of Schmeitz/Zegelaar (tandem-cam/basic
functions): a short obstacle is felt before the centre reaches it (the window reaches ``ℓ`` ahead),
it is smoothed as a real tyre smooths it, and a plane road is reproduced exactly, so the static
deflection is exactly ``Fz/k``. The effective plane has the unit normal ``n ∝ (−∂z_e/∂x, −∂z_e/∂y, 1)``.

With ``r̂ = (n − (n·a) a)/|·|`` (the in-wheel-plane direction towards the plane; camber-aware),
the centre's distance to the plane ``D = (c_z − z_e) n_z``, the deflection and contact point are

    Δ = R (r̂·n) − D,    ρ = D/(r̂·n) (loaded radius),    P = c − ρ r̂,

and the normal force (radial spring–damper, no tension, damping faded in over ``δ_r`` so the force
is continuous at touch-down)

    F_n = max(0, k Δ + c_z min(Δ/δ_r, 1) Δ̇)  for Δ > 0, else 0,   Δ̇ = −n_z (v_z − ∇z_e·v_xy).

Slip (low-speed safe) and forces
--------------------------------
Road-plane axes ``e_x = (a × n)/|·|`` (forward), ``e_y = n × e_x`` (left). Effective rolling radius
``r_e = R − Δ/3`` (the classic radial-tyre approximation). With ``V = √(v_x² + v_low²)`` (never 0):

    κ = (ω_s r_e − v_x)/V,     α = arctan(v_Py/V),

``v_x = v·e_x``, ``ω_s = ω·a``, ``v_Py`` the lateral velocity of the contact point. Pure-slip Magic
Formula (Pacejka) with ``D = μ F_n`` and ``B = C_s/(C μ)`` so that the slope at zero slip is
``C_s F_n`` (cornering stiffness ``C_α F_n`` and slip stiffness ``C_κ F_n``):

    F_x = μ F_n sin(C_x arctan(B_x κ)),      F_y = −μ F_n sin(C_y arctan(B_y α)).

Rolling resistance is a moment ``−f_r F_n ρ tanh(ω_s r_e / v_low) a`` about the spin axis. The force
``F = F_n n + F_x e_x + F_y e_y`` acts at ``P``; the returned moment is about the wheel centre.
No self-aligning moment, no combined-slip reduction (the ride runs straight; documented limits).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import numpy as np

from mbsim.kernels.compiled import entry, inner
from mbsim.kernels.vec3 import add, cross, dot, mat, matvec, norm, row, scale, store, sub
from mbsim.vehicle.road import Road, surface


@dataclass(frozen=True)
class TireParams:
    """Parameters of one tyre (SI). See the module docstring for the equations."""

    radius: float                 # R, unloaded radius (m)
    vertical_stiffness: float     # k (N/m)
    vertical_damping: float       # c_z (N s/m)
    damping_ramp: float           # δ_r (m)
    envelope_half_length: float   # ℓ (m)
    samples: int                  # N road samples in the window
    friction: float               # μ
    rolling_resistance: float     # f_r
    cornering_stiffness: float    # C_α = (∂F_y/∂α)/F_n at 0 (1/rad)
    slip_stiffness: float         # C_κ = (∂F_x/∂κ)/F_n at 0
    shape_lateral: float          # Magic Formula C_y
    shape_longitudinal: float     # Magic Formula C_x
    low_speed: float              # v_low (m/s)


@dataclass(frozen=True)
class TireSet:
    """``n`` tyres packed for vectorised evaluation: each parameter an ``(n,)`` array."""

    names: tuple[str, ...]
    radius: np.ndarray
    vertical_stiffness: np.ndarray
    vertical_damping: np.ndarray
    damping_ramp: np.ndarray
    friction: np.ndarray
    rolling_resistance: np.ndarray
    cornering_stiffness: np.ndarray
    slip_stiffness: np.ndarray
    shape_lateral: np.ndarray
    shape_longitudinal: np.ndarray
    low_speed: np.ndarray
    offsets: np.ndarray           # (n, N) window sample offsets s_k (m)
    weights: np.ndarray           # (n, N) Hann weights, rows sum to 1

    @functools.cached_property
    def params(self) -> np.ndarray:
        """``(n, 11)`` parameters in the order of :func:`_tire`."""
        return np.ascontiguousarray(np.stack(
            [self.radius, self.vertical_stiffness, self.vertical_damping, self.damping_ramp,
             self.friction, self.rolling_resistance, self.cornering_stiffness, self.slip_stiffness,
             self.shape_lateral, self.shape_longitudinal, self.low_speed], axis=1), dtype=float)

    @classmethod
    def from_params(cls, names, params) -> "TireSet":
        """Pack one :class:`TireParams` per wheel (all must share the same ``samples``)."""
        params = list(params)
        if len({p.samples for p in params}) != 1:
            raise ValueError("all tyres of a set must use the same number of road samples")
        n_s = params[0].samples
        if n_s < 3:
            raise ValueError(f"tyre road samples must be >= 3, got {n_s}")
        u = np.linspace(-1.0, 1.0, n_s + 2)[1:-1]          # interior points: endpoints weigh 0
        w = np.cos(0.5 * np.pi * u) ** 2
        w = w / w.sum()
        half = np.array([p.envelope_half_length for p in params])
        packed = {f.name: np.array([getattr(p, f.name) for p in params], dtype=float)
                  for f in fields(TireParams) if f.name not in ("samples", "envelope_half_length")}
        return cls(names=tuple(names), offsets=half[:, None] * u[None, :],
                   weights=np.broadcast_to(w, (len(params), n_s)).copy(), **packed)


@dataclass(frozen=True)
class TireForces:
    """Tyre outputs, global frame, shapes for n wheels (with any leading batch axes). ``force``/
    ``moment`` act on the wheel (moment about its centre)."""

    force: np.ndarray        # (n, 3) N
    moment: np.ndarray       # (n, 3) N m
    fz: np.ndarray           # (n,) normal force F_n (N)
    fx: np.ndarray           # (n,) longitudinal force (N)
    fy: np.ndarray           # (n,) lateral force (N)
    deflection: np.ndarray   # (n,) Δ (m), negative when off the ground
    kappa: np.ndarray        # (n,) longitudinal slip
    alpha: np.ndarray        # (n,) slip angle (rad)
    rolling_radius: np.ndarray  # (n,) r_e (m)
    point: np.ndarray        # (n, 3) contact point P (m)
    normal: np.ndarray       # (n, 3) effective road normal


def add_loads(tires: TireSet, road: Road, wheels, axis_body, stiffness, select, sensitivity,
              r, A, v, w, loads) -> None:
    """Add the tyre forces and moments about the wheel centres of the wheel bodies ``wheels``
    (n,) (int64 kinematics rows; spin axes ``axis_body`` (n, 3) in wheel-body axes) to ``loads``
    (B·V, rows, 2, 3), for the kinematics ``r, v, w`` (B, rows, 3) and ``A`` (B, rows, 3, 3) of B
    states in V variants (compiled, :func:`_tire_loads`; same equations as :func:`evaluate`):
    row ``b V + v`` gets tyre m's loads with vertical stiffness ``stiffness[v, m]`` (N/m), its
    normal force times ``select[v, m]``, and, if ``sensitivity[v]``, ``∂F_n/∂k = Δ`` (where
    ``F_n > 0``) in place of ``F_n`` — the loads' derivative with respect to k, as all of them
    are proportional to ``F_n``."""
    _tire_loads(wheels, axis_body, tires.params, tires.offsets, tires.weights, road.bump_table,
                road.lateral_ramp, road.profile_grid, road.profile_samples, road.crg_axes, road.crg_z,
                stiffness, select,
                sensitivity, r, A, v, w, loads)


def evaluate(tires: TireSet, road: Road, centre, axis, velocity, omega,
             stiffness=None) -> TireForces:
    """Tyre forces for wheel centres ``centre`` (..., n, 3), unit spin axes ``axis`` (pointing
    left for forward rolling with ω·a > 0), centre velocities ``velocity`` and angular velocities
    ``omega`` (all (..., n, 3), global), vertical stiffnesses ``stiffness`` (n,) (N/m; default
    the set's). Compiled: :func:`_tire_kernel`."""
    c = np.asarray(centre, dtype=float)
    shape = c.shape[:-1]
    flat = [np.ascontiguousarray(x, dtype=float).reshape(-1, 3) for x in (centre, axis, velocity, omega)]
    total = flat[0].shape[0]
    vectors = [np.empty((total, 3)) for _ in range(4)]
    scalars = [np.empty(total) for _ in range(7)]
    k_z = tires.vertical_stiffness if stiffness is None else stiffness
    _tire_kernel(*flat, tires.params, tires.offsets, tires.weights, road.bump_table, road.lateral_ramp,
                 road.profile_grid, road.profile_samples, road.crg_axes, road.crg_z,
                 np.ascontiguousarray(k_z, dtype=float),
                 *vectors, *scalars)
    force, moment, point, normal = (x.reshape(shape + (3,)) for x in vectors)
    fz, fx, fy, deflection, kappa, alpha, r_e = (x.reshape(shape) for x in scalars)
    return TireForces(force=force, moment=moment, fz=fz, fx=fx, fy=fy, deflection=deflection,
                      kappa=kappa, alpha=alpha, rolling_radius=r_e, point=point, normal=normal)


@inner
def _unit(v):
    return scale(1.0 / norm(v), v)


@inner(inline="always")
def _window_bumps(cols, x, reach_a, reach_b):
    """The rows of the bump table ``cols`` from the first to the last bump whose x-span meets
    the window ``x + [min, max](reach_a, reach_b)`` (m): every bump that can reach a road
    sample of the window, so that :func:`mbsim.vehicle.road.surface` over these rows gives the
    same sums as over all of them (an empty view when none does)."""
    lo, hi = x + min(reach_a, reach_b), x + max(reach_a, reach_b)
    first, last = cols.shape[0], -1
    for b in range(cols.shape[0]):
        if cols[b, 0] <= hi and cols[b, 0] + cols[b, 1] >= lo:
            first = min(first, b)
            last = b
    return cols[first:last + 1]


@inner(inline="always")
def _tire(params, offsets, weights, road_cols, road_ramp, road_grid, road_samples, crg_axes, crg_z,
          m, c, a, v, w, k_z, select, sensitivity):
    """The module docstring's equations for tyre m with centre ``c``, unit spin axis ``a``,
    centre velocity ``v`` and angular velocity ``w`` (global tuples), vertical stiffness ``k_z``;
    ``params`` (n, 11): R, (k unused: the parameter ``k_z``), c_z, δ_r, μ, f_r, C_α, C_κ, C_y,
    C_x, v_low; road bumps ``road_cols``, profile ``road_grid``/``road_samples`` and CRG surface
    ``crg_axes``/``crg_z`` (see :func:`mbsim.vehicle.road.surface`). ``F_n`` is
    multiplied by ``select`` and, if ``sensitivity``, replaced by ``∂F_n/∂k`` first
    (:func:`add_loads`). Returns the force, the moment about the centre, the contact point, the
    road normal and ``F_n, F_x, F_y, Δ, κ, α, r_e``."""
    radius, c_z, ramp_width, mu, f_r, c_alpha, c_kappa, shape_y, shape_x, v_low = (
        params[m, 0], params[m, 2], params[m, 3], params[m, 4], params[m, 5],
        params[m, 6], params[m, 7], params[m, 8], params[m, 9], params[m, 10])
    heading = _unit(cross(a, (0.0, 0.0, 1.0)))
    z_e = gx = gy = 0.0
    bumps = _window_bumps(road_cols, c[0], offsets[m, 0] * heading[0], offsets[m, -1] * heading[0])
    for k in range(offsets.shape[1] if bumps.shape[0] or road_samples.shape[1] > 2
                   or crg_z.shape[0] else 0):
        z, zx, zy = surface(c[0] + offsets[m, k] * heading[0], c[1] + offsets[m, k] * heading[1],
                            bumps, road_ramp, road_grid, road_samples, crg_axes, crg_z)
        z_e += weights[m, k] * z
        gx += weights[m, k] * zx
        gy += weights[m, k] * zy
    nrm = _unit((-gx, -gy, 1.0))
    r_hat = _unit(sub(nrm, scale(dot(nrm, a), a)))
    cos_rn = dot(r_hat, nrm)
    dist = (c[2] - z_e) * nrm[2]
    delta = radius * cos_rn - dist
    rho = dist / cos_rn
    p = sub(c, scale(rho, r_hat))
    rate = -nrm[2] * (v[2] - gx * v[0] - gy * v[1])
    dplus = delta if delta > 0.0 else 0.0
    ramp = min(dplus / ramp_width, 1.0)
    f_n = max(0.0, k_z * dplus + c_z * ramp * rate) if delta > 0.0 else 0.0
    if sensitivity:
        f_n = dplus if f_n > 0.0 else 0.0
    f_n = select * f_n
    e_x = _unit(cross(a, nrm))
    e_y = cross(nrm, e_x)
    rolling = radius - dplus / 3.0
    v_x = dot(v, e_x)
    spin = dot(w, a)
    arm = sub(p, c)
    v_point = add(v, cross(w, arm))
    big_v = math.sqrt(v_x ** 2 + v_low ** 2)
    slip = (spin * rolling - v_x) / big_v
    angle = math.atan(dot(v_point, e_y) / big_v)
    b_x = c_kappa / (shape_x * mu)
    b_y = c_alpha / (shape_y * mu)
    f_x = mu * f_n * math.sin(shape_x * math.atan(b_x * slip))
    f_y = -mu * f_n * math.sin(shape_y * math.atan(b_y * angle))
    f = add(add(scale(f_n, nrm), scale(f_x, e_x)), scale(f_y, e_y))
    resist = -f_r * f_n * rho * math.tanh(spin * rolling / v_low)
    moment = add(cross(arm, f), scale(resist, a))
    return f, moment, p, nrm, f_n, f_x, f_y, delta, slip, angle, rolling


@entry("void(f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], "
       "f8[:, ::1], f8, f8[::1], f8[:, ::1], f8[::1], f8[:, ::1], f8[::1], f8[:, ::1], f8[:, "
       "::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], "
       "f8[::1])")
def _tire_kernel(centre, axis, velocity, omega, params, offsets, weights, road_cols, road_ramp,
                 road_grid, road_samples, crg_axes, crg_z, stiffness, force, moment, point, normal,
                 fz, fx, fy, deflection, kappa, alpha, r_e):
    """:func:`_tire` for entries e (wheel ``e mod n``, stiffness ``stiffness[e mod n]``), all
    outputs stored."""
    n = params.shape[0]
    for e in range(centre.shape[0]):
        f, tq, p, nrm, fz[e], fx[e], fy[e], deflection[e], kappa[e], alpha[e], r_e[e] = _tire(
            params, offsets, weights, road_cols, road_ramp, road_grid, road_samples, crg_axes,
            crg_z, e % n, row(centre, e), row(axis, e), row(velocity, e), row(omega, e),
            stiffness[e % n], 1.0, False)
        store(force, e, f)
        store(moment, e, tq)
        store(point, e, p)
        store(normal, e, nrm)


@entry("void(i8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], f8, f8[::1], "
       "f8[:, ::1], f8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], b1[::1], f8[:, :, ::1], f8[:, "
       ":, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1])")
def _tire_loads(wheels, axis_body, params, offsets, weights, road_cols, road_ramp, road_grid,
                road_samples, crg_axes, crg_z, stiffness, select, sensitivity, r, a, v, w, loads):
    """:func:`_tire` for the wheel bodies ``wheels`` (n,) of B states (kinematics rows; spin
    axes ``A axis_body``) in V variants (:func:`add_loads`); adds the force and the moment about
    the wheel centre to ``loads[b V + v]``."""
    n_v = stiffness.shape[0]
    for row_ in range(r.shape[0] * n_v):
        b, vv = row_ // n_v, row_ % n_v
        for m in range(wheels.shape[0]):
            k = wheels[m]
            f, tq = _tire(params, offsets, weights, road_cols, road_ramp, road_grid, road_samples,
                          crg_axes, crg_z, m, row(r[b], k),
                          matvec(mat(a[b], k), row(axis_body, m)), row(v[b], k), row(w[b], k),
                          stiffness[vv, m], select[vv, m], sensitivity[vv])[:2]
            for c in range(3):
                loads[row_, k, 0, c] += f[c]
                loads[row_, k, 1, c] += tq[c]
