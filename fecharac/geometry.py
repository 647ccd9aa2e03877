"""Bushing geometry: the rubber volume between a rigid inner part and a rigid outer sleeve.

Frames and units
----------------
All coordinates are in metres in the bushing frame: origin at the bushing centre, and for the
cylindrical bushing the axis along ``e_z``. The inner surface is bonded to the fixed inner
part; the outer surface is bonded to the moving outer sleeve, whose rigid motion is taken
about the centre ``c = 0``.

Three kinds exist (resolved once through :data:`GEOMETRY_KINDS`):

- :class:`CylindricalGeometry`: annulus ``a ≤ r ≤ b``, ``−L/2 ≤ z ≤ L/2``.
- :class:`SphericalGeometry`: shell ``a ≤ |X| ≤ b`` between an inner ball and an outer socket.
- :class:`MeshGeometry`: the user's own hexahedral mesh, read from a file
  (:func:`fecharac.mesh.read_mesh`) and placed in the bushing frame by its centre and axes.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class GeometryKind(enum.Enum):
    """The kinds of bushing the FE model knows."""

    CYLINDRICAL = "cylindrical"
    SPHERICAL = "spherical"
    MESH = "mesh"


@dataclass(frozen=True)
class CylindricalGeometry:
    """Rubber annulus of a cylindrical bushing.

    Parameters
    ----------
    inner_radius : ``a``, radius of the bonded inner tube (m).
    outer_radius : ``b > a``, radius of the bonded outer sleeve (m).
    length : ``L``, axial length of the rubber (m); the rubber spans ``−L/2 ≤ z ≤ L/2``.
    """

    inner_radius: float
    outer_radius: float
    length: float

    kind = GeometryKind.CYLINDRICAL

    def __post_init__(self):
        if not 0.0 < self.inner_radius < self.outer_radius:
            raise ValueError(f"need 0 < inner_radius < outer_radius, got "
                             f"{self.inner_radius!r}, {self.outer_radius!r}")
        if not self.length > 0.0:
            raise ValueError(f"need length > 0, got {self.length!r}")

    @property
    def volume(self) -> float:
        """Rubber volume ``π (b² − a²) L`` (m³)."""
        return np.pi * (self.outer_radius**2 - self.inner_radius**2) * self.length


@dataclass(frozen=True)
class SphericalGeometry:
    """Rubber shell of a spherical bushing between an inner ball and an outer socket.

    Parameters
    ----------
    inner_radius : ``a``, radius of the bonded inner ball (m).
    outer_radius : ``b > a``, radius of the bonded outer socket (m).
    """

    inner_radius: float
    outer_radius: float

    kind = GeometryKind.SPHERICAL

    def __post_init__(self):
        if not 0.0 < self.inner_radius < self.outer_radius:
            raise ValueError(f"need 0 < inner_radius < outer_radius, got "
                             f"{self.inner_radius!r}, {self.outer_radius!r}")

    @property
    def volume(self) -> float:
        """Rubber volume ``4π (b³ − a³)/3`` (m³)."""
        return 4.0 * np.pi * (self.outer_radius**3 - self.inner_radius**3) / 3.0


UNITS = {"m": 1.0, "mm": 1e-3}
"""Length units a mesh file may declare → metres per unit."""


@dataclass(frozen=True)
class MeshGeometry:
    """A user mesh of the rubber (a cylindrical bushing's load cases apply).

    Parameters
    ----------
    file : the mesh file (absolute path).
    units : its length unit (``"m"`` or ``"mm"``, :data:`UNITS`).
    inner_set, outer_set : names of the sets bonded to the inner part and to the sleeve.
    centre : origin of the bushing frame in the file's coordinates (file units).
    axis : the bushing frame's z axis in the file's axes (unit vector).
    x_axis : its x axis (unit vector normal to ``axis``).
    """

    file: str
    units: str
    inner_set: str
    outer_set: str
    centre: tuple[float, float, float]
    axis: tuple[float, float, float]
    x_axis: tuple[float, float, float]

    kind = GeometryKind.MESH

    @classmethod
    def placed(cls, file, units, inner_set, outer_set, centre, axis, x_axis=None) -> "MeshGeometry":
        """With ``axis`` normalised and ``x_axis`` made normal to it (default: the file's x axis,
        or its y axis when ``axis`` is along x)."""
        z = np.asarray(axis, dtype=float)
        z = z / np.linalg.norm(z)
        if x_axis is None:
            x_axis = (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0)
        x = np.asarray(x_axis, dtype=float)
        x = x - z * (x @ z)
        x = x / np.linalg.norm(x)
        return cls(str(file), units, inner_set, outer_set, tuple(map(float, centre)),
                   tuple(map(float, z)), tuple(map(float, x)))

    def to_frame(self, points: np.ndarray) -> np.ndarray:
        """Points (n, 3) in the file's coordinates and units → bushing frame, m."""
        z, x = np.asarray(self.axis), np.asarray(self.x_axis)
        rotation = np.stack([x, np.cross(z, x), z])            # rows: the frame's axes
        return UNITS[self.units] * (np.asarray(points, dtype=float) - self.centre) @ rotation.T


Geometry = CylindricalGeometry | SphericalGeometry | MeshGeometry

GEOMETRY_KINDS: dict[str, type] = {
    GeometryKind.CYLINDRICAL.value: CylindricalGeometry,
    GeometryKind.SPHERICAL.value: SphericalGeometry,
    GeometryKind.MESH.value: MeshGeometry,
}
"""Registry: the ``geometry.kind`` name in a bushing file → geometry class."""
