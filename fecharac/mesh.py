"""Structured hexahedral meshes of the bushing rubber, generated in code as skfem ``MeshHex``.

Cylindrical annulus
    ``radial × circumferential × axial`` trilinear hexahedra on the cylindrical grid
    ``r_i = a + (b − a) i / n_r``, ``θ_j = 2π j / n_θ``, ``z_k = −L/2 + L g(k / n_z)`` with
    ``g`` the axial grading :func:`graded` (``g(ξ) = ξ`` uniform; the bushing files' default
    mesh is 10 × 26 × 9 = 2340 graded with β = 0.8, :data:`fecharac.config.DEFAULT_MESH`).

    With intermediate sleeves each rubber layer between two members is meshed through its
    thickness by its own nodes (the layers share none); with voids the grid has radial lines at
    the voids' radii and circumferential lines at their angular edges, and the cells inside a
    void are left out (with nodes no cell uses); rounded void ends (``fillet``) move the void's
    boundary nodes near its corners onto the fillet circles (:mod:`fecharac.fillets`). Every layer gets ``radial`` elements through
    its thickness; a layer cut by void radii into parts (ligaments) gives a part of thickness
    ``h`` of the layer's ``H`` ``max(MIN_SEGMENT, round(radial · h / H))`` elements, and an
    angular segment between void edges of angle ``Δθ`` gets
    ``max(1, round(circumferential · Δθ/2π))`` (so the totals can differ from the stated counts
    by rounding). Node angles then start at
    the first void edge. An inner part shorter or longer than the outer sleeve tapers the
    rubber's end faces: ``z_k = h(r) (2k/n_z − 1)`` with ``h(r)`` the half-length linear in
    ``r`` (:meth:`fecharac.geometry.CylindricalGeometry.half_length`).

Spherical shell (cubed sphere)
    The six faces of a cube, each split into ``m × m`` patches with ``m = circumferential / 4``
    (so that a great circle is cut into ``circumferential`` elements), are projected
    equiangularly onto spheres ``r_i = a + (b − a) i / n_r``. Mesh keys: ``radial`` (layers
    through the thickness, ≥ 1) and ``circumferential`` (elements around a great circle, a
    multiple of 4, ≥ 4); ``axial`` does not apply. ``6 m² n_r`` hexahedra.

Node sets ``inner`` (bonded to the fixed inner part, ``r = a``) and ``outer`` (bonded to the moving
sleeve, ``r = b``) are returned with the mesh, and for each intermediate sleeve the nodes of
both its bonded faces (``sleeves``). Every element is ordered so that its Jacobian is
positive; :func:`check_jacobians` verifies it at the vertices and the 2×2×2 Gauss points.

Orientation convention: the Jacobian is ``det(∂X/∂ξ)`` with ``ξ`` the vertex coordinates of
skfem's ``MeshHex`` (vertex ``k`` at ``MeshHex().doflocs[:, k]``), the ordering skfem's own
meshes and its VTK export use. skfem's ``ElementHex1`` works on the point-reflected reference
cube ``ξ' = 1 − ξ``, so ``mapping().detDF`` returns ``−det(∂X/∂ξ)`` (negative on a valid
mesh; integration uses its absolute value).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from skfem import ElementHex1, MeshHex
from skfem.quadrature import get_quadrature

from fecharac.fillets import round_void_ends
from fecharac.geometry import CylindricalGeometry, Geometry, SphericalGeometry
from fecharac.void_closure import VoidOutline

INTORDER = 3
"""Quadrature order of the hexahedra: 2-point Gauss per direction (2 × 2 × 2 = 8 points)."""

MIN_SEGMENT = 2
"""Fewest elements across a radial segment of a layer that a void's radii cut (a ligament)."""

# skfem's local vertex order of MeshHex: reference coordinates (ξ, η, ζ) ∈ {0, 1}³ per vertex.
_LOCAL = MeshHex().doflocs.T.astype(int)


class MeshError(ValueError):
    """A mesh that cannot be used (too coarse, inverted elements)."""


