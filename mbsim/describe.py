"""What a model is and how it vibrates, for people and for JSON files.

:func:`describe_text` lists bodies, joints, constraints, degrees of freedom and bushings;
:func:`modes_variant` and :func:`modes_document` give the modes about a static equilibrium in the
document that ``mbsim modes`` writes, for generic models and vehicles alike::

    {"model": path, "variants": [{"joints": null | "ideal" | "bushing", "degrees_of_freedom",
      "real_eigenvalues", "equilibrium_residual",
      "modes": [{"frequency_Hz", "damping_ratio", "damped_frequency_Hz", "label": null | str,
                 "shape": {body: {"translation": [m, global], "rotation": [rad, body axes]}}}]}]}

Shapes are normalised to a largest component of 1 (real parts).
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from mbsim.assembly import assemble
from mbsim.dynamics import equations
from mbsim.model import Model
from mbsim import modes as mbsim_modes
from mbsim.modes import null_basis
from mbsim.state import State
from mbsim.statics import Equilibrium


def describe_text(model: Model, state: State | None = None) -> str:
    """Bodies, joints, constraint count, degrees of freedom and bushings of a model.

    The degrees of freedom are counted at ``state`` (default: the assembled initial state):
    ``6 n − rank Φ_q``.
    """
    eq = equations(model)
    lines = [f"bodies ({model.n_bodies}):"]
    for b in model.bodies:
        lines.append(f"  {b.name}: mass {b.inertia.mass:g} kg, CoM {np.round(b.position, 6).tolist()} m")
    lines.append(f"joints ({len(model.joints)}):")
    for j in model.joints:
        n_eq = next(s.n_eq for s in model.joint_sets if j.name in s.names)
        lines.append(f"  {j.name}: {j.kind.value} {j.bodies[0]} -> {j.bodies[1]} ({n_eq} equations)")
    state = assemble(model) if state is None else state
    dof = null_basis(eq, state.q, state.t).shape[1]
    lines.append(f"constraints: {eq.nc}; degrees of freedom: {dof} (6 x {model.n_bodies} - rank)")
    lines.append(f"bushings ({len(model.bushing_info)}):")
    for b in model.bushing_info:
        lines.append(f"  {b.name}: {b.kind.value} {b.bodies[0]} -> {b.bodies[1]}")
    return "\n".join(lines)


def modes_variant(model: Model, equilibrium: Equilibrium, *, joints: str | None = None,
                  label: Callable[[Model, np.ndarray], str] | None = None) -> dict:
    """One entry of ``variants`` (module docstring): the modes about ``equilibrium``.

    ``joints`` names the vehicle variant (None for a generic model); ``label(model, shape)`` names
    a mode from its (n, 6) shape (None: no labels). The modes are :func:`mbsim.modes.modes_document`'s.
    """
    doc = mbsim_modes.modes_document(model, equilibrium, label=label)
    del doc["model"]
    return {"joints": joints, **doc}


def modes_document(model_path: str | os.PathLike, variants: list[dict]) -> dict:
    """The document ``mbsim modes`` writes: the model file and its variants' modes."""
    return {"model": str(model_path), "variants": variants}
