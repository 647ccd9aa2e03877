"""The constrained accelerations of a batch of states in one compiled call.

A model's evaluation — kinematics, the loads of every force element, the generalised forces,
the joints' constraint terms and the Schur-complement solve (:mod:`mbsim.dynamics`) — is a
dozen compiled kernels called in turn from Python. For the small batches the integrator's
Newton iteration evaluates (three stages), the calls cost more than the arithmetic: each array
argument that crosses into a compiled function is converted (about 150 ns) and each kernel has
its Python wrapper, together about three quarters of an evaluation of the vehicle. Here the
same kernels run in the same order from one compiled function, :func:`constrained_accelerations`,
which reaches the model's fixed arrays through a table of their addresses and shapes
(:class:`Plan`) instead of as arguments: the same operations on the same numbers, so the same
results bit for bit.

An element takes part through :meth:`mbsim.forces.ForceElement.fused_arguments`: its kernel's
name (:data:`KERNELS`), its fixed arrays in the kernel's order and its scalars. A
model with an element that has none (or a driven joint, whose terms depend on time) is
evaluated the usual way.

The arrays behind a plan must stay alive and keep their shapes while it is used: the plan holds
them (each C-contiguous float64 or int64; the table stores ``ctypes.data``).
"""

from __future__ import annotations

import numpy as np

from mbsim.kernels.compiled import EXTENSION, entry, inner

KERNELS = {"gravity": 0, "springs": 1, "bump_stops": 2, "bushings": 3, "anti_roll_bar": 4,
           "tires": 5, "drive": 6}
"""The element kernels the call runs, by the name an element gives
(:meth:`mbsim.forces.ForceElement.fused_arguments`), and their codes: those of
:class:`mbsim.forces.Gravity`, :class:`~mbsim.forces.SpringDamperSet`,
:class:`~mbsim.forces.BumpStopSet`, :class:`~mbsim.forces.BushingForces`, and of the vehicle's
anti-roll bar, tyres and drive (:mod:`mbsim.vehicle.elements`, :mod:`mbsim.vehicle.tire`)."""
GRAVITY, SPRINGS, BUMP_STOPS, BUSHINGS, ANTI_ROLL_BAR, TIRES, DRIVE = range(7)

if EXTENSION is None:     # compiled here (JIT, or the AOT build): the kernels it calls
    from numba import carray, types
    from numba.extending import intrinsic

    from mbsim.bushings import _loads as _bushing_loads
    from mbsim.dynamics import _body_forces
    from mbsim.forces import _add_forces, _bump_stop_kernel, _spring_damper_kernel
    from mbsim.joints.primitives import joint_terms
    from mbsim.rotations import body_kinematics
    from mbsim.schur import schur_project, schur_solve
    from mbsim.step_frames import _displace, _rotate_rows
    from mbsim.vehicle.elements import _anti_roll_bar, _drive
    from mbsim.vehicle.tire import _tire_loads

    def _pointer_intrinsic(dtype):
        @intrinsic
        def pointer(typingctx, address):
            sig = types.CPointer(dtype)(types.int64)

            def codegen(context, builder, signature, args):
                return builder.inttoptr(args[0], context.get_value_type(signature.return_type))
            return sig, codegen
        return pointer

    _f8_pointer = _pointer_intrinsic(types.float64)
    _i8_pointer = _pointer_intrinsic(types.int64)


@inner
def _f1(table, k):
    return carray(_f8_pointer(table[k, 0]), (table[k, 1],))


@inner
def _f2(table, k):
    return carray(_f8_pointer(table[k, 0]), (table[k, 1], table[k, 2]))


@inner
def _f3(table, k):
    return carray(_f8_pointer(table[k, 0]), (table[k, 1], table[k, 2], table[k, 3]))


@inner
def _i1(table, k):
    return carray(_i8_pointer(table[k, 0]), (table[k, 1],))


@inner
def _i2(table, k):
    return carray(_i8_pointer(table[k, 0]), (table[k, 1], table[k, 2]))


@inner
def _i3(table, k):
    return carray(_i8_pointer(table[k, 0]), (table[k, 1], table[k, 2], table[k, 3]))


@inner
def _curve(table, k):
    """The five arrays of a :class:`mbsim.curves.Curves` (``packed``) from row k on."""
    return _f2(table, k), _f2(table, k + 1), _i1(table, k + 2), _f2(table, k + 3), _f1(table, k + 4)


