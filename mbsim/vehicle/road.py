"""Road surface: height ``z(x, y)`` and its gradient: half-cosine bumps and an ISO 8608 profile.

Frame: the road frame is the global frame of the ride (x forward, y left, z up, ISO 8855); the
vehicle's front axle starts at ``x = 0``. Each bump ``b`` has a C¹ longitudinal profile

    f_b(x) = ½ (1 − cos(2π (x − x_b)/L_b))      for x_b ≤ x ≤ x_b + L_b, else 0,

and a lateral extent ``[y_min, y_max]`` at full height, fading to zero over ``w = lateral_ramp``
outside it with a half-cosine (so the surface is C¹ in y as well):

    g_b(y) = 1 inside, ½ (1 + cos(π s/w)) at distance 0 < s < w outside, 0 beyond,

    z(x, y) = Σ_b h_b f_b(x) g_b(y) + z_p(x, y)   (m).

A random profile ``z_p`` (ISO 8608, :mod:`mbsim.vehicle.iso8608`; none by default) adds its
height: two wheel-track profiles ``z_L(x)``, ``z_R(x)`` at ``y_L > y_R`` (``tracks``), sampled
once per road at spacing Δ (:meth:`~mbsim.vehicle.iso8608.RandomProfile.road_samples`) and
interpolated along x by the C¹ cubic Hermite (Catmull–Rom) interpolant with central-difference
slopes ``m_j = (z_{j+1} − z_{j−1})/(2Δ)`` (equal to the samples at the samples; zero outside the
sampled range, whose end samples are 0). C¹, so that the tyre's effective slope and with it the
tyre force are continuous in the state (a linear interpolant would make the damping force jump
at every sample). Laterally, with ``W = y_L − y_R`` and ``w = lateral_ramp``,

    z_p = z_R + λ(y) (z_L − z_R),     λ = (y − y_R)/W between the tracks,
    λ = 1 + (w/W) F(s/w)  at s = y − y_L ∈ [0, w] (and −(w/W) F(s/w) at s = y_R − y),
    F(σ) = σ − σ³ + σ⁴/2,  F' = 1 − 3σ² + 2σ³ (1 at the track, 0 at σ = 1),

constant (``F(1) = ½``) beyond ``w`` outside a track: linear through both tracks (a wheel on its
track sees its track's profile), the lateral slope fading out over ``w`` as a smoothstep (C² in
y: ``F''`` is 0 at both ends), a constant cross-section beyond. Identical tracks give a surface
constant across the road.

File format: ``docs/vehicle.md`` (section "Road files") and the key table ``docs/keys/road.md``
(schema :class:`mbsim.vehicle.schema.RoadFile`); examples in ``data/roads/``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bushride.schema import InputError, decode, read_toml
from mbsim.kernels.compiled import entry, inner
from mbsim.vehicle.crg import NO_GRID, ElevationGrid, crg_surface, read_crg
from mbsim.vehicle.iso8608 import CLASS_GD0, Coherence, RandomProfile
from mbsim.vehicle.schema import RoadFile


class RoadError(InputError):
    """A road file that cannot be used; the message names the file, the key and the value."""


@dataclass(frozen=True)
class Settling:
    """Settling criterion of a ride (:mod:`mbsim.vehicle.ride`): after the rear axle has left the
    last bump, the ride ends once ``|v_z|`` of the chassis (m/s, global z), its pitch and roll
    rates (rad/s, body y and x axes) have stayed below these bounds for ``hold`` s."""

    vertical_velocity: float
    pitch_rate: float
    roll_rate: float
    hold: float


@dataclass(frozen=True)
class Bump:
    """One half-cosine bump (all lengths in m)."""

    x_start: float
    length: float
    height: float
    y_min: float
    y_max: float
    index: int = field(default=0, compare=False)
    """Position in the file (1-based, for messages); 0 for a bump not read from a file."""


@dataclass(frozen=True)
class Road:
    """A flat road with bumps; evaluation is vectorised over points and bumps.

    Parameters
    ----------
    name : label.
    length : last x of the road (m); the surface is flat beyond the last bump.
    settling_distance : distance the rear axle travels past the last feature before a ride ends
        (m); with ``settling``, the latest end.
    lateral_ramp : lateral fade-out width of every bump (m, > 0).
    bumps : the bumps, ordered by ``x_start``.
    source : file the road was read from (for messages), or ``""``.
    settling : criterion that may end a ride earlier (None: ride the whole settling distance).
    profile : a random profile whose height adds to the bumps' (None: none).
    crg : an OpenCRG surface whose height adds too (:mod:`mbsim.vehicle.crg`; None: none).
    """

    name: str
    length: float
    settling_distance: float
    lateral_ramp: float
    bumps: tuple[Bump, ...] = ()
    source: str = ""
    settling: Settling | None = None
    profile: RandomProfile | None = None
    crg: ElevationGrid | None = None
    bump_table: np.ndarray = field(init=False, repr=False, compare=False)
    """The bumps packed for the compiled kernels (:func:`surface`): one row
    ``(x_start, length, height, y_min, y_max)`` per bump (m), (n_bumps, 5)."""
    profile_grid: np.ndarray = field(init=False, repr=False, compare=False)
    """``(x_first, 1/Δ, y_L, y_R, 1/W)`` of the profile samples (m, 1/m); zeros without a
    profile."""
    profile_samples: np.ndarray = field(init=False, repr=False, compare=False)
    """(2, M + 2) left/right profile heights (m) at ``x_first + (j − 1)Δ``, generated once per
    road, padded with a 0 at each end (the interpolant's outer neighbours); (2, 2) zeros without
    a profile."""
    crg_axes: np.ndarray = field(init=False, repr=False, compare=False)
    crg_z: np.ndarray = field(init=False, repr=False, compare=False)
    """The CRG surface packed for the kernels (:meth:`mbsim.vehicle.crg.ElevationGrid.packed`;
    :data:`mbsim.vehicle.crg.NO_GRID` without one)."""

    @property
    def last_feature_end(self) -> float:
        """x where the last bump ends or the profile has faded out (m); 0 for a flat road."""
        end = max((b.x_start + b.length for b in self.bumps), default=0.0)
        end = end if self.profile is None else max(end, self.profile.end)
        return end if self.crg is None else max(end, self.crg.length)

    def ride_end(self, wheelbase: float) -> float:
        """Front-axle x at which a ride ends: the rear axle ``settling_distance`` past the last feature."""
        return self.last_feature_end + wheelbase + self.settling_distance

    def __post_init__(self):
        b = self.bumps
        cols = np.array([[u.x_start, u.length, u.height, u.y_min, u.y_max] for u in b]).reshape(-1, 5)
        object.__setattr__(self, "bump_table", cols)
        grid, samples = np.zeros(5), np.zeros((2, 2))
        if self.profile is not None:
            x_first, heights = self.profile.road_samples()
            y_left, y_right = self.profile.tracks
            grid = np.array([x_first, 1.0 / self.profile.resolution, y_left, y_right,
                             1.0 / (y_left - y_right)])
            samples = np.pad(heights, ((0, 0), (1, 1)))
        object.__setattr__(self, "profile_grid", grid)
        object.__setattr__(self, "profile_samples", samples)
        axes, heights = NO_GRID if self.crg is None else self.crg.packed()
        object.__setattr__(self, "crg_axes", axes)
        object.__setattr__(self, "crg_z", heights)

    def height_and_gradient(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``z``, ``∂z/∂x`` and ``∂z/∂y`` at the points (x, y) (any equal shapes; m, –, –)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        xf, yf = np.ascontiguousarray(x).reshape(-1), np.ascontiguousarray(y).reshape(-1)
        z, zx, zy = np.empty_like(xf), np.empty_like(xf), np.empty_like(xf)
        _surface_points(xf, yf, self.bump_table, self.lateral_ramp, self.profile_grid,
                        self.profile_samples, self.crg_axes, self.crg_z, z, zx, zy)
        return z.reshape(x.shape), zx.reshape(x.shape), zy.reshape(x.shape)

    def height(self, x, y) -> np.ndarray:
        """Road height ``z(x, y)`` (m)."""
        return self.height_and_gradient(x, y)[0]


@inner(inline="always")
def _hermite(samples, t, j, b0, b1, b2, b3, d0, d1, d2, d3):
    """Value and d/dr of track ``t``'s Hermite interpolant on interval ``j`` (padded samples
    ``j … j + 3`` around it), from the basis values ``b`` and derivatives ``d``."""
    before, p0, p1, after = samples[t, j], samples[t, j + 1], samples[t, j + 2], samples[t, j + 3]
    m0, m1 = 0.5 * (p1 - before), 0.5 * (after - p0)
    return b0 * p0 + b1 * m0 + b2 * p1 + b3 * m1, d0 * p0 + d1 * m0 + d2 * p1 + d3 * m1


@inner(inline="always")
def _profile(x, y, grid, samples, ramp_width):
    """``(z_p, ∂z_p/∂x, ∂z_p/∂y)`` of the random profile (module docstring): the cubic Hermite
    interpolant with central-difference slopes along each track (``samples`` padded with one 0
    at each end), then the lateral blend; 0 outside the samples."""
    count = samples.shape[1] - 2
    if count <= 0:
        return 0.0, 0.0, 0.0
    x_first, per_step, y_left, y_right, per_width = grid[0], grid[1], grid[2], grid[3], grid[4]
    u = (x - x_first) * per_step
    if u < 0.0 or u >= count - 1:
        return 0.0, 0.0, 0.0
    j = int(u)
    r = u - j
    r2 = r * r
    r3 = r2 * r
    # Hermite basis (values and d/dr) for p0, m0, p1, m1 with slopes m per sample step
    b0, b1, b2, b3 = 2 * r3 - 3 * r2 + 1, r3 - 2 * r2 + r, 3 * r2 - 2 * r3, r3 - r2
    d0, d1, d2, d3 = 6 * r2 - 6 * r, 3 * r2 - 4 * r + 1, 6 * r - 6 * r2, 3 * r2 - 2 * r
    z_l, dz_l = _hermite(samples, 0, j, b0, b1, b2, b3, d0, d1, d2, d3)
    z_r, dz_r = _hermite(samples, 1, j, b0, b1, b2, b3, d0, d1, d2, d3)
    dz_l, dz_r = dz_l * per_step, dz_r * per_step
    if y > y_left or y < y_right:
        s = min(y - y_left if y > y_left else y_right - y, ramp_width) / ramp_width     # σ
        fade = s * (1.0 - s * s + 0.5 * s * s * s) * ramp_width * per_width
        lam = 1.0 + fade if y > y_left else -fade
        dlam = (1.0 - 3.0 * s * s + 2.0 * s * s * s) * per_width
    else:
        lam, dlam = (y - y_right) * per_width, per_width
    return z_r + lam * (z_l - z_r), dz_r + lam * (dz_l - dz_r), dlam * (z_l - z_r)


@inner(inline="always")
def surface(x, y, cols, ramp_width, grid, samples, crg_axes, crg_z):
    """``(z, ∂z/∂x, ∂z/∂y)`` at one point (compiled, callable from other kernels): the module
    docstring's sum over the bumps ``cols`` (rows ``x_b, L_b, h_b, y_min, y_max``) with lateral
    fade-out width ``w = ramp_width``, plus the profile ``grid``/``samples``
    (:attr:`Road.profile_grid`, :attr:`Road.profile_samples`), plus the CRG surface
    ``crg_axes``/``crg_z`` (:func:`mbsim.vehicle.crg.crg_surface`); with ``s`` the distance outside
    a bump's band, ``∂g/∂y = −(π/2w) sin(π s/w) ∂s/∂y`` for ``0 < s < w``."""
    z, zx, zy = _profile(x, y, grid, samples, ramp_width)
    gz, gzx, gzy = crg_surface(x, y, crg_axes, crg_z)
    z, zx, zy = z + gz, zx + gzx, zy + gzy
    for b in range(cols.shape[0]):
        x0, length, h, ylo, yhi = cols[b, 0], cols[b, 1], cols[b, 2], cols[b, 3], cols[b, 4]
        if x < x0 or x > x0 + length:
            continue
        phase = 2.0 * np.pi * (x - x0) / length
        f = 0.5 * (1.0 - math.cos(phase))
        df = np.pi / length * math.sin(phase)
        s_hi, s_lo = y - yhi, ylo - y
        s = max(max(s_hi, s_lo), 0.0)
        if s >= ramp_width:
            continue
        g = 0.5 * (1.0 + math.cos(np.pi * s / ramp_width))
        dg_ds = -0.5 * np.pi / ramp_width * math.sin(np.pi * s / ramp_width) if s > 0.0 else 0.0
        ds_dy = 1.0 if s_hi > 0.0 else (-1.0 if s_lo > 0.0 else 0.0)
        z += h * f * g
        zx += h * df * g
        zy += h * f * dg_ds * ds_dy
    return z, zx, zy


