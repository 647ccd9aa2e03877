"""Bushing geometry: the rubber volume between a rigid inner part and a rigid outer sleeve.

Frames and units
----------------
All coordinates are in metres in the bushing frame: origin at the bushing centre, and for the
cylindrical bushing the axis along ``e_z``. The inner surface is bonded to the fixed inner
part; the outer surface is bonded to the moving outer sleeve, whose rigid motion is taken
about the centre ``c = 0``.

Three kinds exist (resolved once through :data:`GEOMETRY_KINDS`):

- :class:`CylindricalGeometry`: annulus ``a ≤ r ≤ b``, ``−L/2 ≤ z ≤ L/2``, optionally with
  rigid intermediate sleeves (:class:`Sleeve`), kidney voids through the length
  (:class:`Void`) and an inner part whose bonded length differs from the outer sleeve's.
- :class:`SphericalGeometry`: shell ``a ≤ |X| ≤ b`` between an inner ball and an outer socket.
- :class:`MeshGeometry`: the user's own hexahedral mesh, read from a file
  (:func:`fecharac.mesh.read_mesh`) and placed in the bushing frame by its centre and axes.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from fecharac.fillets import corner_integral, corners, fillet_problem


class GeometryKind(enum.Enum):
    """The kinds of bushing the FE model knows."""

    CYLINDRICAL = "cylindrical"
    SPHERICAL = "spherical"
    MESH = "mesh"


@dataclass(frozen=True)
class Sleeve:
    """A rigid intermediate sleeve, bonded to the rubber on both faces.

    Parameters
    ----------
    inner_radius, outer_radius : radii of its inner and outer bonded faces (m), ``s_i < s_o``.
    """

    inner_radius: float
    outer_radius: float


@dataclass(frozen=True)
class Void:
    """A void through the rubber's full length: ``r_i < r < r_o``, ``|θ − direction| < span/2``.

    Parameters
    ----------
    inner_radius, outer_radius : its radial extent (m).
    span : its angular width (rad).
    direction : angle of its centre line about the axis, from the bushing's x axis (rad).
    mirrored : True for a second void at ``direction + π`` (a pair of kidneys).
    fillet : radius of the rounded corners of its ends (m), where the end faces meet the
        inner and outer arcs (:mod:`fecharac.fillets`); 0 = straight ends, sharp corners.
    """

    inner_radius: float
    outer_radius: float
    span: float
    direction: float
    mirrored: bool = True
    fillet: float = 0.0

    def angular_ranges(self) -> tuple[tuple[float, float], ...]:
        """``(start, end)`` angles (rad) of each void of the pair, ``start`` in ``[0, 2π)``."""
        centres = (self.direction, self.direction + np.pi) if self.mirrored else (self.direction,)
        return tuple(((c - 0.5 * self.span) % (2.0 * np.pi),
                      (c - 0.5 * self.span) % (2.0 * np.pi) + self.span) for c in centres)


@dataclass(frozen=True)
class CylindricalGeometry:
    """Rubber annulus of a cylindrical bushing.

    Parameters
    ----------
    inner_radius : ``a``, radius of the bonded inner tube (m).
    outer_radius : ``b > a``, radius of the bonded outer sleeve (m).
    length : ``L``, bonded length of the outer sleeve (m); the rubber spans ``−L/2 ≤ z ≤ L/2``
        there.
    sleeves : rigid intermediate sleeves, by increasing radius, strictly inside ``(a, b)`` and
        apart; the rubber is then layers ``a → s₁ᵢ``, ``s₁ₒ → s₂ᵢ``, …, ``→ b``.
    voids : voids through the full length, each inside one rubber layer, apart from each other.
    inner_length : bonded length of the inner tube (m), None = ``length``. The rubber's end
        faces taper linearly in ``r`` between the two: half-length
        ``h(r) = [L_i + (L − L_i)(r − a)/(b − a)]/2``.
    """

    inner_radius: float
    outer_radius: float
    length: float
    sleeves: tuple[Sleeve, ...] = ()
    voids: tuple[Void, ...] = ()
    inner_length: float | None = None

    kind = GeometryKind.CYLINDRICAL

    def __post_init__(self):
        if not 0.0 < self.inner_radius < self.outer_radius:
            raise ValueError(f"need 0 < inner_radius < outer_radius, got "
                             f"{self.inner_radius!r}, {self.outer_radius!r}")
        if not self.length > 0.0:
            raise ValueError(f"need length > 0, got {self.length!r}")
        if self.inner_length is not None and not self.inner_length > 0.0:
            raise ValueError(f"need inner_length > 0, got {self.inner_length!r}")
        problem = layout_problem(self.inner_radius, self.outer_radius, self.sleeves, self.voids)
        if problem is not None:
            raise ValueError(problem[1])

    @property
    def layers(self) -> tuple[tuple[float, float], ...]:
        """``(r_from, r_to)`` of each rubber layer between two members (m), inside out."""
        return rubber_layers(self.inner_radius, self.outer_radius, self.sleeves)

    def half_length(self, r):
        """Half the rubber's axial extent at radius ``r`` (m), ``h(r)`` above."""
        inner = self.length if self.inner_length is None else self.inner_length
        fraction = (np.asarray(r) - self.inner_radius) / (self.outer_radius - self.inner_radius)
        return 0.5 * (inner + (self.length - inner) * fraction)

    @property
    def volume(self) -> float:
        """Rubber volume ``∫ 2h(r) dA`` over the layers, less the voids' (m³); a void's
        rounded corners give back the rubber of :func:`fecharac.fillets.corner_integral`."""
        inner = self.length if self.inner_length is None else self.inner_length
        slope = (self.length - inner) / (self.outer_radius - self.inner_radius)
        c0 = inner - slope * self.inner_radius           # 2 h(r) = c0 + slope r

        def annulus(r0, r1, angle):          # ∫ 2 h(r) r dr · angle
            return angle * (c0 * (r1**2 - r0**2) / 2.0 + slope * (r1**3 - r0**3) / 3.0)
        total = sum(annulus(r0, r1, 2.0 * np.pi) for r0, r1 in self.layers)
        total -= sum(annulus(v.inner_radius, v.outer_radius, v.span) *
                     (2 if v.mirrored else 1) for v in self.voids)
        return total + sum(corner_integral(c, c0, slope) for v in self.voids for c in corners(v))