@inner
def _element_loads(code, table, k, scalars, s, r, a, v, w, loads):
    """Add the loads of the element whose arrays start at table row ``k`` and scalars at
    ``scalars[s]`` (kernel ``code``) at the states of ``r, a, v, w`` to ``loads``."""
    nb = r.shape[0]
    if code == GRAVITY:
        _add_forces(_f2(table, k), loads)
    elif code == SPRINGS:
        n = table[k, 1]
        _spring_damper_kernel(_i1(table, k), _i1(table, k + 1), _f2(table, k + 2), _f2(table, k + 3),
                              _f1(table, k + 4), _curve(table, k + 5), _curve(table, k + 10),
                              _f2(table, k + 15), _f2(table, k + 16), _f1(table, k + 17),
                              _f2(table, k + 18), r, a, v, w, loads, np.empty((nb, n)),
                              np.empty((nb, n)))
    elif code == BUMP_STOPS:
        n = table[k, 1]
        _bump_stop_kernel(_i1(table, k), _i1(table, k + 1), _f2(table, k + 2), _f2(table, k + 3),
                          _f1(table, k + 4), _f1(table, k + 5), _curve(table, k + 6),
                          _f1(table, k + 11), r, a, v, w, loads, np.empty((nb, n)), np.empty((nb, n)))
    elif code == BUSHINGS:
        n = table[k, 1]
        components = int(scalars[s + 1])
        _bushing_loads(int(scalars[s]), _i1(table, k), _i1(table, k + 1), _f2(table, k + 2),
                       _f2(table, k + 3), _f3(table, k + 4), _f3(table, k + 5), _f2(table, k + 6),
                       _f1(table, k + 7), _f3(table, k + 8), _i1(table, k + 9), _f2(table, k + 10),
                       _f2(table, k + 11), _f2(table, k + 12), _i2(table, k + 13), r, a, v, w,
                       loads, np.empty((components, nb * n)), np.empty((components, nb * n)),
                       np.empty(nb * n), np.empty(nb * n))
    elif code == ANTI_ROLL_BAR:
        _anti_roll_bar(_i1(table, k), _i1(table, k + 1), _f2(table, k + 2), _f1(table, k + 3),
                       _f2(table, k + 4), scalars[s], r, a, v, w, loads, np.empty(nb), np.empty(nb))
    elif code == TIRES:
        _tire_loads(_i1(table, k), _f2(table, k + 1), _f2(table, k + 2), _f2(table, k + 3),
                    _f2(table, k + 4), _f2(table, k + 5), scalars[s], _f1(table, k + 6),
                    _f2(table, k + 7), _f1(table, k + 8), _f2(table, k + 9), _f2(table, k + 10),
                    _f2(table, k + 11), np.zeros(1, dtype=np.bool_), r, a, v, w, loads)
    elif code == DRIVE:
        _drive(_i1(table, k), _i1(table, k + 1), _f2(table, k + 2), scalars[s], scalars[s + 1],
               _f2(table, k + 3), r, a, v, w, loads, np.empty(nb))


@entry("b1(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], f8[:, :, ::1], f8[:, :, ::1], f8, f8, "
       "f8[:, ::1], f8[:, ::1], f8[::1])")
def constrained_accelerations(table, scalars, elements, system, q, u, two_alpha, beta2, udot, lam,
                              worst):
    """:meth:`mbsim.dynamics.Equations.accelerations` of the B states ``q`` (B, n, 7), ``u``
    (B, n, 6) in one call (module docstring): writes ``udot`` (B, 6n), ``lam`` (B, nc) and
    ``worst`` (max|Φ|, max|Φ_q u − ν|); False if the Schur complement is singular.

    ``table`` (rows, 5): address and shape of each fixed array; ``elements`` (m, 3): per force
    element, in the model's order, its kernel code, first table row and first entry of
    ``scalars``; ``system``: the first table rows of the bodies' arrays (inertia, 1/m, inverse
    inertia), of the joints' (:class:`mbsim.joints.types.JointTable`, block columns) and of the
    Schur complement's plan (row columns and :func:`mbsim.schur.envelope_order`), the last two
    ``-1`` without joints."""
    return evaluate(table, scalars, elements, system, q, u, two_alpha, beta2, udot, lam, worst)


