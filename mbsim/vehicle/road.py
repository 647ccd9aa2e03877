"""Road surface: height ``z(x, y)`` and its gradient, from half-cosine bumps on a flat plane.

Frame: the road frame is the global frame of the ride (x forward, y left, z up, ISO 8855); the
vehicle's front axle starts at ``x = 0``. Each bump ``b`` has a C¹ longitudinal profile

    f_b(x) = ½ (1 − cos(2π (x − x_b)/L_b))      for x_b ≤ x ≤ x_b + L_b, else 0,

and a lateral extent ``[y_min, y_max]`` at full height, fading to zero over ``w = lateral_ramp``
outside it with a half-cosine (so the surface is C¹ in y as well):

    g_b(y) = 1 inside, ½ (1 + cos(π s/w)) at distance 0 < s < w outside, 0 beyond,

    z(x, y) = Σ_b h_b f_b(x) g_b(y)   (m).

File format: ``docs/vehicle.md`` (section "Road files"); examples in ``data/roads/``.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from mbsim.kernels.vec3 import JIT

ROAD_KEYS = ("name", "length", "settling_distance", "lateral_ramp")
BUMP_KEYS = ("x_start", "length", "height", "y_min", "y_max")
MIN_APPROACH = 1.0
"""m: the first bump must start at least this far ahead of the front axle's start (flat approach)."""


class RoadError(ValueError):
    """A road file that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class Bump:
    """One half-cosine bump (all lengths in m)."""

    x_start: float
    length: float
    height: float
    y_min: float
    y_max: float


@dataclass(frozen=True)
class Road:
    """A flat road with bumps; evaluation is vectorised over points and bumps.

    Parameters
    ----------
    name : label.
    length : last x of the road (m); the surface is flat beyond the last bump.
    settling_distance : distance the rear axle travels past the last feature before a ride ends (m).
    lateral_ramp : lateral fade-out width of every bump (m, > 0).
    bumps : the bumps, ordered by ``x_start``.
    source : file the road was read from (for messages), or ``""``.
    """

    name: str
    length: float
    settling_distance: float
    lateral_ramp: float
    bumps: tuple[Bump, ...] = ()
    source: str = ""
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


def _number(path, key, value, *, positive=False, nonnegative=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise RoadError(f"{path}: key '{key}' must be a finite number (SI), got {value!r}")
    if positive and not value > 0:
        raise RoadError(f"{path}: key '{key}' must be > 0, got {value!r}")
    if nonnegative and value < 0:
        raise RoadError(f"{path}: key '{key}' must be >= 0, got {value!r}")
    return float(value)


def _unknown(path, where, table, valid):
    extra = sorted(set(table) - set(valid))
    if extra:
        raise RoadError(f"{path}: unknown key '{where}{extra[0]}'; valid keys: {', '.join(valid)}")


def road_from_dict(doc: dict, source: str = "<road>") -> Road:
    """Validate a parsed road document (``[road]`` table plus ``[[bump]]`` array) into a :class:`Road`."""
    _unknown(source, "", doc, ("road", "bump"))
    if "road" not in doc or not isinstance(doc["road"], dict):
        raise RoadError(f"{source}: missing table '[road]'")
    r = doc["road"]
    _unknown(source, "road.", r, ROAD_KEYS)
    for key in ROAD_KEYS:
        if key not in r:
            raise RoadError(f"{source}: missing key 'road.{key}'")
    if not isinstance(r["name"], str):
        raise RoadError(f"{source}: key 'road.name' must be a string, got {r['name']!r}")
    length = _number(source, "road.length", r["length"], positive=True)
    settle = _number(source, "road.settling_distance", r["settling_distance"], nonnegative=True)
    ramp = _number(source, "road.lateral_ramp", r["lateral_ramp"], positive=True)
    raw = doc.get("bump", [])
    if not isinstance(raw, list):
        raise RoadError(f"{source}: key 'bump' must be an array of tables [[bump]]")
    bumps = []
    for i, b in enumerate(raw):
        where = f"bump[{i}]."
        if not isinstance(b, dict):
            raise RoadError(f"{source}: key 'bump[{i}]' must be a table")
        _unknown(source, where, b, BUMP_KEYS)
        for key in BUMP_KEYS:
            if key not in b:
                raise RoadError(f"{source}: missing key '{where}{key}'")
        bump = Bump(x_start=_number(source, where + "x_start", b["x_start"]),
                    length=_number(source, where + "length", b["length"], positive=True),
                    height=_number(source, where + "height", b["height"]),
                    y_min=_number(source, where + "y_min", b["y_min"]),
                    y_max=_number(source, where + "y_max", b["y_max"]))
        if not bump.y_max > bump.y_min:
            raise RoadError(f"{source}: key '{where}y_max' must exceed y_min, got "
                            f"{bump.y_max!r} <= {bump.y_min!r}")
        if bump.x_start < MIN_APPROACH:
            raise RoadError(f"{source}: key '{where}x_start' = {bump.x_start!r}: the flat approach "
                            f"must be at least {MIN_APPROACH} m (the front axle starts at x = 0)")
        bumps.append(bump)
    order = sorted(range(len(bumps)), key=lambda k: bumps[k].x_start)
    for a_pos, a in enumerate(order):
        for b in order[a_pos + 1:]:
            A, B = bumps[a], bumps[b]
            x_overlap = B.x_start < A.x_start + A.length and A.x_start < B.x_start + B.length
            y_overlap = (B.y_min - ramp < A.y_max + ramp) and (A.y_min - ramp < B.y_max + ramp)
            if x_overlap and y_overlap:
                raise RoadError(f"{source}: key 'bump[{b}]' overlaps 'bump[{a}]' "
                                f"(x {B.x_start}..{B.x_start + B.length} m vs "
                                f"{A.x_start}..{A.x_start + A.length} m, same lateral band)")
    road = Road(name=r["name"], length=length, settling_distance=settle, lateral_ramp=ramp,
                bumps=tuple(bumps[k] for k in order), source=source)
    if road.last_feature_end + settle > length:
        raise RoadError(f"{source}: key 'road.length' = {length} m is shorter than the last bump end "
                        f"plus the settling distance ({road.last_feature_end + settle} m)")
    return road


def read_road(path: str | os.PathLike) -> Road:
    """Read and validate a road TOML file; raise :class:`RoadError` naming the file and key."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise RoadError(f"{path}: road file not found") from None
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RoadError(f"{path}: not a readable TOML road file ({exc})") from None
    return road_from_dict(doc, str(path))