def rubber_layers(a: float, b: float, sleeves: tuple[Sleeve, ...]) -> tuple[tuple[float, float], ...]:
    """``(r_from, r_to)`` (m) of the rubber layers between the inner tube (radius ``a``), the
    sleeves and the outer sleeve (radius ``b``)."""
    radii = [a] + [r for s in sleeves for r in (s.inner_radius, s.outer_radius)] + [b]
    return tuple(zip(radii[::2], radii[1::2]))


def layout_problem(a: float, b: float, sleeves: tuple[Sleeve, ...],
                   voids: tuple[Void, ...]) -> tuple[str, str] | None:
    """The first inconsistency of sleeves and voids between radii ``a < b`` (m) as
    ``(key, reason)``, or None.

    ``key`` is ``sleeve`` or ``void`` (the bushing file's ``[[geometry.sleeve]]`` and
    ``[[geometry.void]]`` arrays), the reason names the item (#k, 1-based) and its values.
    """
    last = a
    for k, s in enumerate(sleeves, start=1):
        if not s.inner_radius < s.outer_radius:
            return "sleeve", (f"sleeve #{k}: inner_radius {s.inner_radius!r} must be less than "
                              f"its outer_radius {s.outer_radius!r}")
        if not last < s.inner_radius:
            what = "the inner tube's radius" if k == 1 else f"sleeve #{k - 1}'s outer_radius"
            return "sleeve", (f"sleeve #{k}: inner_radius {s.inner_radius!r} must exceed {what} "
                              f"{last!r} (sleeves by increasing radius, not touching)")
        last = s.outer_radius
    if sleeves and not last < b:
        return "sleeve", (f"sleeve #{len(sleeves)}: outer_radius {last!r} must be less than "
                          f"the outer sleeve's radius {b!r}")
    layers = rubber_layers(a, b, sleeves)
    for k, v in enumerate(voids, start=1):
        if not v.inner_radius < v.outer_radius:
            return "void", (f"void #{k}: inner_radius {v.inner_radius!r} must be less than its "
                            f"outer_radius {v.outer_radius!r}")
        if not any(r0 <= v.inner_radius and v.outer_radius <= r1 for r0, r1 in layers):
            return "void", (f"void #{k}: radii {v.inner_radius!r}..{v.outer_radius!r} must lie "
                            f"inside one rubber layer {_ranges(layers)} (not across a sleeve, "
                            f"not outside the rubber)")
        if not 0.0 < v.span < (np.pi if v.mirrored else 2.0 * np.pi):
            return "void", (f"void #{k}: span {v.span!r} rad must be positive and less than "
                            f"{'π (a mirrored pair)' if v.mirrored else '2π'}")
        layer = next((r0, r1) for r0, r1 in layers if r0 <= v.inner_radius and v.outer_radius <= r1)
        problem = fillet_problem(v, layer)
        if problem is not None:
            return "void", f"void #{k}: {problem}"
        for j, w in enumerate(voids[:k - 1], start=1):
            radial = v.inner_radius < w.outer_radius and w.inner_radius < v.outer_radius
            if radial and _arcs_overlap(v.angular_ranges(), w.angular_ranges()):
                return "void", f"void #{k} overlaps void #{j}"
    return None


def _ranges(layers) -> str:
    return ", ".join(f"{r0!r}..{r1!r}" for r0, r1 in layers)


def _arcs_overlap(first, second) -> bool:
    """Whether any arc ``(start, end)`` (rad) of ``first`` overlaps one of ``second``."""
    two_pi = 2.0 * np.pi
    for s0, e0 in first:
        for s1, e1 in second:
            for shift in (-two_pi, 0.0, two_pi):
                if s0 < e1 + shift and s1 + shift < e0:
                    return True
    return False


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