@dataclass(frozen=True)
class MeshSpec:
    """Element counts of a structured bushing mesh.

    Parameters
    ----------
    radial : elements through the rubber thickness.
    circumferential : elements around the axis (cylindrical) or around a great circle (spherical).
    axial : elements along the axis (cylindrical only; ``None`` for spherical).
    axial_grading : β of the axial node distribution :func:`graded` (cylindrical; 0 =
        uniform, what a bushing file that states ``axial`` gets; 0.8 with the default axial
        count): element lengths ∝ ``1 − β cos(2πk/n_z)``, shortest at the free end faces.
        ``benchmarks/fe_geometry_convergence.py`` measures it.
    """

    radial: int
    circumferential: int
    axial: int | None = None
    axial_grading: float = 0.0

    def refined(self, factor: float) -> "MeshSpec":
        """Counts multiplied by ``factor`` and rounded (to a multiple of 4 around a sphere),
        the grading kept."""
        axial = None if self.axial is None else max(1, round(self.axial * factor))
        circ = round(self.circumferential * factor)
        if self.axial is None:
            circ = 4 * max(1, round(self.circumferential * factor / 4))
        return MeshSpec(max(1, round(self.radial * factor)), circ, axial, self.axial_grading)


@dataclass(frozen=True)
class BushingMesh:
    """A hexahedral mesh with the node sets of its bonded surfaces.

    Attributes
    ----------
    mesh : the skfem mesh (coordinates in m, bushing frame).
    inner : indices of the nodes on the inner bonded surface.
    outer : indices of the nodes on the outer bonded surface.
    spec : the element counts it was built from (None: a user mesh, :mod:`fecharac.usermesh`).
    sleeves : per rigid intermediate sleeve, the indices of the nodes on its two faces.
    void_outline : the voids' outlines, for the closure check (:mod:`fecharac.void_closure`);
        None without voids (and for a user mesh, whose voids are not known).
    """

    mesh: MeshHex
    inner: np.ndarray
    outer: np.ndarray
    spec: MeshSpec | None
    sleeves: tuple[np.ndarray, ...] = ()
    void_outline: VoidOutline | None = None

    @property
    def n_elements(self) -> int:
        return self.mesh.t.shape[1]

    @property
    def n_nodes(self) -> int:
        return self.mesh.p.shape[1]


def build_mesh(geometry: Geometry, spec: MeshSpec) -> BushingMesh:
    """Mesh ``geometry`` with the counts of ``spec``; raise :class:`MeshError` if invalid."""
    if isinstance(geometry, CylindricalGeometry):
        return _annulus(geometry, spec)
    if isinstance(geometry, SphericalGeometry):
        return _cubed_sphere_shell(geometry, spec)
    raise TypeError(f"no mesher for {type(geometry).__name__}")


