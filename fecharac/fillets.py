r"""Rounded void ends (fillets): the fillet circles of a void's corners, the node map that puts
the structured mesh's void boundary on them, and the rubber they add.

Cross-section (bushing frame, normal to ``e_z``, m): a :class:`fecharac.geometry.Void` is the
annular sector ``r_i < r < r_o``, ``|θ − direction| < span/2`` (and its mirror). Each kidney
has four corners where an end face (the ray ``θ = θ_c``, ``θ_c`` the start or the end of the
span) meets an arc (``r = R``, ``R = r_i`` or ``r_o``). A fillet of radius ``f`` rounds each
corner by the circle tangent to both. In the corner's frame, turned by ``θ_c`` and mirrored
so that the void lies at ``y > 0`` next to the end face, the circle's centre is

.. math::

    c = (x_c, f), \qquad |c| = R − κ f, \qquad x_c = \sqrt{|c|^2 − f^2},

with ``κ = +1`` at the outer arc (the void is ``r < R`` there) and ``κ = −1`` at the inner
arc. It touches the end face at ``T₁ = (x_c, 0)`` and the arc at ``T₂ = R c/|c|``, at the
angle ``α = atan2(f, x_c)`` from the end face. The rubber gains the corner region between the
sharp corner ``K = (R, 0)`` and the fillet arc ``T₁T₂``.

Node map (the mesh stays structured, same topology as with straight ends): the grid of
:mod:`fecharac.mesh` (grid lines at the void's radii and angular edges, the void's cells left
out) is built as for straight ends, then every node of the void's boundary between ``T₁`` and
``T₂`` (on the end face between the radii ``x_c`` and ``R``, or on the arc within ``α`` of the
end face, the corner ``K`` included) is moved along the line from ``c`` onto the fillet
circle, ``P ↦ c + f (P − c)/|P − c|``. The projection from ``c`` keeps the nodes' order along
the outline (the corner region is star-shaped about ``c``), moves nodes only into the void, so
that the rubber cells next to them grow and none turns over, and moves nothing else; the
Jacobians are checked as for every mesh (:func:`fecharac.mesh.check_jacobians`). The
outline is then the polygon through nodes on the exact rounded outline: its error falls as the
grid is refined (second order once the fillet holds several nodes; with a grid coarser than
``f`` only the corner node moves). With tapered ends a moved node's ``z`` is scaled to the
rubber's half-length at its new radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

QUADRATURE_POINTS = 24
"""Gauss–Legendre points of :func:`corner_integral` (on ``φ = α t²``, smooth in ``t``)."""


@dataclass(frozen=True)
class Corner:
    """One rounded corner of a void: end face at ``angle`` (rad), arc of radius ``radius``
    (m), ``side`` = +1 if the void lies at angles above ``angle`` (the start of its span), −1
    below (its end); ``outer`` True at the void's outer arc; fillet radius ``fillet`` (m)."""

    angle: float
    radius: float
    side: int
    outer: bool
    fillet: float

    @property
    def centre_distance(self) -> float:
        """``|c| = R − κ f`` (m)."""
        return self.radius - self.fillet if self.outer else self.radius + self.fillet

    @property
    def tangent_radius(self) -> float:
        """``x_c``, the radius where the fillet touches the end face (m)."""
        return math.sqrt(self.centre_distance ** 2 - self.fillet ** 2)

    @property
    def tangent_angle(self) -> float:
        """``α = atan2(f, x_c)``, where the fillet touches the arc, from the end face (rad)."""
        return math.atan2(self.fillet, self.tangent_radius)

    def to_local(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bushing-frame ``x, y`` → the corner's frame (end face along +x, void at y > 0)."""
        cos, sin = math.cos(self.angle), math.sin(self.angle)
        return x * cos + y * sin, self.side * (-x * sin + y * cos)

    def to_frame(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The inverse of :meth:`to_local`."""
        cos, sin = math.cos(self.angle), math.sin(self.angle)
        v = self.side * v
        return u * cos - v * sin, u * sin + v * cos


def corners(void) -> tuple[Corner, ...]:
    """The rounded corners of a :class:`fecharac.geometry.Void` (none if ``fillet`` is 0)."""
    if void.fillet == 0.0:
        return ()
    return tuple(Corner(angle, radius, side, outer, void.fillet)
                 for start, end in void.angular_ranges()
                 for angle, side in ((start, 1), (end, -1))
                 for radius, outer in ((void.inner_radius, False), (void.outer_radius, True)))


def fillet_problem(void, layer: tuple[float, float]) -> str | None:
    """Why ``void``'s fillet cannot be meshed in its rubber layer ``(r0, r1)`` (m), or None:
    it must be at most half the void's radial thickness (the two fillets of an end face then
    meet at most at its middle), the fillets of an arc's two ends must not overlap
    (``2α ≤ span``, tightest at the inner arc), and a rounded void must not touch a bonded
    member (its corners there are bonded, not free)."""
    f, thickness = void.fillet, void.outer_radius - void.inner_radius
    if f == 0.0:
        return None
    if f > 0.5 * thickness * (1.0 + 1e-12):            # the bound itself, to round-off
        return (f"fillet {f!r} m must be at most half the void's radial thickness "
                f"(outer_radius - inner_radius)/2 = {0.5 * thickness:.6g} m")
    widest = max(c.tangent_angle for c in corners(void))
    if 2.0 * widest > void.span:
        return (f"fillet {f!r} m is too large for the span {void.span!r} rad: the fillets at the "
                f"two ends of an arc take {2.0 * widest:.6g} rad")
    if void.inner_radius <= layer[0] or void.outer_radius >= layer[1]:
        return (f"fillet {f!r} m: a rounded void must not touch a bonded member (radii "
                f"{void.inner_radius!r}..{void.outer_radius!r} in the layer "
                f"{layer[0]!r}..{layer[1]!r})")
    return None


def round_void_ends(voids, p: np.ndarray, tolerance: float = 1e-9) -> np.ndarray:
    """Node coordinates ``p`` (3, n) (m) with the void boundary nodes of every rounded corner
    moved onto its fillet circle (module docstring); ``z`` unchanged (the caller rescales it for
    a taper). A node counts as on the boundary within ``tolerance`` × the corner's radius."""
    p = np.array(p, dtype=float)
    for corner in (c for v in voids for c in corners(v)):
        u, v = corner.to_local(p[0], p[1])
        R, x_c, f = corner.radius, corner.tangent_radius, corner.fillet
        tol = tolerance * R
        low, high = min(x_c, R), max(x_c, R)
        on_face = (np.abs(v) <= tol) & (u >= low - tol) & (u <= high + tol)
        angle = np.arctan2(v, u)
        on_arc = ((np.abs(np.hypot(u, v) - R) <= tol) & (angle >= -tolerance)
                  & (angle <= corner.tangent_angle + tolerance))
        moved = on_face | on_arc
        du, dv = u[moved] - x_c, v[moved] - f
        scale = f / np.hypot(du, dv)
        p[0, moved], p[1, moved] = corner.to_frame(x_c + du * scale, f + dv * scale)
    return p


def corner_integral(corner: Corner, c0: float, c1: float) -> float:
    r"""``∫ (c0 + c1 r) dA`` over the rubber the fillet adds at ``corner`` (between the sharp
    corner and the fillet arc): with ``c0 = 1, c1 = 0`` its area (m²), with ``2h(r) = c0 + c1
    r`` its volume (m³).

    In polar coordinates about the axis, the ray at angle ``φ ∈ [0, α]`` from the end face
    crosses the fillet circle at ``r_f(φ) = u·c ± \sqrt{f² − |c|² \sin²(α − φ)}`` (``+`` at
    the outer arc, the region is ``r_f < r < R``; ``−`` at the inner one, ``R < r < r_f``),
    ``u·c = |c| cos(α − φ)``; the radial integral is exact and the angular one Gauss–Legendre
    on ``φ = α t²`` (the root behaves as ``√φ`` at ``φ = 0``, smooth in ``t``).
    """
    t, w = np.polynomial.legendre.leggauss(QUADRATURE_POINTS)
    t, w = 0.5 * (t + 1.0), 0.5 * w
    alpha, d = corner.tangent_angle, corner.centre_distance
    phi = alpha * t ** 2
    root = np.sqrt(np.maximum(corner.fillet ** 2 - (d * np.sin(alpha - phi)) ** 2, 0.0))
    r_f = d * np.cos(alpha - phi) + (root if corner.outer else -root)
    lo, hi = (r_f, corner.radius) if corner.outer else (corner.radius, r_f)
    radial = c0 * (hi ** 2 - lo ** 2) / 2.0 + c1 * (hi ** 3 - lo ** 3) / 3.0
    return float(np.sum(w * radial * 2.0 * alpha * t))
