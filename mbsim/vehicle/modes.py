"""Vehicle modes about static equilibrium, labelled from their shapes.

The model is linearised by :func:`mbsim.modes.linearize` about the static equilibrium at rest
(flat road). A mode's label comes from the distribution of its modal kinetic energy
``T_b = ½ m_b |δr_b|² + ½ δπ'_bᴴ J'_b δπ'_b`` over the bodies (shape normalised, body axes):

- chassis share largest → by its largest component: translation z ``bounce``, x ``longitudinal``,
  y ``lateral``; rotation x ``roll``, y ``pitch``, z ``yaw``;
- otherwise by the corners (bodies ``*_FL`` …) holding ≥ 25 % of the energy: ``wheel hop <C>``
  when vertical translation of the corner's bodies dominates, ``wheel spin <C>`` when the wheel's
  spin does, else ``<C> <body> <direction>`` (e.g. ``FL lca lateral``).
"""

from __future__ import annotations

import numpy as np

from mbsim import describe
from mbsim.statics import static_equilibrium
from mbsim.vehicle.build import CORNERS, build_vehicle
from mbsim.vehicle.data import Vehicle
from mbsim.vehicle.ride import rest_equilibrium
from mbsim.vehicle.road import Road
from mbsim.vehicle.suspension import Joints

TRANSLATION = ("longitudinal", "lateral", "bounce")
ROTATION = ("roll", "pitch", "yaw")
DIRECTIONS = ("longitudinal", "lateral", "vertical", "roll", "pitch", "yaw")
FLAT = Road(name="flat", length=1000.0, settling_distance=0.0, lateral_ramp=0.1)


def _energies(model, shape) -> np.ndarray:
    """(n, 6) kinetic-energy contributions of each body coordinate (translations, body rotations)."""
    s = shape
    trans = 0.5 * model.masses[:, None] * np.abs(s[:, :3]) ** 2
    rot = 0.5 * np.real(np.conj(s[:, 3:]) * np.einsum("nij,nj->ni", model.inertias, s[:, 3:]))
    return np.concatenate([trans, np.maximum(rot, 0.0)], axis=1)


def label(model, shape) -> str:
    """Label of a mode shape (module docstring)."""
    e = _energies(model, shape)
    total = e.sum()
    names = model.body_names
    chassis = names.index("chassis")
    corner_e = {c: sum(e[k].sum() for k, b in enumerate(names) if b.endswith("_" + c)) for c in CORNERS}
    if e[chassis].sum() >= max(corner_e.values()):
        k = int(np.argmax(e[chassis]))
        return (TRANSLATION + ROTATION)[k]
    main = [c for c in sorted(corner_e, key=corner_e.get, reverse=True) if corner_e[c] >= 0.25 * total]
    main = main or [max(corner_e, key=corner_e.get)]
    c = main[0]
    rows = [k for k, b in enumerate(names) if b.endswith("_" + c)]
    sub = e[rows]
    vertical = sub[:, 2].sum()
    wheel = names.index(f"wheel_{c}")
    spin = e[wheel, 4]
    where = "+".join(main)
    if vertical >= 0.5 * sub.sum():
        return f"wheel hop {where}"
    if spin >= 0.5 * sub.sum():
        return f"wheel spin {where}"
    k, d = np.unravel_index(int(np.argmax(sub)), sub.shape)
    return f"{where} {names[rows[k]].rsplit('_', 1)[0]} {DIRECTIONS[d]}"


def vehicle_modes(car: Vehicle, joints: Joints | str) -> dict:
    """The modes of variant ``joints`` about the static equilibrium at rest (flat road):
    ``{"joints", "degrees_of_freedom", "real_eigenvalues", "equilibrium_residual", "modes"}``,
    each mode ``{"frequency_Hz", "damping_ratio", "damped_frequency_Hz", "label", "shape"}``
    in ascending frequency; ``shape`` is, per body, the real part of the mode's ``translation``
    (m, global axes) and ``rotation`` (rad, body axes) at the eigenvector's normalisation."""
    joints = Joints.from_name(joints) if isinstance(joints, str) else joints
    vm = build_vehicle(car, FLAT, joints, 0.0)
    eq = static_equilibrium(vm.model, rest_equilibrium(car, FLAT), fixed=vm.neutral)
    return describe.modes_variant(vm.model, eq, joints=joints.value, label=label)


def modes_document(car: Vehicle, model: str, variants) -> dict:
    """The modes document of ``python -m mbsim modes``: ``{"model": path, "variants": [...]}``
    with one :func:`vehicle_modes` entry per variant (a generic model has one, joints None)."""
    return describe.modes_document(model, [vehicle_modes(car, j) for j in variants])
