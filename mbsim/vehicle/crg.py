r"""OpenCRG road surfaces: a ``.crg`` file as an elevation grid for the compiled tyre/road
kernel, and any of the project's roads written as ``.crg`` (ASAM OpenCRG, through ``pycrg``,
the Python bindings of the OpenCRG C library).

Frames and units
----------------
A CRG surface is given in the road's curvilinear coordinates: ``u`` along its reference line
and ``v`` across it (positive to the left), both in m, with elevations in m on a grid of
``nu`` cross sections ``du`` apart by ``nv`` long sections at the lateral positions ``v_j``.
The car drives along the reference line: the ride's global frame (x forward, y left, z up) maps
onto it by ``x = u − u_0`` (the front axle starts over the first cross section) and ``y = v``.
The reference line's heading and curvature are therefore not driven (a ride goes straight);
its slope and banking are kept, in the absolute elevation the OpenCRG library evaluates,
``z + z_ref(u) + bank(u) v`` (:attr:`pycrg.CrgGrid.elevation`).

Evaluation (:func:`grid_surface`) is bilinear in ``(u, v)`` inside each grid cell, as OpenCRG
evaluates, with OpenCRG's default border mode outside the grid: the value at the nearest border
is kept (so the gradient across a border is zero). The gradient is that of the bilinear patch
(continuous along the cell's edges, not across them).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bushride.atomic import atomic_path
from bushride.schema import InputError
from mbsim.kernels.compiled import entry, inner

NO_GRID = (np.zeros(2), np.zeros((0, 0)))
"""The packed empty grid (:meth:`ElevationGrid.packed`) of a road without a CRG surface."""
CRG_FORMAT = "KDBI"
"""Written format: double-precision binary, so that a written road reads back to round-off."""


class CrgError(InputError):
    """A ``.crg`` file that cannot be used (the message names the file and the reason)."""


@dataclass(frozen=True)
class ElevationGrid:
    """Road elevations on a grid in the ride frame (module docstring).

    Parameters
    ----------
    x0 : x of the first cross section (m).
    dx : spacing of the cross sections (m, > 0).
    y : lateral positions of the long sections (m), strictly increasing, (nv,).
    z : elevations (m), (nu, nv), finite.
    source : file the grid was read from (for messages), or ``""``.
    """

    x0: float
    dx: float
    y: np.ndarray
    z: np.ndarray
    source: str = ""
    length: float = field(init=False)
    """x of the last cross section (m)."""

    def __post_init__(self):
        y = np.ascontiguousarray(self.y, dtype=float)
        z = np.ascontiguousarray(self.z, dtype=float)
        where = self.source or "elevation grid"
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 2 or y.shape != (z.shape[1],):
            raise CrgError(f"{where}: need at least 2 x 2 elevations and one lateral position "
                           f"per long section, got z {z.shape} and v {y.shape}")
        if not (np.isfinite(self.dx) and self.dx > 0.0) or np.any(np.diff(y) <= 0.0):
            raise CrgError(f"{where}: the cross sections need a positive spacing and the long "
                           f"sections strictly increasing lateral positions")
        if not np.all(np.isfinite(z)):
            i, j = np.argwhere(~np.isfinite(z))[0]
            raise CrgError(f"{where}: elevation at cross section {i}, long section {j} is "
                           f"{float(z[i, j])!r} (every grid value must be finite)")
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "length", float(self.x0 + (z.shape[0] - 1) * self.dx))

    def packed(self) -> tuple[np.ndarray, np.ndarray]:
        """``(axes, z)`` for the compiled kernels (:func:`crg_surface`): ``axes = (x0, dx, y…)``."""
        return np.concatenate([[self.x0, self.dx], self.y]), self.z

    def height_and_gradient(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``z``, ``∂z/∂x`` and ``∂z/∂y`` at the points (x, y) (any equal shapes; m, –, –)."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        xf, yf = np.ascontiguousarray(x).reshape(-1), np.ascontiguousarray(y).reshape(-1)
        z, zx, zy = np.empty_like(xf), np.empty_like(xf), np.empty_like(xf)
        _grid_points(xf, yf, self.x0, self.dx, self.y, self.z, z, zx, zy)
        return z.reshape(x.shape), zx.reshape(x.shape), zy.reshape(x.shape)


@inner(inline="always")
def grid_surface(x, y, x0, dx, ys, zs):
    """``(z, ∂z/∂x, ∂z/∂y)`` at one point of the grid ``zs`` (nu, nv) with cross sections at
    ``x0 + i dx`` and long sections at ``ys`` (compiled, callable from other kernels): bilinear
    inside, the border value kept outside (module docstring)."""
    nu, nv = zs.shape
    s = (x - x0) / dx
    inside_x = 0.0 <= s <= nu - 1.0
    s = min(max(s, 0.0), nu - 1.0)
    i = min(int(s), nu - 2)
    t = s - i
    inside_y = ys[0] <= y <= ys[nv - 1]
    yc = min(max(y, ys[0]), ys[nv - 1])
    j = min(max(np.searchsorted(ys, yc, side="right") - 1, 0), nv - 2)
    width = ys[j + 1] - ys[j]
    w = (yc - ys[j]) / width
    z00, z10, z01, z11 = zs[i, j], zs[i + 1, j], zs[i, j + 1], zs[i + 1, j + 1]
    z = (1.0 - t) * (1.0 - w) * z00 + t * (1.0 - w) * z10 + (1.0 - t) * w * z01 + t * w * z11
    zx = ((1.0 - w) * (z10 - z00) + w * (z11 - z01)) / dx if inside_x else 0.0
    zy = ((1.0 - t) * (z01 - z00) + t * (z11 - z10)) / width if inside_y else 0.0
    return z, zx, zy


@inner(inline="always")
def crg_surface(x, y, axes, zs):
    """:func:`grid_surface` of the packed grid ``axes = (x0, dx, y_0 … y_nv−1)``, ``zs``
    (:meth:`ElevationGrid.packed`); zero for the empty grid of a road without one."""
    if zs.shape[0] == 0:
        return 0.0, 0.0, 0.0
    return grid_surface(x, y, axes[0], axes[1], axes[2:], zs)


@entry("void(f8[::1], f8[::1], f8, f8, f8[::1], f8[:, ::1], f8[::1], f8[::1], f8[::1])")
def _grid_points(x, y, x0, dx, ys, zs, z, zx, zy):
    for k in range(x.shape[0]):
        z[k], zx[k], zy[k] = grid_surface(x[k], y[k], x0, dx, ys, zs)


def _pycrg():
    import pycrg
    pycrg.set_message_level(pycrg.MSG_LEVEL_WARN)     # the library's notices are not ours to print
    return pycrg


def read_crg(path: str | os.PathLike) -> ElevationGrid:
    """The surface of the ``.crg`` file ``path`` as an :class:`ElevationGrid` (module docstring:
    ``x = u − u_0``, ``y = v``, absolute elevations, the file's modifiers applied as OpenCRG
    applies them); a file OpenCRG cannot load or check is a :class:`CrgError`."""
    pycrg = _pycrg()
    source = str(path)
    if not Path(path).is_file():
        raise CrgError(f"{source}: no such road file")
    try:
        with pycrg.DataSet.open(path, check=True) as dataset:
            grid = dataset.grid()
    except pycrg.OpenCRGError as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise CrgError(f"{source}: not a usable OpenCRG file ({reason})") from None
    return ElevationGrid(x0=0.0, dx=float(grid.u[1] - grid.u[0]), y=grid.v, z=grid.elevation,
                         source=source)


def sample_road(height, length: float, width: float, du: float, dv: float,
                source: str = "") -> ElevationGrid:
    """The surface ``height(x, y)`` (a road's vectorised height function, m) sampled on a grid
    from ``x = 0`` to ``length`` (m) every ``du`` and across ``[−width/2, width/2]`` every
    ``dv`` (m; the last section of each range is at its end)."""
    nu = int(np.ceil(length / du - 1e-9)) + 1
    nv = int(np.ceil(width / dv - 1e-9)) + 1
    x = np.linspace(0.0, (nu - 1) * du, nu)
    y = np.linspace(-0.5 * width, 0.5 * width, nv)
    return ElevationGrid(x0=0.0, dx=float(du), y=y, z=height(x[:, None], y[None, :]), source=source)


def write_crg(grid: ElevationGrid, path: str | os.PathLike, comment: str = "") -> Path:
    """Write ``grid`` as an OpenCRG file (straight reference line along x from the origin, no
    modifiers, :data:`CRG_FORMAT`), atomically; return the path."""
    pycrg = _pycrg()
    with atomic_path(path) as tmp:
        pycrg.write(tmp, grid.z, grid.dx, grid.y, 0.0, u0=grid.x0, fmt=CRG_FORMAT, mods={},
                    comment=comment or "road surface written by mbsim")
    return Path(path)


def plot_grid(path: str | os.PathLike, grid: ElevationGrid, tracks=(-0.74, 0.74)) -> Path:
    """PNG of the surface: elevation map (mm) over x and y, and the long sections along the
    wheel tracks ``tracks`` (m), written atomically."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(9.0, 5.5), layout="constrained")
    top, side = fig.subplots(2, 1, sharex=True, height_ratios=(1.2, 1.0))
    x = grid.x0 + grid.dx * np.arange(grid.z.shape[0])
    image = top.pcolormesh(x, grid.y, 1e3 * grid.z.T, shading="auto", cmap="viridis")
    fig.colorbar(image, ax=top, label="elevation (mm)")
    top.set_ylabel("y (m)")
    top.set_title(f"road surface{': ' + Path(grid.source).name if grid.source else ''}")
    for y in tracks:
        top.axhline(y, color="w", lw=0.8, ls="--")
        side.plot(x, 1e3 * grid.height_and_gradient(x, np.full_like(x, y))[0], lw=0.9,
                  label=f"track y = {y:+.2f} m")
    side.set_xlabel("x (m)")
    side.set_ylabel("elevation (mm)")
    side.legend(loc="upper right")
    side.grid(True, lw=0.3)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    return Path(path)
