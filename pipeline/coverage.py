"""Do the rides stay within the FE range of the stiffness laws they use?

A fitted law is the FE curve up to its last knot (``StiffnessLaw.reach``) and a linear
extrapolation beyond it. For every component of every vehicle bushing whose law comes from a
table (:func:`mbsim.bushings.table_case` says which FE case feeds which component), the
peak deformation of each ride — the largest ``|<bushing>_left|right.<output>|`` of its
``ride.csv``, as recorded in ``ride.json`` — is compared with the reach of that law. An FE case
that falls short is extended to ``margin × peak``, rounded up to a whole 0.5 mm or degree, with
its increments scaled to keep their size; an extension past what the rubber can take (its
thickness, or the rotation that moves the sleeve by its thickness) is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fecharac.config import BushingSpec, mesh_bushing
from fecharac.geometry import MeshGeometry
from fecharac.usermesh import bonded_extent
from fecharac.curve import is_rotation
from mbsim.bushings import OUTPUT_NAMES, table_case
from mbsim.vehicle.data import Vehicle

SIDES = ("left", "right")
GRAIN = {False: 0.5e-3, True: math.pi / 180}     # rounding of an extended range: m, rad


@dataclass(frozen=True)
class Component:
    """A vehicle bushing component whose law comes from an FE case of a table."""

    bushing: str        # vehicle bushing (RB1, ..., SB)
    component: str      # radial, axial, angular
    fe_bushing: str     # FE bushing whose table feeds it (rb1, ...)
    case: str           # the FE case of that table

    @property
    def columns(self) -> tuple[str, ...]:
        """The ride outputs of this component (both instances of the bushing)."""
        return tuple(f"{self.bushing}_{side}.{OUTPUT_NAMES[self.component]}" for side in SIDES)

    @property
    def rotation(self) -> bool:
        return is_rotation(self.case)


@dataclass(frozen=True)
class CoverageRow:
    """One component: the reach of its law and its peak deformation in each ride (m or rad)."""

    component: Component
    reach: float
    peaks: dict                  # ride (a RideKey) -> peak

    @property
    def worst(self) -> tuple:
        """(ride, peak) of the ride that deforms this component most."""
        return max(self.peaks.items(), key=lambda item: item[1])

    @property
    def ratio(self) -> float:
        """Largest peak / reach: above 1, a ride used the law beyond its FE range."""
        return self.worst[1] / self.reach

    @property
    def covered(self) -> bool:
        return self.ratio <= 1.0


def table_components(car: Vehicle, targets: dict[str, str],
                     cases: dict[str, tuple[str, ...]]) -> list[Component]:
    """The components of the vehicle bushings fed by the FE bushings ``targets``
    (FE bushing → vehicle bushing), as the pipeline builds them: each the case
    :func:`mbsim.bushings.table_case` picks among the FE bushing's ``cases`` (its bushing
    file's; a general bushing's y and ry take radial_y and conical_y where the file has them)."""
    out = []
    for fe_bushing, name in targets.items():
        spec = car.bushings[name]
        out += [Component(name, c, fe_bushing, table_case(spec.kind, c, cases[fe_bushing]))
                for c in spec.laws]
    return out


def coverage(components: list[Component], reach: dict[tuple[str, str], float],
             ride_peaks: dict) -> list[CoverageRow]:
    """Per component, the reach of its law (``reach[(fe_bushing, case)]``) and its peak in each
    ride (``ride_peaks``: ride → the ``peaks`` of its ``ride.json``)."""
    rows = []
    for comp in components:
        peaks = {ride: max(peaks[c] for c in comp.columns)
                 for ride, peaks in ride_peaks.items() if all(c in peaks for c in comp.columns)}
        if peaks:
            rows.append(CoverageRow(comp, reach[(comp.fe_bushing, comp.case)], peaks))
    return rows


def deformation_limit(spec: BushingSpec, case: str) -> float:
    """The largest range an FE case may be given (m or rad): the rubber thickness ``b − a`` for
    a translation (with intermediate sleeves, the sum of the rubber layers' thicknesses); for a rotation, the angle that moves the sleeve by that thickness (conical:
    the sleeve's ends, at ``L/2`` from the centre; torsional: its surface, at ``b``). For a user
    mesh the same bounds from its :class:`fecharac.usermesh.BondedExtent`: the smallest gap
    between the bonded sets for the thickness, the rubber's length along the axis for ``L``,
    the outer set's largest radius for ``b``."""
    g = spec.geometry
    if isinstance(g, MeshGeometry):
        extent = bonded_extent(mesh_bushing(spec))
        thickness, length, outer = extent.gap, extent.length, extent.outer_radius
    else:                     # with intermediate sleeves: the rubber layers' thickness together
        layers = getattr(g, "layers", ((g.inner_radius, g.outer_radius),))
        thickness = sum(r_to - r_from for r_from, r_to in layers)
        length, outer = getattr(g, "length", None), g.outer_radius
    if case in ("conical", "conical_y"):
        return 2.0 * thickness / length
    if case == "torsional":
        return thickness / outer
    return thickness


def extended_range(peak: float, margin: float, maximum: float, steps: int,
                   rotation: bool) -> tuple[float, int]:
    """(new maximum, new increments) of a case of range ``maximum`` in ``steps`` increments that
    must reach ``margin × peak``: rounded up to a whole 0.5 mm or degree, increments scaled so
    that their size does not grow."""
    grain = GRAIN[rotation]
    new = round(math.ceil(margin * peak / grain - 1e-9) * grain, 12)
    return new, math.ceil(steps * new / maximum - 1e-9)
