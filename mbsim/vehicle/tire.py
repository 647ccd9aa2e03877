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

from dataclasses import dataclass, fields

import numpy as np

from mbsim.vehicle.road import Road

E_Z = np.array([0.0, 0.0, 1.0])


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


def _cross(a, b):
    """Row-wise ``a × b`` for (..., 3) arrays (explicit components: much cheaper than np.cross)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _unit(v):
    return v / np.sqrt(_dot(v, v))[..., None]


def effective_road(tires: TireSet, road: Road, centre, heading):
    """Effective height ``z_e`` (..., n) and gradient ``(∂z_e/∂x, ∂z_e/∂y)`` (..., n, 2) under
    each wheel."""
    px = centre[..., 0:1] + tires.offsets * heading[..., 0:1]
    py = centre[..., 1:2] + tires.offsets * heading[..., 1:2]
    z, zx, zy = road.height_and_gradient(px, py)
    w = tires.weights
    return np.sum(w * z, axis=-1), np.stack([np.sum(w * zx, axis=-1), np.sum(w * zy, axis=-1)], axis=-1)


def evaluate(tires: TireSet, road: Road, centre, axis, velocity, omega) -> TireForces:
    """Tyre forces for wheel centres ``centre`` (..., n, 3), unit spin axes ``axis`` (pointing
    left for forward rolling with ω·a > 0), centre velocities ``velocity`` and angular velocities
    ``omega`` (all (..., n, 3), global)."""
    c = np.asarray(centre, dtype=float)
    a = np.asarray(axis, dtype=float)
    v = np.asarray(velocity, dtype=float)
    w = np.asarray(omega, dtype=float)
    heading = _unit(_cross(a, E_Z[None, :]))
    z_e, grad = effective_road(tires, road, c, heading)
    n = _unit(np.stack([-grad[..., 0], -grad[..., 1], np.ones(grad.shape[:-1])], axis=-1))
    r_hat = _unit(n - _dot(n, a)[..., None] * a)
    cos_rn = _dot(r_hat, n)
    dist = (c[..., 2] - z_e) * n[..., 2]
    R = tires.radius
    deflection = R * cos_rn - dist
    rho = dist / cos_rn
    point = c - rho[..., None] * r_hat
    rate = -n[..., 2] * (v[..., 2] - grad[..., 0] * v[..., 0] - grad[..., 1] * v[..., 1])
    touching = deflection > 0.0
    dplus = np.where(touching, deflection, 0.0)
    ramp = np.minimum(dplus / tires.damping_ramp, 1.0)
    fz = np.where(touching, np.maximum(0.0, tires.vertical_stiffness * dplus
                                       + tires.vertical_damping * ramp * rate), 0.0)
    e_x = _unit(_cross(a, n))
    e_y = _cross(n, e_x)
    r_e = R - dplus / 3.0
    v_x = _dot(v, e_x)
    spin = _dot(w, a)
    arm = point - c
    v_point = v + _cross(w, arm)
    big_v = np.sqrt(v_x**2 + tires.low_speed**2)
    kappa = (spin * r_e - v_x) / big_v
    alpha = np.arctan(_dot(v_point, e_y) / big_v)
    mu = tires.friction
    b_x = tires.slip_stiffness / (tires.shape_longitudinal * mu)
    b_y = tires.cornering_stiffness / (tires.shape_lateral * mu)
    fx = mu * fz * np.sin(tires.shape_longitudinal * np.arctan(b_x * kappa))
    fy = -mu * fz * np.sin(tires.shape_lateral * np.arctan(b_y * alpha))
    force = fz[..., None] * n + fx[..., None] * e_x + fy[..., None] * e_y
    resist = -tires.rolling_resistance * fz * rho * np.tanh(spin * r_e / tires.low_speed)
    moment = _cross(arm, force) + resist[..., None] * a
    return TireForces(force=force, moment=moment, fz=fz, fx=fx, fy=fy, deflection=deflection,
                      kappa=kappa, alpha=alpha, rolling_radius=r_e, point=point, normal=n)