@entry("void(f8[::1], f8[::1], f8[:, ::1], f8, f8[::1], f8[:, ::1], f8[::1], f8[:, ::1], "
       "f8[::1], f8[::1], f8[::1])")
def _surface_points(x, y, cols, ramp_width, grid, samples, crg_axes, crg_z, z, zx, zy):
    for k in range(x.shape[0]):
        z[k], zx[k], zy[k] = surface(x[k], y[k], cols, ramp_width, grid, samples, crg_axes, crg_z)


def _check_layout(source: str, road: Road) -> None:
    """Bumps of one lateral band must not overlap along x; the road must cover the last one
    and the profile."""
    ramp, b = road.lateral_ramp, road.bumps
    for i, later in enumerate(b):
        for earlier in b[:i]:
            x_overlap = later.x_start < earlier.x_start + earlier.length
            y_overlap = (later.y_min - ramp < earlier.y_max + ramp) and \
                        (earlier.y_min - ramp < later.y_max + ramp)
            if x_overlap and y_overlap:
                raise RoadError(
                    f"{source}: key 'bump[#{later.index}].x_start' = {later.x_start!r}: the bump "
                    f"overlaps bump[#{earlier.index}] (x {earlier.x_start:g}..."
                    f"{earlier.x_start + earlier.length:g} m, same lateral band incl. ramps)")
    need = road.last_feature_end + road.settling_distance
    if need > road.length:
        raise RoadError(f"{source}: key 'road.length' = {road.length!r}: shorter than the end of "
                        f"the last bump or profile plus the settling distance ({need:g} m)")