@inner
def evaluate(table, scalars, elements, system, q, u, two_alpha, beta2, udot, lam, worst):
    """The body of :func:`constrained_accelerations`, for other kernels (the Radau iteration,
    :func:`mbsim.kernels.newton.radau_iteration`)."""
    nb, n = q.shape[0], q.shape[1]
    r, v, w, wb = (np.empty((nb, n + 1, 3)), np.empty((nb, n + 1, 3)), np.empty((nb, n + 1, 3)),
                   np.empty((nb, n + 1, 3)))
    a = np.empty((nb, n + 1, 3, 3))
    body_kinematics(q, u, r, a, v, w, wb)
    loads = np.zeros((nb, n + 1, 2, 3))
    for e in range(elements.shape[0]):
        _element_loads(elements[e, 0], table, elements[e, 1], scalars, elements[e, 2], r, a, v, w, loads)
    bodies = system[0]
    inv_mass, inv_inertia = _f1(table, bodies + 1), _f3(table, bodies + 2)
    g, a0 = np.empty((nb, 6 * n)), np.empty((nb, 6 * n))
    _body_forces(loads, a, wb, _f3(table, bodies), inv_mass, inv_inertia, g, a0)
    joints = system[1]
    if joints < 0:
        udot[:, :] = a0
        return True
    rows = lam.shape[1]
    phi, gamma, nu = np.empty((nb, rows)), np.empty((nb, rows)), np.empty((nb, rows))
    jac = np.zeros((nb, rows, 12))
    joint_terms(r, a, v, w, _i1(table, joints), _i1(table, joints + 1), _f2(table, joints + 2),
                _f2(table, joints + 3), _f3(table, joints + 4), _f3(table, joints + 5),
                _i3(table, joints + 6), _f1(table, joints + 7), _f3(table, joints + 8),
                _i1(table, joints + 9), _i1(table, joints + 10), _i1(table, joints + 11), phi, jac,
                gamma, nu)
    plan = system[2]
    return schur_solve(a0, jac, phi, gamma, nu, u.reshape((nb, 6 * n)), _i2(table, plan),
                       _i1(table, plan + 1), _i1(table, plan + 2), _i2(table, plan + 3),
                       _i1(table, plan + 4), _i1(table, plan + 5), inv_mass, inv_inertia, two_alpha,
                       beta2, udot, lam, worst)


@entry("b1(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], f8, f8, i8, f8[:, ::1], f8[:, ::1], "
       "f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[::1])")