def _annulus(geometry: CylindricalGeometry, spec: MeshSpec) -> BushingMesh:
    nz = spec.axial
    theta = _angles(geometry, spec.circumferential)
    nt = theta.size
    radii = _layer_radii(geometry, spec.radial)
    points, cells, offset, first, last = [], [], 0, [], []
    centres, outline = [], []
    for r_layer in radii:
        nr = r_layer.size - 1
        ir, it, iz = np.meshgrid(np.arange(nr + 1), np.arange(nt), np.arange(nz + 1),
                                 indexing="ij")
        r, th = r_layer[ir], theta[it]
        h = geometry.half_length(r)
        z = -h + 2.0 * h * graded(iz / nz, spec.axial_grading)   # ungraded and untapered:
        #                                                           −L/2 + L k/n_z to the bit
        points.append(np.stack([r * np.cos(th), r * np.sin(th), z]).reshape(3, -1))

        def node(i, j, k, nt=nt, offset=offset):
            return offset + (i * nt + j % nt) * (nz + 1) + k

        er, et, ez = (g.ravel() for g in np.meshgrid(np.arange(nr), np.arange(nt),
                                                     np.arange(nz), indexing="ij"))
        # (ξ, η, ζ) ↦ (r, θ, z) is right-handed: positive Jacobian without reordering.
        cells.append(np.stack([node(er + di, et + dj, ez + dk) for di, dj, dk in _LOCAL]))
        centres.append((0.5 * (r_layer[er] + r_layer[er + 1]), et))
        outline.append(_outline_segments(geometry, r_layer, theta, nz, node))
        nodes = offset + np.arange(points[-1].shape[1]).reshape(nr + 1, nt, nz + 1)
        first.append(nodes[0].ravel())
        last.append(nodes[-1].ravel())
        offset += points[-1].shape[1]
    p, t = np.hstack(points), np.hstack(cells)
    if any(v.fillet for v in geometry.voids):
        p = _rounded(geometry, p)
    r_mid = np.concatenate([rc for rc, _ in centres])
    j_cell = np.concatenate([j for _, j in centres])
    theta_mid = theta[j_cell] + 0.5 * np.diff(np.append(theta, theta[0] + 2.0 * np.pi))[j_cell]
    t = t[:, _void_of(geometry, r_mid, theta_mid)[0] < 0]
    used = np.unique(t)
    renumber = np.full(p.shape[1], -1)
    renumber[used] = np.arange(used.size)

    def kept(nodes):
        return renumber[nodes[renumber[nodes] >= 0]]

    sleeves = tuple(np.concatenate([kept(last[k]), kept(first[k + 1])])
                    for k in range(len(radii) - 1))
    mesh = finish_mesh(p[:, used], renumber[t], kept(first[0]), kept(last[-1]), spec, sleeves)
    if not geometry.voids:
        return mesh
    segments, hole, void, level = (np.concatenate(parts) for parts in zip(*outline))
    known = (renumber[segments] >= 0).all(axis=1)       # a bonded member's face: left out
    return dataclasses.replace(mesh, void_outline=VoidOutline.build(
        renumber[segments[known]], hole[known], void[known], level[known], p[:, used].T))


def _outline_segments(geometry: CylindricalGeometry, r_layer: np.ndarray, theta: np.ndarray,
                      nz: int, node) -> tuple[np.ndarray, ...]:
    """The void outline segments of one rubber layer (:mod:`fecharac.void_closure`): the
    in-plane edges, at every axial level 0..nz, of the faces between a void cell and a rubber
    cell (or the layer's bonded face), each from its first node to its second with the void
    on its left; as (node pairs (n, 2) by ``node(i, j, k)``, kidney, void, level), each
    (n,)."""
    nr, nt = r_layer.size - 1, theta.size
    r_mid = 0.5 * (r_layer[:-1] + r_layer[1:])
    widths = np.diff(np.append(theta, theta[0] + 2.0 * np.pi))
    hole, void = _void_of(geometry, r_mid[:, None], (theta + 0.5 * widths)[None, :])
    edges = []                               # (i_a, j_a, i_b, j_b) of each face, and its cell
    i, j = np.nonzero(hole >= 0)
    # each face from a to b with its void cell on the left (counterclockwise about the void)
    for di, dj, face in ((1, 0, ((1, 0), (1, 1))), (-1, 0, ((0, 1), (0, 0))),
                         (0, 1, ((1, 1), (0, 1))), (0, -1, ((0, 0), (1, 0)))):
        ni, nj = i + di, (j + dj) % nt
        inside = (ni >= 0) & (ni < nr)
        neighbour = np.full(i.shape, -1)
        neighbour[inside] = hole[ni[inside], nj[inside]]
        free = neighbour != hole[i, j]
        (ai, aj), (bi, bj) = face
        edges.append((i[free] + ai, j[free] + aj, i[free] + bi, j[free] + bj, i[free], j[free]))
    ia, ja, ib, jb, ci, cj = (np.concatenate(c) for c in zip(*edges))
    k = np.arange(nz + 1)[:, None]
    segments = np.stack([node(ia[None], ja[None], k), node(ib[None], jb[None], k)], axis=-1)
    count = ia.size * (nz + 1)
    return (segments.reshape(count, 2), np.tile(hole[ci, cj], nz + 1),
            np.tile(void[ci, cj], nz + 1), np.repeat(np.arange(nz + 1), ia.size))