def _profile_of(p) -> RandomProfile:
    """The :class:`RandomProfile` of a validated ``[profile]`` table."""
    return RandomProfile(gd0=CLASS_GD0[p.class_] if p.gd0 is None else p.gd0,
                         waviness=p.waviness, start=p.start, length=p.length,
                         resolution=p.resolution, taper=p.taper, seed=p.seed,
                         tracks=tuple(p.tracks), coherence=Coherence(p.coherence),
                         label=p.class_ or "", correlation=p.correlation or 0.0)


def road_from_dict(doc: dict, source: str = "<road>") -> Road:
    """Validate a parsed road document (``[road]`` table, ``[[bump]]`` array, optional
    ``[profile]``) into a :class:`Road` (the profile generated here, once).

    Keys, bounds and units: :class:`mbsim.vehicle.schema.RoadFile` (``docs/keys/road.md``).
    """
    source = str(source)
    try:
        f = decode(doc, RoadFile, source)
    except InputError as exc:
        raise RoadError(str(exc)) from None
    bumps = [Bump(x_start=b.x_start, length=b.length, height=b.height, y_min=b.y_min,
                  y_max=b.y_max, index=k + 1) for k, b in enumerate(f.bump)]
    r = f.road
    profile = None if f.profile is None else _profile_of(f.profile)
    road = Road(name=r.name, length=r.length, settling_distance=r.settling_distance,
                lateral_ramp=r.lateral_ramp, bumps=tuple(sorted(bumps, key=lambda u: u.x_start)),
                source=source, settling=None if r.settling is None else Settling(
                    vertical_velocity=r.settling.vertical_velocity,
                    pitch_rate=r.settling.pitch_rate, roll_rate=r.settling.roll_rate,
                    hold=r.settling.hold), profile=profile)
    _check_layout(source, road)
    return road


CRG_RUNOUT = 100.0
"""Road beyond a CRG surface's last cross section (m), where the surface keeps its border value."""


def crg_road(path: str | os.PathLike) -> Road:
    """The road of an OpenCRG file (:mod:`mbsim.vehicle.crg`: the car drives along its reference
    line from the first cross section): no settling distance (a ride ends as the rear axle
    leaves the grid), :data:`CRG_RUNOUT` of road beyond it."""
    grid = read_crg(path)
    return Road(name=Path(path).stem, length=grid.length + CRG_RUNOUT, settling_distance=0.0,
                lateral_ramp=0.1, source=str(path), crg=grid)


def read_road(path: str | os.PathLike) -> Road:
    """Read and validate a road file, TOML or OpenCRG (``.crg``, :func:`crg_road`); raise
    :class:`RoadError` naming the file and key."""
    if Path(path).suffix.lower() == ".crg":
        try:
            return crg_road(path)
        except InputError as exc:
            raise RoadError(str(exc)) from None
    try:
        doc, _ = read_toml(path)
    except InputError as exc:
        raise RoadError(str(exc)) from None
    return road_from_dict(doc, str(path))
