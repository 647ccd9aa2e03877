"""Linearisation about a state in independent coordinates, and the modes.

Independent coordinates: ``z`` (f,) along an orthonormal basis ``N`` (6n × f) of the null space
of ``Φ_q`` at the reference positions (SVD), ``f = 6n − rank Φ_q`` degrees of freedom. A
perturbed configuration is the reference moved by ``N z`` in ``(δr, δπ')`` and then assembled
(Newton on Φ); velocities ``u = P N ż`` with ``P`` the kinetic-energy projection onto
``Φ_q u = ν``. The state equations ``z̈ = Nᵀ u̇(z, ż)`` are differentiated by central
differences, giving ``ẋ = A x`` for ``x = (z, ż)``, ``A = [[0, I], [K, C]]``.

Each complex pair ``λ = −ζ ω_n ± i ω_n √(1 − ζ²)`` is a mode: natural frequency
``ω_n/2π = |λ|/2π`` (Hz), damping ratio ``ζ = −Re λ / |λ|``, damped frequency ``Im λ/2π``, and
shape ``N z`` per body (translation m, rotation rad in body axes; normalised to largest
component 1). Real eigenvalues (overdamped motions, rigid-body and neutral directions) are
counted, not listed.

:func:`modes_document` puts the modes into the one JSON structure every model's modes use (the
``modes`` command, the vehicle's labelled modes).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from mbsim.assembly import correct_positions, correct_velocities
from mbsim.dynamics import Equations, as_equations
from mbsim.model import Model
from mbsim.state import State, kinematics
from mbsim.step_frames import displace
from mbsim.statics import Equilibrium
from mbsim.threads import single_threaded


@dataclass(frozen=True)
class Mode:
    """One oscillatory mode (see module docstring); ``shape`` (n, 6) complex, body coordinates
    ``(δr global, δπ' body axes)``."""

    frequency_Hz: float
    damping_ratio: float
    damped_frequency_Hz: float
    eigenvalue: complex
    shape: np.ndarray


@dataclass(frozen=True)
class Linearization:
    """``A`` (2f × 2f), the basis ``N`` (6n × f), the modes (ascending frequency) and the number
    of real eigenvalues."""

    matrix: np.ndarray
    basis: np.ndarray
    modes: tuple[Mode, ...]
    n_real: int


def null_basis(eq, q, t) -> np.ndarray:
    """Orthonormal basis of the null space of ``Φ_q`` at ``q``."""
    if eq.nc == 0:
        return np.eye(6 * eq.n)
    jac = eq.constraints(kinematics(q, np.zeros((eq.n, 6))), t).jac
    _, s, vt = scipy.linalg.svd(jac)
    rank = int(np.sum(s > s[0] * 1e-10))
    return vt[rank:].T


@single_threaded
def linearize(system: Model | Equations, state: State, h: float = 1e-6) -> Linearization:
    """Linearised state equations and modes about ``state`` (usually a static equilibrium) of a
    model, or of its equations at their parameter values. The independent coordinates rotate
    with the bodies (body-frame rotation increments), so about a state with spinning bodies (a
    car at speed) the linear model is not time-invariant; there use the global-coordinate
    linearisation of :func:`mbsim.vehicle.transmissibility.steady_linearization`."""
    eq = as_equations(system)
    t = state.t
    basis = null_basis(eq, state.q, t)
    f = basis.shape[1]

    def zddot(z, zdot):
        q = correct_positions(eq, displace(state.q, (basis @ z).reshape(eq.n, 6)), t)
        u = correct_velocities(eq, q, state.u + (basis @ zdot).reshape(eq.n, 6), t)
        return basis.T @ eq.accelerations(q, u, t)[0].ravel()

    stiff = np.empty((f, f))
    damp = np.empty((f, f))
    zero = np.zeros(f)
    for k in range(f):
        e = np.zeros(f)
        e[k] = h
        stiff[:, k] = (zddot(e, zero) - zddot(-e, zero)) / (2 * h)
        damp[:, k] = (zddot(zero, e) - zddot(zero, -e)) / (2 * h)
    a = np.block([[np.zeros((f, f)), np.eye(f)], [stiff, damp]])
    values, vectors = scipy.linalg.eig(a)
    modes = []
    scale = max(1.0, np.max(np.abs(values)))
    n_real = 0
    for lam, vec in zip(values, vectors.T):
        if abs(lam.imag) <= 1e-9 * scale:
            n_real += 1
            continue
        if lam.imag < 0:
            continue
        shape = (basis @ vec[:f]).reshape(eq.n, 6)
        big = shape.flat[np.argmax(np.abs(shape))]
        modes.append(Mode(abs(lam) / (2 * np.pi), -lam.real / abs(lam), lam.imag / (2 * np.pi),
                          complex(lam), shape / big))
    modes.sort(key=lambda m: m.frequency_Hz)
    return Linearization(a, basis, tuple(modes), n_real)


def modes_document(model: Model, equilibrium: Equilibrium, *,
                   label: Callable[[Model, np.ndarray], str] | None = None,
                   name: str | None = None) -> dict:
    """The modes about a static equilibrium as a JSON-ready document::

        {"model": name, "degrees_of_freedom": f, "real_eigenvalues": count,
         "equilibrium_residual": N or N·m,
         "modes": [{"frequency_Hz", "damping_ratio", "damped_frequency_Hz", "label",
                    "shape": {body: {"translation": [3] (global), "rotation": [3] (body axes)}}}]}

    Modes in ascending natural frequency (:func:`linearize`); shapes are the real parts of the
    normalised complex shapes. ``label(model, shape)`` names a mode from its (n, 6) complex shape
    (``label`` null without it); ``name`` identifies the model (e.g. its file), null if not given.
    """
    lin = linearize(model, equilibrium.state)
    modes = []
    for m in lin.modes:
        shape = {b: {"translation": m.shape[k, :3].real.tolist(), "rotation": m.shape[k, 3:].real.tolist()}
                 for k, b in enumerate(model.body_names)}
        modes.append({"frequency_Hz": float(m.frequency_Hz), "damping_ratio": float(m.damping_ratio),
                      "damped_frequency_Hz": float(m.damped_frequency_Hz),
                      "label": None if label is None else str(label(model, m.shape)), "shape": shape})
    return {"model": name, "degrees_of_freedom": int(lin.basis.shape[1]),
            "real_eigenvalues": int(lin.n_real), "equilibrium_residual": float(equilibrium.residual),
            "modes": modes}
