"""Road surface: height ``z(x, y)`` and its gradient, from half-cosine bumps on a flat plane.

Frame: the road frame is the global frame of the ride (x forward, y left, z up, ISO 8855); the
vehicle's front axle starts at ``x = 0``. Each bump ``b`` has a C¹ longitudinal profile

    f_b(x) = ½ (1 − cos(2π (x − x_b)/L_b))      for x_b ≤ x ≤ x_b + L_b, else 0,

and a lateral extent ``[y_min, y_max]`` at full height, fading to zero over ``w = lateral_ramp``
outside it with a half-cosine (so the surface is C¹ in y as well):

    g_b(y) = 1 inside, ½ (1 + cos(π s/w)) at distance 0 < s < w outside, 0 beyond,

    z(x, y) = Σ_b h_b f_b(x) g_b(y)   (m).

File format: ``docs/vehicle.md`` (section "Road files") and the key table ``docs/keys/road.md``
(schema :class:`mbsim.vehicle.schema.RoadFile`); examples in ``data/roads/``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from bushride.schema import InputError, decode, read_toml
from mbsim.kernels.vec3 import JIT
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
    """

    name: str
    length: float
    settling_distance: float
    lateral_ramp: float
    bumps: tuple[Bump, ...] = ()
    source: str = ""
    settling: Settling | None = None
    bump_table: np.ndarray = field(init=False, repr=False, compare=False)
    """The bumps packed for the compiled kernels (:func:`surface`): one row
    ``(x_start, length, height, y_min, y_max)`` per bump (m), (n_bumps, 5)."""

    @property
    def last_feature_end(self) -> float:
        """x where the last bump ends (m); 0 for a road without bumps."""
        return max((b.x_start + b.length for b in self.bumps), default=0.0)

    def ride_end(self, wheelbase: float) -> float:
        """Front-axle x at which a ride ends: the rear axle ``settling_distance`` past the last feature."""
        return self.last_feature_end + wheelbase + self.settling_distance

    def __post_init__(self):
        b = self.bumps
        cols = np.array([[u.x_start, u.length, u.height, u.y_min, u.y_max] for u in b]).reshape(-1, 5)
        object.__setattr__(self, "bump_table", cols)

    def height_and_gradient(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``z``, ``∂z/∂x`` and ``∂z/∂y`` at the points (x, y) (any equal shapes; m, –, –)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        xf, yf = np.ascontiguousarray(x).reshape(-1), np.ascontiguousarray(y).reshape(-1)
        z, zx, zy = np.empty_like(xf), np.empty_like(xf), np.empty_like(xf)
        _surface_points(xf, yf, self.bump_table, self.lateral_ramp, z, zx, zy)
        return z.reshape(x.shape), zx.reshape(x.shape), zy.reshape(x.shape)

    def height(self, x, y) -> np.ndarray:
        """Road height ``z(x, y)`` (m)."""
        return self.height_and_gradient(x, y)[0]


@njit(**JIT)
def surface(x, y, cols, ramp_width):
    """``(z, ∂z/∂x, ∂z/∂y)`` at one point (compiled, callable from other kernels): the module
    docstring's sum over the bumps ``cols`` (rows ``x_b, L_b, h_b, y_min, y_max``) with lateral
    fade-out width ``w = ramp_width``; with ``s`` the distance outside the band,
    ``∂g/∂y = −(π/2w) sin(π s/w) ∂s/∂y`` for ``0 < s < w``."""
    z = zx = zy = 0.0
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


@njit(**JIT)
def _surface_points(x, y, cols, ramp_width, z, zx, zy):
    for k in range(x.shape[0]):
        z[k], zx[k], zy[k] = surface(x[k], y[k], cols, ramp_width)


def _check_layout(source: str, road: Road) -> None:
    """Bumps of one lateral band must not overlap along x; the road must cover the last one."""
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
        raise RoadError(f"{source}: key 'road.length' = {road.length!r}: shorter than the last "
                        f"bump's end plus the settling distance ({need:g} m)")


def road_from_dict(doc: dict, source: str = "<road>") -> Road:
    """Validate a parsed road document (``[road]`` table plus ``[[bump]]`` array) into a :class:`Road`.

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
    road = Road(name=r.name, length=r.length, settling_distance=r.settling_distance,
                lateral_ramp=r.lateral_ramp, bumps=tuple(sorted(bumps, key=lambda u: u.x_start)),
                source=source, settling=None if r.settling is None else Settling(
                    vertical_velocity=r.settling.vertical_velocity,
                    pitch_rate=r.settling.pitch_rate, roll_rate=r.settling.roll_rate,
                    hold=r.settling.hold))
    _check_layout(source, road)
    return road


def read_road(path: str | os.PathLike) -> Road:
    """Read and validate a road TOML file; raise :class:`RoadError` naming the file and key."""
    try:
        doc, _ = read_toml(path)
    except InputError as exc:
        raise RoadError(str(exc)) from None
    return road_from_dict(doc, str(path))
