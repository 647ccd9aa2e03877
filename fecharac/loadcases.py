r"""Load cases of a bonded bushing: a rigid outer sleeve moved about a fixed inner part.

Boundary conditions (docs/conventions.md §6): the inner bonded surface is fixed (``u = 0``); every node
of the outer bonded surface follows one rigid motion of the sleeve,

.. math::

    x = R (X − c) + c + t, \qquad u = x − X ,

with the exact rotation ``R = exp(θ \hat{n})`` (Rodrigues, via ``scipy.spatial.transform``), the
sleeve centre ``c`` (the origin of the bushing frame) and translation ``t``. The reaction on the
sleeve is the sum of the nodal residual forces ``f`` (force the sleeve exerts on the rubber, N)
over its nodes, ``F = Σ f``, and the moment about the moved centre,
``M = Σ (x − c − t) × f`` (N·m).

Rigid intermediate sleeves (:class:`fecharac.mesh.BushingMesh` ``sleeves``) are free rigid
bodies: their nodes follow six unknowns each and carry no net load (:mod:`fecharac.rigid`).

Cases (bushing frame, cylindrical axis ``e_z``), each scaled by the amplitude ``s``:

============  =====================================  ========================
case          sleeve motion                          curve value
============  =====================================  ========================
radial        ``t = s n``, ``n = (cos φ, sin φ, 0)``  ``F · n`` (N)
              normal to the axis (``direction`` φ,
              default 0: along ``e_x``)
radial_y      ``t = s e_y``                          ``F · e_y`` (N)
axial         ``t = s e_z`` ("tangential")           ``F · e_z`` (N)
torsional     ``R = exp(s ê_z)`` about the axis      ``M · e_z`` (N·m)
conical       ``R = exp(s ê_x)``, tilt about a       ``M · e_x`` (N·m)
              diameter through the centre
spherical     ``t = s e_x`` of the socket            ``F · e_x`` (N)
============  =====================================  ========================
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from fecharac.assembly import PartitionedAssembler
from fecharac.curve import Curve, case_key
from fecharac.curve_derivatives import CurveDerivatives
from fecharac.derivatives import ReactionDerivatives
from fecharac.geometry import GeometryKind
from fecharac.geometry_parameters import GeometryParameter
from fecharac.material_parameters import MaterialParameter
from fecharac.materials import NearlyIncompressible
from fecharac.mesh import BushingMesh
from fecharac.mixed import MixedHex
from fecharac.newton import NewtonOptions, PathResult, solve_path
from fecharac.rigid import FreeDofs, RigidSleeves


class LoadCase(enum.Enum):
    """The five FE load cases (names as in the bushing file and the curve files)."""

    RADIAL = "radial"
    RADIAL_Y = "radial_y"
    AXIAL = "axial"
    TORSIONAL = "torsional"
    CONICAL = "conical"
    CONICAL_Y = "conical_y"
    SPHERICAL = "spherical"


@dataclass(frozen=True)
class SleeveMotion:
    """A one-parameter rigid motion of the outer sleeve.

    Parameters
    ----------
    rotation : True if the amplitude is an angle (rad) about ``direction``, else a
        translation (m) along it.
    direction : unit vector in the bushing frame.
    """

    rotation: bool
    direction: tuple[float, float, float]

    def rigid(self, amplitude: float) -> tuple[np.ndarray, np.ndarray]:
        """Rotation matrix ``R`` (3, 3) and translation ``t`` (3,) (m) for one amplitude."""
        n = np.asarray(self.direction, dtype=float)
        if self.rotation:
            return Rotation.from_rotvec(amplitude * n).as_matrix(), np.zeros(3)
        return np.eye(3), amplitude * n

    def component(self, force: np.ndarray, moment: np.ndarray) -> np.ndarray:
        """The reaction component along the motion: ``M · n`` or ``F · n``."""
        return (moment if self.rotation else force) @ np.asarray(self.direction, dtype=float)


MOTIONS: dict[LoadCase, SleeveMotion] = {
    LoadCase.RADIAL: SleeveMotion(False, (1.0, 0.0, 0.0)),
    LoadCase.RADIAL_Y: SleeveMotion(False, (0.0, 1.0, 0.0)),
    LoadCase.AXIAL: SleeveMotion(False, (0.0, 0.0, 1.0)),
    LoadCase.TORSIONAL: SleeveMotion(True, (0.0, 0.0, 1.0)),
    LoadCase.CONICAL: SleeveMotion(True, (1.0, 0.0, 0.0)),
    LoadCase.CONICAL_Y: SleeveMotion(True, (0.0, 1.0, 0.0)),
    LoadCase.SPHERICAL: SleeveMotion(False, (1.0, 0.0, 0.0)),
}
"""Registry: load case → sleeve motion."""

CASES_OF_KIND: dict[GeometryKind, tuple[LoadCase, ...]] = {
    GeometryKind.CYLINDRICAL: (LoadCase.RADIAL, LoadCase.RADIAL_Y, LoadCase.AXIAL,
                               LoadCase.TORSIONAL, LoadCase.CONICAL, LoadCase.CONICAL_Y),
    GeometryKind.SPHERICAL: (LoadCase.SPHERICAL,),
    GeometryKind.MESH: (LoadCase.RADIAL, LoadCase.RADIAL_Y, LoadCase.AXIAL, LoadCase.TORSIONAL,
                        LoadCase.CONICAL, LoadCase.CONICAL_Y),
}
"""Registry: the load cases that apply to each kind of bushing."""


def sleeve_displacement(X: np.ndarray, centre: np.ndarray, R: np.ndarray,
                        t: np.ndarray) -> np.ndarray:
    """``u = R (X − c) + c + t − X`` for reference points ``X`` (n, 3) (m)."""
    return (X - centre) @ R.T + centre + t - X


def sleeve_reaction(x: np.ndarray, f: np.ndarray, centre: np.ndarray,
                    t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Resultant force ``Σ f`` (N) and moment ``Σ (x − c − t) × f`` (N·m) about the moved centre.

    ``x`` current positions (n, 3) (m), ``f`` nodal forces (n, 3) (N).
    """
    return f.sum(axis=0), np.cross(x - centre - t, f).sum(axis=0)


