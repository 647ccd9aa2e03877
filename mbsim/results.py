"""Named result columns: the columns of the result CSV as arrays, for files and for Python.

Columns, in order: ``time`` (s); per body ``<b>.x, .y, .z`` (CoM, global, m), ``.e0 … .e3``
(Euler parameters, body → global), ``.vx, .vy, .vz`` (CoM velocity, global, m/s),
``.wx, .wy, .wz`` (angular velocity, global, rad/s), ``.ax, .ay, .az`` (CoM acceleration,
global, m/s²); per bushing its deformations (``<name>.radial`` …, m or rad); ``energy`` (J).
"""

from __future__ import annotations

import numpy as np

from mbsim import bushings, rotations

BODY_COLUMNS = ("x", "y", "z", "e0", "e1", "e2", "e3", "vx", "vy", "vz", "wx", "wy", "wz",
                "ax", "ay", "az")


def result_columns(model) -> list[str]:
    """Column names of a model's results: time, body columns, bushing deformations, energy."""
    cols = ["time"] + [f"{b}.{c}" for b in model.body_names for c in BODY_COLUMNS]
    for bset in model.bushing_sets:
        for name in bset.names:
            cols += [f"{name}.{bushings.OUTPUT_NAMES[c]}" for c in bushings.COMPONENTS[bset.kind]]
    return cols + ["energy"]


def column_table(names, times, q, u, udot, energy, outputs) -> np.ndarray:
    """The results as an array (k, len(names)) in the order of ``names`` (:func:`result_columns`),
    from ``times`` (k,), ``q`` (k, n, 7), ``u`` (k, n, 6) (``ω'`` in body axes), ``udot``
    (k, n, 6), ``energy`` (k,) and the element ``outputs`` (name → (k,))."""
    k, n = q.shape[:2]
    w = (rotations.rotation_matrix(q[:, :, 3:]) @ u[:, :, 3:, None])[..., 0]
    body = np.concatenate([q, u[:, :, :3], w, udot[:, :, :3]], axis=2)
    parts = [np.asarray(times)[:, None], body.reshape(k, -1)]
    bushing_cols = list(names[1 + len(BODY_COLUMNS) * n: -1])
    if bushing_cols:
        parts.append(np.column_stack([outputs[c] for c in bushing_cols]))
    parts.append(np.asarray(energy)[:, None])
    return np.concatenate(parts, axis=1)


def result_table(model, result) -> np.ndarray:
    """The CSV body of a :class:`mbsim.integrate.SimulationResult` (k, columns), in the order of
    :func:`result_columns`."""
    return column_table(result_columns(model), result.times, result.q, result.u, result.udot,
                        result.energy, result.outputs)