def projected_accelerations(table, scalars, elements, system, two_alpha, beta2, nc, q1, u1, q, v,
                            acc, worst):
    """A step end ``(q1, u1)`` (n, 7), (n, 6) (body-frame velocities) projected onto the
    constraints (:meth:`mbsim.dynamics.Equations.projection`, then
    :func:`mbsim.step_frames.displace`), its global velocities and, at the projected state, the
    global constrained accelerations and the constraint violations (of :func:`evaluate` with the
    model's plan): writes ``q``, ``v``, ``acc`` (n, 6) and ``worst``; False if the Schur
    complement is singular. What :meth:`mbsim.stepper.LocalStepper._accept` does call by call,
    with the same numbers."""
    n = q1.shape[0]
    m = 6 * n
    dx = np.zeros((n, 6))
    u = u1.copy()
    joints = system[1]
    if joints >= 0:
        r, vel, w, wb = (np.empty((1, n + 1, 3)), np.empty((1, n + 1, 3)), np.empty((1, n + 1, 3)),
                         np.empty((1, n + 1, 3)))
        a = np.empty((1, n + 1, 3, 3))
        body_kinematics(q1.reshape(1, n, 7), u1.reshape(1, n, 6), r, a, vel, w, wb)
        phi, gamma, nu = np.empty((1, nc)), np.empty((1, nc)), np.empty((1, nc))
        jac = np.zeros((1, nc, 12))
        joint_terms(r, a, vel, w, _i1(table, joints), _i1(table, joints + 1), _f2(table, joints + 2),
                    _f2(table, joints + 3), _f3(table, joints + 4), _f3(table, joints + 5),
                    _i3(table, joints + 6), _f1(table, joints + 7), _f3(table, joints + 8),
                    _i1(table, joints + 9), _i1(table, joints + 10), _i1(table, joints + 11), phi,
                    jac, gamma, nu)
        rhs = np.zeros((1, 2, m))
        targets = np.empty((1, 2, nc))
        for k in range(m):
            rhs[0, 1, k] = u1[k // 6, k % 6]
        for k in range(nc):
            targets[0, 0, k] = -phi[0, k]
            targets[0, 1, k] = nu[0, k]
        out = np.empty((1, 2, m))
        bodies, plan = system[0], system[2]
        if not schur_project(rhs, targets, jac, _i2(table, plan), _i1(table, plan + 1),
                             _i1(table, plan + 2), _i2(table, plan + 3), _i1(table, plan + 4),
                             _i1(table, plan + 5), _f1(table, bodies + 1), _f3(table, bodies + 2),
                             out):
            return False
        for k in range(m):
            dx[k // 6, k % 6] = out[0, 0, k]
            u[k // 6, k % 6] = out[0, 1, k]
    _displace(q1, dx, q)
    _rotate_rows(q, u, v, False)
    body_u = np.empty((1, n, 6))
    _rotate_rows(q, v, body_u.reshape(n, 6), True)
    udot = np.empty((1, m))
    if not evaluate(table, scalars, elements, system, q.reshape(1, n, 7), body_u, two_alpha, beta2,
                    udot, np.empty((1, nc)), worst):
        return False
    _rotate_rows(q, udot.reshape(n, 6), acc, False)
    return True


class Plan:
    """The fixed arrays of one model at one parameter vector, as :func:`constrained_accelerations`
    reads them: built from the elements' :meth:`~mbsim.forces.ForceElement.fused_arguments`, the
    bodies' mass properties, the joint table and the Schur complement's plan (None, None
    without joints), with the number of constraint rows ``nc`` and the Baumgarte terms
    ``two_alpha`` = 2α and ``beta2`` = β²."""

    def __init__(self, parts, bodies, joints, schur, nc, two_alpha, beta2):
        arrays, scalars, elements = [], [], []
        for kernel, element_arrays, element_scalars in parts:
            elements.append((KERNELS[kernel], len(arrays), len(scalars)))
            arrays += element_arrays
            scalars += [float(x) for x in element_scalars]
        system = []
        for group in (bodies, joints, schur):
            system.append(len(arrays) if group is not None else -1)
            arrays += list(group or ())
        self._arrays = tuple(_checked(x) for x in arrays)
        self.table = np.array([(x.ctypes.data,) + x.shape + (0,) * (4 - x.ndim) for x in self._arrays],
                              dtype=np.int64).reshape(-1, 5)
        self.scalars = np.array(scalars, dtype=float)
        self.elements = np.array(elements, dtype=np.int64).reshape(-1, 3)
        self.system = np.array(system, dtype=np.int64)
        self.nc = int(nc)
        self.two_alpha, self.beta2 = float(two_alpha), float(beta2)

    @property
    def arguments(self) -> tuple:
        """What a kernel that evaluates the model with :func:`evaluate` takes first: the table,
        scalars, elements and system, the Baumgarte terms (``2α``, ``β²``) and the number of
        constraint rows (e.g. :func:`mbsim.kernels.newton.radau_iteration`)."""
        return (self.table, self.scalars, self.elements, self.system, self.two_alpha, self.beta2,
                self.nc)

    def accelerations(self, q, u, stabilize):
        """``(u̇ (B, 6n), λ (B, nc), worst (2,), solved)`` at the flat batch ``q`` (B, n, 7),
        ``u`` (B, n, 6) (C-contiguous float64), with the Baumgarte terms if ``stabilize``."""
        nb = q.shape[0]
        udot, lam, worst = np.empty((nb, 6 * q.shape[1])), np.empty((nb, self.nc)), np.zeros(2)
        solved = constrained_accelerations(self.table, self.scalars, self.elements, self.system, q, u,
                                           self.two_alpha if stabilize else 0.0,
                                           self.beta2 if stabilize else 0.0, udot, lam, worst)
        return udot, lam, worst, solved


def _checked(x):
    """``x`` as the kernel reads it: C-contiguous float64 or int64, at most four axes."""
    if not (isinstance(x, np.ndarray) and x.dtype in (np.float64, np.int64) and x.flags.c_contiguous
            and x.ndim <= 4):
        raise TypeError(f"a fused kernel array must be C-contiguous float64 or int64, got "
                        f"{getattr(x, 'dtype', type(x))} {getattr(x, 'shape', '')}")
    return x