def _void_of(geometry: CylindricalGeometry, r: np.ndarray, theta: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """The kidney (numbered over the voids in order, a mirrored void's two in turn) and the
    void (from 0) holding each point at radius ``r`` (m), angle ``theta`` (rad); −1 outside."""
    shape = np.broadcast(r, theta).shape
    hole, void = np.full(shape, -1), np.full(shape, -1)
    count = 0
    for k, v in enumerate(geometry.voids):
        radial = (v.inner_radius < r) & (r < v.outer_radius)
        for start, _ in v.angular_ranges():
            inside = radial & (np.mod(theta - start, 2.0 * np.pi) < v.span)
            hole[inside], void[inside] = count, k
            count += 1
    return hole, void


def _rounded(geometry: CylindricalGeometry, p: np.ndarray) -> np.ndarray:
    """``p`` with the voids' rounded corners (:func:`fecharac.fillets.round_void_ends`), each
    moved node's ``z`` scaled to the half-length at its new radius (tapered ends)."""
    moved = round_void_ends(geometry.voids, p)
    r_old, r_new = np.hypot(p[0], p[1]), np.hypot(moved[0], moved[1])
    moved[2] = p[2] * geometry.half_length(r_new) / geometry.half_length(r_old)
    return moved


def grid_counts(geometry: CylindricalGeometry, spec: MeshSpec) -> tuple[int, int]:
    """Radial elements summed over the rubber layers, and elements around the axis, of the
    annulus grid of ``geometry`` (before the voids' cells are left out)."""
    return (sum(r.size - 1 for r in _layer_radii(geometry, spec.radial)),
            _angles(geometry, spec.circumferential).size)


def _angles(geometry: CylindricalGeometry, n: int) -> np.ndarray:
    """Node angles (rad), ascending over one turn: ``2π j/n``, or (with voids) the voids'
    edges with the segments between them divided as the module docstring says."""
    edges = sorted({round(angle % (2.0 * np.pi), 12) for v in geometry.voids
                    for arc in v.angular_ranges() for angle in arc})
    if not edges:
        return 2.0 * np.pi * np.arange(n) / n
    ends = np.append(edges, edges[0] + 2.0 * np.pi)
    out = []
    for start, end in zip(ends[:-1], ends[1:]):
        count = max(1, round(n * (end - start) / (2.0 * np.pi)))
        out.append(start + (end - start) * np.arange(count) / count)
    return np.concatenate(out)


def graded(xi, beta: float):
    """``g(ξ) = ξ − β sin(2πξ)/(2π)`` on ``[0, 1]`` (``0 ≤ β < 1``): spacing ∝ ``1 − β cos 2πξ``,
    ``(1 − β)/(1 + β)`` of the middle one at both ends; ``β = 0`` returns ``ξ`` itself."""
    xi = np.asarray(xi, dtype=float)
    return xi if beta == 0.0 else xi - beta * np.sin(2.0 * np.pi * xi) / (2.0 * np.pi)


def _layer_radii(geometry: CylindricalGeometry, n: int) -> list[np.ndarray]:
    """Node radii (m) through each rubber layer (module docstring)."""
    out = []
    for r0, r1 in geometry.layers:
        cuts = sorted({r0, r1} | {r for v in geometry.voids for r in (v.inner_radius,
                                                                       v.outer_radius)
                                  if r0 < r < r1})
        least = 1 if len(cuts) == 2 else MIN_SEGMENT
        radii = [np.array([r0])]
        for start, end in zip(cuts[:-1], cuts[1:]):
            count = max(least, round(n * (end - start) / (r1 - r0)))
            radii.append(start + (end - start) * np.arange(1, count + 1) / count)
        out.append(np.concatenate(radii))
    return out


def _cubed_sphere_shell(geometry: SphericalGeometry, spec: MeshSpec) -> BushingMesh:
    nr, m = spec.radial, spec.circumferential // 4
    a, b = geometry.inner_radius, geometry.outer_radius
    # Cube-surface lattice points (i, j, k) ∈ {0..m}³ with one coordinate at 0 or m.
    grid = np.stack(np.meshgrid(*(np.arange(m + 1),) * 3, indexing="ij")).reshape(3, -1)
    on_surface = np.any((grid == 0) | (grid == m), axis=0)
    lattice = grid[:, on_surface]
    index = np.full((m + 1,) * 3, -1)
    index[tuple(lattice)] = np.arange(lattice.shape[1])
    direction = np.tan(0.25 * np.pi * (2.0 * lattice / m - 1.0))
    direction /= np.linalg.norm(direction, axis=0)
    n_surface = lattice.shape[1]
    radii = a + (b - a) * np.arange(nr + 1) / nr
    p = (radii[:, None, None] * direction[None]).transpose(1, 0, 2).reshape(3, -1)

    quads = []
    i, j = (g.ravel() for g in np.meshgrid(np.arange(m), np.arange(m), indexing="ij"))
    for normal in range(3):
        u, v = [ax for ax in range(3) if ax != normal]
        for side in (0, m):
            corners = []
            for du, dv in ((0, 0), (1, 0), (0, 1), (1, 1)):
                ijk = np.empty((3, i.size), dtype=int)
                ijk[normal], ijk[u], ijk[v] = side, i + du, j + dv
                corners.append(index[tuple(ijk)])
            quads.append(np.stack(corners))
    quads = np.concatenate(quads, axis=1)                     # (4, 6 m²), (du, dv) order
    layer = np.arange(nr)
    quad_of = {(du, dv): q for (du, dv), q in zip(((0, 0), (1, 0), (0, 1), (1, 1)), quads)}
    t = np.stack([(quad_of[(di, dj)][None, :] + (layer[:, None] + dk) * n_surface).ravel()
                  for di, dj, dk in _LOCAL])
    t = orient(p, t)
    return finish_mesh(p, t, np.arange(n_surface), nr * n_surface + np.arange(n_surface), spec)


def orient(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Mirror the local ξ direction of elements whose Jacobian at the centre is negative."""
    mesh = MeshHex(np.ascontiguousarray(p), np.ascontiguousarray(t), validate=False)
    det = jacobians(mesh, np.full((3, 1), 0.5))[:, 0]
    mirror = [int(np.flatnonzero((_LOCAL == [1 - x, y, z]).all(axis=1))[0]) for x, y, z in _LOCAL]
    return np.where(det[None, :] < 0.0, t[mirror], t)


def finish_mesh(p, t, inner, outer, spec, sleeves=()) -> BushingMesh:
    """The :class:`BushingMesh` of nodes ``p`` (3, n) and hexahedra ``t`` (8, n_el), with its
    Jacobians checked (:func:`check_jacobians`)."""
    mesh = MeshHex(np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(t, dtype=np.int64),
                   validate=False)
    check_jacobians(mesh)
    return BushingMesh(mesh, np.asarray(inner), np.asarray(outer), spec,
                       tuple(np.asarray(s) for s in sleeves))


def check_jacobians(mesh: MeshHex) -> None:
    """Raise :class:`MeshError` unless ``det(∂X/∂ξ) > 0`` at every vertex and Gauss point.

    The check covers the 8 vertices and the 2 × 2 × 2 Gauss points of every element; a
    non-positive value means an inverted or degenerate element ("mesh too coarse").
    """
    gauss, _ = get_quadrature(ElementHex1().refdom, INTORDER)
    det = jacobians(mesh, np.hstack([gauss, _LOCAL.T.astype(float)]))
    if not np.all(det > 0.0):
        bad = np.unique(np.nonzero(det <= 0.0)[0])
        raise MeshError(f"mesh too coarse: {bad.size} of {det.shape[0]} elements have a "
                        f"non-positive Jacobian (first: element {bad[0]}, "
                        f"min det = {det.min():.3e})")


def jacobians(mesh: MeshHex, points: np.ndarray) -> np.ndarray:
    """``det(∂X/∂ξ)`` at reference points ``points`` (3, n) of every element, shape (n_el, n).

    ``ξ`` are MeshHex vertex coordinates (see the module docstring): ``−detDF`` of skfem.
    """
    return -mesh.mapping().detDF(points)