def radial_motion(direction: float) -> SleeveMotion:
    """The radial translation along ``n = (cos φ, sin φ, 0)``, ``φ = direction`` (rad) about
    ``e_z`` from the bushing x axis (φ = 0 is the ``radial`` case's default, along ``e_x``)."""
    return SleeveMotion(False, (math.cos(direction), math.sin(direction), 0.0))


def case_motion(case: LoadCase, direction: float = 0.0) -> SleeveMotion:
    """The sleeve motion of ``case``; ``direction`` (rad) turns the ``radial`` case about
    ``e_z`` (:func:`radial_motion`) and must be 0 for every other case."""
    if case is LoadCase.RADIAL:
        return radial_motion(direction) if direction else MOTIONS[case]
    if direction:
        raise ValueError(f"case {case.value!r} has no direction (only radial does)")
    return MOTIONS[case]


@dataclass(frozen=True)
class BondedBushing:
    """A meshed bushing with its material, bonded to a fixed inner part and a rigid sleeve.

    The element model and the sparsity patterns are built once and shared by all its cases;
    ``unknowns`` reduces the free dofs by the intermediate sleeves' rigid motions, if any.
    """

    mesh: BushingMesh
    model: MixedHex
    assembler: PartitionedAssembler
    centre: np.ndarray
    _outer_slots: np.ndarray          # positions of the outer nodes' dofs in the prescribed set
    unknowns: FreeDofs | RigidSleeves

    @classmethod
    def build(cls, mesh: BushingMesh, material: NearlyIncompressible) -> "BondedBushing":
        """Element model, dof split and patterns; the sleeve centre is the origin ``c = 0``."""
        model = MixedHex.from_mesh(mesh, material)
        nodes = np.concatenate([mesh.inner, mesh.outer])
        assembler = PartitionedAssembler.build(
            model.dofs, model.n_dofs, (3 * nodes[:, None] + np.arange(3)).ravel())
        slots = np.searchsorted(assembler.prescribed, 3 * mesh.outer[:, None] + np.arange(3))
        unknowns = FreeDofs(assembler.free)
        if mesh.sleeves:
            ones = np.ones((mesh.n_elements,) + (model.dofs.shape[1],) * 2)
            unknowns = RigidSleeves.build(assembler.free, mesh.mesh.p.T, mesh.sleeves,
                                          assembler.matrices(ones)[0])
        return cls(mesh, model, assembler, np.zeros(3), slots, unknowns)

    @property
    def outer_reference(self) -> np.ndarray:
        """Reference positions of the sleeve nodes, (n_outer, 3) (m)."""
        return self.mesh.mesh.p[:, self.mesh.outer].T

    def prescribed_values(self, motion: SleeveMotion, amplitude: float) -> np.ndarray:
        """Values of the prescribed dofs (m): zero on the inner part, the rigid motion outside."""
        R, t = motion.rigid(amplitude)
        values = np.zeros(self.assembler.prescribed.size)
        values[self._outer_slots] = sleeve_displacement(self.outer_reference, self.centre, R, t)
        return values

    def reaction_weights(self, motion: SleeveMotion, amplitude: float) -> np.ndarray:
        """``w`` over the prescribed dofs with ``motion.component(F, M) = w · r_p`` (r_p the
        prescribed-dof forces, N): ``n`` on every sleeve node for a translation, ``n × R(X − c)``
        for a rotation (the sleeve node's arm ``x − c − t = R(X − c)``), zero on the inner part.
        """
        R, _ = motion.rigid(amplitude)
        n = np.asarray(motion.direction, dtype=float)
        w = np.zeros(self.assembler.prescribed.size)
        if motion.rotation:
            w[self._outer_slots] = np.cross(n, (self.outer_reference - self.centre) @ R.T)
        else:
            w[self._outer_slots] = n
        return w

    def design_velocity_terms(self, motion: SleeveMotion, amplitude: float,
                              velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Derivatives of :meth:`prescribed_values` and :meth:`reaction_weights` when the
        reference nodes move with ``velocity`` = dX/dθ (n_nodes, 3): ``(R − I) V`` and, for a
        rotation, ``n × R V`` on the sleeve nodes (zero on the inner part, whose ``u = 0``),
        each over the prescribed dofs."""
        R, _ = motion.rigid(amplitude)
        V = velocity[self.mesh.outer]
        du = np.zeros(self.assembler.prescribed.size)
        du[self._outer_slots] = V @ R.T - V
        dw = np.zeros(self.assembler.prescribed.size)
        if motion.rotation:
            dw[self._outer_slots] = np.cross(np.asarray(motion.direction, dtype=float), V @ R.T)
        return du, dw

    def reaction(self, motion: SleeveMotion, amplitude: float, u: np.ndarray,
                 r: np.ndarray) -> np.ndarray:
        """``[F, M]`` (6,) on the sleeve (N, N·m) at displacement ``u`` and residual ``r``."""
        _, t = motion.rigid(amplitude)
        outer = self.mesh.outer
        force, moment = sleeve_reaction(self.outer_reference + u[outer], r[outer], self.centre, t)
        return np.concatenate([force, moment])


@dataclass(frozen=True)
class CaseResult:
    """One load case's outcome.

    Attributes
    ----------
    case : the load case.
    amplitude : the requested maximum motion (m or rad).
    curve : prescribed motion and reaction component at every converged increment.
    reactions : ``[F, M]`` on the sleeve at every converged increment, (n, 6) (N, N·m).
    path : the Newton/load-stepping record (success, message, iterations, residuals, ...).
    wall_time : seconds for the case.
    derivatives : ∂(curve value)/∂θ on the curve's abscissa, if parameters were asked for.
    adjoint_sweeps : refinement sweeps of each converged state's adjoint solve (see
        :class:`fecharac.derivatives.ReactionDerivatives`), if parameters were asked for.
    direction : rad, the radial motion's direction about ``e_z`` from the x axis (0 for the
        other cases; :func:`case_motion`).
    name : the case's name, the curve's (``case.value``, or a named radial case's).
    """

    case: LoadCase
    amplitude: float
    curve: Curve
    reactions: np.ndarray
    path: PathResult
    wall_time: float
    derivatives: CurveDerivatives | None = None
    adjoint_sweeps: tuple[int, ...] = ()
    direction: float = 0.0
    name: str = ""

    def __post_init__(self):
        if not self.name:
            object.__setattr__(self, "name", self.case.value)

    @property
    def success(self) -> bool:
        return self.path.success


def closure_stop(bushing: BondedBushing, motion: SleeveMotion, amplitude: float, name: str
                 ) -> Callable[[float, np.ndarray], str | None] | None:
    """The check that ends a case where the faces of a void touch (None without voids):
    ``(λ, u) ↦`` the one-line reason, naming the void, the motion and the file's key to
    reduce (:mod:`fecharac.void_closure`)."""
    outline = bushing.mesh.void_outline
    if outline is None:
        return None
    X = bushing.mesh.mesh.p.T
    unit = "rad" if motion.rotation else "m"

    def stop(lam: float, u: np.ndarray) -> str | None:
        void = outline.closed(X + u)
        if void is None:
            return None
        return (f"void {void + 1} faces touch at {lam * amplitude:.6g} {unit} (load factor "
                f"{lam:.6g}); contact is not modelled; reduce {case_key(name)}.max")
    return stop


def run_case(bushing: BondedBushing, case: LoadCase, amplitude: float, steps: int,
             options: NewtonOptions = NewtonOptions(),
             on_increment: Callable[[float, int, float], None] | None = None,
             provenance: dict | None = None,
             parameters: tuple[MaterialParameter | GeometryParameter, ...] = (),
             direction: float = 0.0, name: str | None = None) -> CaseResult:
    """Move the sleeve from 0 to ``amplitude`` in ``steps`` increments; return the curve.

    The curve's abscissa is the prescribed motion ``λ · amplitude`` of each converged increment
    and its values the reaction component along the motion (N or N·m). A failed path keeps its
    converged part (``result.success`` is False and ``result.path.message`` says where); so
    does a case stopped where the faces of a void touch (no contact is modelled: the increments
    before it are kept, :func:`closure_stop`).
    With ``parameters`` (material constants, dimensions), also the curve's derivatives with
    respect to them at every converged increment (:mod:`fecharac.derivatives`).
    ``direction`` (rad, radial only) turns the radial motion about ``e_z`` from the x axis
    (:func:`case_motion`); the curve is then ``F · n`` along it, and ``reactions`` hold the
    whole force (whose part normal to ``n`` is the cross-coupling of a part that is not
    axisymmetric). ``name`` names the curve (default ``case.value``; a named radial case's
    name, :func:`fecharac.curve.is_named_radial`).
    """
    name = name or case.value
    motion = case_motion(case, direction)
    t0 = time.perf_counter()
    differentiate = (ReactionDerivatives(bushing, motion, amplitude, tuple(parameters))
                     if parameters else None)
    path = solve_path(
        bushing.model, bushing.assembler,
        lambda lam: bushing.prescribed_values(motion, lam * amplitude), steps,
        lambda lam, u, r: bushing.reaction(motion, lam * amplitude, u, r), options, on_increment,
        differentiate, bushing.unknowns, closure_stop(bushing, motion, amplitude, name))
    reactions = path.observations
    abscissa = path.load_factors * amplitude
    curve = Curve(name, abscissa, motion.component(reactions[:, :3], reactions[:, 3:]),
                  dict(provenance or {}))
    derivatives = None if differentiate is None else CurveDerivatives(
        name, abscissa, tuple(p.name for p in parameters),
        tuple(p.unit for p in parameters), path.derivatives)
    return CaseResult(case, amplitude, curve, reactions, path, time.perf_counter() - t0,
                      derivatives, () if differentiate is None else tuple(differentiate.sweeps),
                      direction, name)
