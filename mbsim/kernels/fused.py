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
results bit for bit. The integrator's operations built on an evaluation are one call each
too: a step end's projection and accelerations (:func:`projected_accelerations`), the
difference Jacobian (:func:`difference_jacobian`), the Radau iteration
(:func:`mbsim.kernels.newton.radau_iteration`, through :func:`evaluate`) and, for the
sensitivities' difference quotients, states close to a base state whose Schur factorisation is
reused (:func:`schur_factors`, :func:`nearby_accelerations`: the one operation here that is not
the same numbers, see there), and the accelerations' parameter derivatives
(:func:`parameter_accelerations`, the elements' kernels run in derivative variants).

An element takes part through :meth:`mbsim.forces.ForceElement.fused_arguments`: its kernel's
name (:data:`KERNELS`), its fixed arrays in the kernel's order and its scalars (and, for the
parameter derivatives, :meth:`~mbsim.forces.ForceElement.fused_parameter_arguments`, the same
for its derivative variants, :class:`ParameterPlan`). A model with an element that has none (or
a driven joint, whose terms depend on time) is evaluated the usual way.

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
    from mbsim.schur import (_constrained, _factor, _row_times, _schur_solve, _substitute,
                             _weighted_rows, schur_project, schur_solve, velocity_residuals)
    from mbsim.step_frames import _compose, _displace, _rotate_rows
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
    ``scalars[s]`` (kernel ``code``) at the states of ``r, a, v, w`` to ``loads``: one row per
    state, or ``V`` rows per state for an element's kernel in V variants (row ``b V + v``,
    :meth:`mbsim.forces.ForceElement.fused_parameter_arguments`)."""
    nb = loads.shape[0]                       # states × variants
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
                          _f1(table, k + 11), r, a, v, w, loads, np.empty((r.shape[0], n)),
                          np.empty((r.shape[0], n)))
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
                    _f2(table, k + 11), np.full(nb // r.shape[0], scalars[s + 1] != 0.0), r, a, v, w,
                    loads)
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
    r, a, v, w, wb = _kinematics(q, u)
    a0 = _free_accelerations(table, scalars, elements, system, r, a, v, w, wb)
    if system[1] < 0:
        udot[:, :] = a0
        return True
    phi, jac, gamma, nu = _joint_terms(table, system[1], r, a, v, w, lam.shape[1])
    plan, bodies = system[2], system[0]
    return schur_solve(a0, jac, phi, gamma, nu, u.reshape((nb, 6 * n)), _i2(table, plan),
                       _i1(table, plan + 1), _i1(table, plan + 2), _i2(table, plan + 3),
                       _i1(table, plan + 4), _i1(table, plan + 5), _f1(table, bodies + 1),
                       _f3(table, bodies + 2), two_alpha, beta2, udot, lam, worst)


@inner
def _kinematics(q, u):
    """``(r, A, v, ω, ω')`` of the B states ``q`` (B, n, 7), ``u`` (B, n, 6)
    (:func:`mbsim.state.kinematics`)."""
    nb, n = q.shape[0], q.shape[1]
    r, v, w, wb = (np.empty((nb, n + 1, 3)), np.empty((nb, n + 1, 3)), np.empty((nb, n + 1, 3)),
                   np.empty((nb, n + 1, 3)))
    a = np.empty((nb, n + 1, 3, 3))
    body_kinematics(q, u, r, a, v, w, wb)
    return r, a, v, w, wb


@inner
def _free_accelerations(table, scalars, elements, system, r, a, v, w, wb):
    """``M⁻¹ g`` (B, 6n) from every element's loads at the kinematics (the Python loop of
    :meth:`mbsim.dynamics.Equations._forces`)."""
    nb, n = r.shape[0], r.shape[1] - 1
    loads = np.zeros((nb, n + 1, 2, 3))
    for e in range(elements.shape[0]):
        _element_loads(elements[e, 0], table, elements[e, 1], scalars, elements[e, 2], r, a, v, w, loads)
    bodies = system[0]
    g, a0 = np.empty((nb, 6 * n)), np.empty((nb, 6 * n))
    _body_forces(loads, a, wb, _f3(table, bodies), _f1(table, bodies + 1), _f3(table, bodies + 2),
                 g, a0)
    return a0


@inner
def _joint_terms(table, joints, r, a, v, w, nc):
    """Φ, Φ_q (as blocks), γ, ν (B, nc), (B, nc, 12) of the joint arrays from table row
    ``joints`` on (:meth:`mbsim.joints.types.JointTable.block_terms`, no drivers)."""
    nb = r.shape[0]
    phi, gamma, nu = np.empty((nb, nc)), np.empty((nb, nc)), np.empty((nb, nc))
    jac = np.empty((nb, nc, 12))
    program, row0 = _i3(table, joints + 6), _i1(table, joints + 9)
    col_i, col_j = _i1(table, joints + 10), _i1(table, joints + 11)
    joint_terms(r, a, v, w, _i1(table, joints), _i1(table, joints + 1), _f2(table, joints + 2),
                _f2(table, joints + 3), _f3(table, joints + 4), _f3(table, joints + 5), program,
                _f1(table, joints + 7), _f3(table, joints + 8), row0, col_i, col_j, phi, jac, gamma,
                nu)
    for k in range(row0.shape[0]):              # the ground's block of a row is not written
        if col_i[k] >= 0 and col_j[k] >= 0:
            continue
        first = 0 if col_i[k] < 0 else 6
        for e in range(program.shape[1]):
            if program[k, e, 0] < 0:
                break
            for b in range(nb):
                for c in range(6):
                    jac[b, row0[k] + e, first + c] = 0.0
    return phi, jac, gamma, nu


@inner
def _project(table, system, a0, gamma, jac, out):
    """:func:`mbsim.schur.schur_project` with the plan's Schur arrays."""
    plan, bodies = system[2], system[0]
    return schur_project(a0, gamma, jac, _i2(table, plan), _i1(table, plan + 1), _i1(table, plan + 2),
                         _i2(table, plan + 3), _i1(table, plan + 4), _i1(table, plan + 5),
                         _f1(table, bodies + 1), _f3(table, bodies + 2), out)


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
    if system[1] >= 0:
        r, a, vel, w, _ = _kinematics(q1.reshape(1, n, 7), u1.reshape(1, n, 6))
        phi, jac, gamma, nu = _joint_terms(table, system[1], r, a, vel, w, nc)
        rhs = np.zeros((1, 2, m))
        targets = np.empty((1, 2, nc))
        for k in range(m):
            rhs[0, 1, k] = u1[k // 6, k % 6]
        for k in range(nc):
            targets[0, 0, k] = -phi[0, k]
            targets[0, 1, k] = nu[0, k]
        out = np.empty((1, 2, m))
        if not _project(table, system, rhs, targets, jac, out):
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


@entry("b1(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], f8, f8, i8, f8[:, ::1], f8[:, ::1], "
       "f8[:, ::1], i8[::1], i8[::1], i8[::1], i8[::1], i8[::1], i8, f8[:, ::1], f8[:, ::1])")
def difference_jacobian(table, scalars, elements, system, two_alpha, beta2, nc, q, v, acc0, member,
                        member_color, row, col, col_color, colors, kx, ku):
    """:meth:`mbsim.stepper.LocalStepper.difference_jacobian` of a model evaluated by the plan,
    in one call with the same numbers: forward differences of the global accelerations ``acc0``
    (n, 6) at positions ``q`` (n, 7), global velocities ``v`` (n, 6), each colour's bodies
    perturbed together in each of their six position and six velocity coordinates (the
    colouring ``member``, ``member_color``, ``row``, ``col``, ``col_color`` of ``colors``
    colours, :func:`mbsim.stepper._coloring`); the velocity columns at the one position with one
    Schur factorisation (:meth:`mbsim.dynamics.Equations.accelerations_at_position`). Writes
    ``kx``, ``ku`` (6n, 6n, zero on entry); False if a Schur complement is singular."""
    n = q.shape[0]
    m = 6 * n
    nb = 6 * colors
    step_x, step_v = np.empty((n, 6)), np.empty((n, 6))
    for b in range(n):
        for c in range(6):
            step_x[b, c] = 1e-7 * (1.0 + abs(q[b, c])) if c < 3 else 1e-7 * 1.0
            step_v[b, c] = 1e-7 * (1.0 + abs(v[b, c]))
    dx = np.zeros((nb * n, 6))                  # rows (colour, coordinate, body)
    dv = np.empty((nb * n, 6))
    for k in range(nb * n):
        for c in range(6):
            dv[k, c] = v[k % n, c]
    for p in range(member.shape[0]):
        b, colour = member[p], member_color[p]
        for c in range(6):
            dx[(6 * colour + c) * n + b, c] = step_x[b, c]
            dv[(6 * colour + c) * n + b, c] += step_v[b, c]
    # position columns: q ⊕ X at the step's velocities
    qx, ux = np.empty((nb * n, 7)), np.empty((nb * n, 6))
    _compose(q, dx, qx)
    vx = np.empty((nb * n, 6))
    for k in range(nb * n):
        for c in range(6):
            vx[k, c] = v[k % n, c]
    _rotate_rows(qx, vx, ux, True)
    udot = np.empty((nb, m))
    if not evaluate(table, scalars, elements, system, qx.reshape(nb, n, 7), ux.reshape(nb, n, 6),
                    two_alpha, beta2, udot, np.empty((nb, nc)), np.zeros(2)):
        return False
    acc_x = np.empty((nb * n, 6))
    _rotate_rows(qx, udot.reshape(nb * n, 6), acc_x, False)
    # velocity columns: the step's positions, perturbed velocities
    uv = np.empty((nb * n, 6))
    _rotate_rows(q, dv, uv, True)
    qv = np.empty((nb, n, 7))
    for k in range(nb):
        qv[k] = q
    r, a, vel, w, wb = _kinematics(qv, uv.reshape(nb, n, 6))
    a0 = _free_accelerations(table, scalars, elements, system, r, a, vel, w, wb)
    acc_v = np.empty((nb * n, 6))
    if system[1] < 0:
        _rotate_rows(q, a0.reshape(nb * n, 6), acc_v, False)
    else:
        phi, jac, gamma, nu = _joint_terms(table, system[1], r, a, vel, w, nc)
        residual = np.empty((nb, nc))
        velocity_residuals(jac, nu, uv.reshape(nb, m), _i2(table, system[2]), residual)
        targets = np.empty((1, nb, nc))
        for k in range(nb):
            for e in range(nc):
                targets[0, k, e] = gamma[k, e] - two_alpha * residual[k, e] - beta2 * phi[k, e]
        out = np.empty((1, nb, m))
        if not _project(table, system, a0.reshape(1, nb, m), targets, jac[:1].copy(), out):
            return False
        _rotate_rows(q, out.reshape(nb * n, 6), acc_v, False)
    for p in range(row.shape[0]):
        i_body, j_body, colour = row[p], col[p], col_color[p]
        for i in range(6):
            for k in range(6):
                state = (6 * colour + k) * n + i_body
                kx[6 * i_body + i, 6 * j_body + k] = (acc_x[state, i] - acc0[i_body, i]) / step_x[j_body, k]
                ku[6 * i_body + i, 6 * j_body + k] = (acc_v[state, i] - acc0[i_body, i]) / step_v[j_body, k]
    return True


@inner
def _cross(a, b):
    """``a × b`` of two 3-vectors as :func:`mbsim.rotations.cross` forms it."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@entry("b1(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], f8, f8, i8, f8[:, ::1], f8[:, ::1], "
       "f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1])")
def projected_sensitivities(table, scalars, elements, system, two_alpha, beta2, nc, q1, v1, q, v,
                            xi, eta, xi_out, eta_out):
    """Sensitivities ``(ξ, η)`` (k, n, 6) (global ``(δr, δφ)`` and ``(δṙ, δω)``) at an
    unprojected step end ``(q1, v1)`` mapped through the derivative of the projection to the
    projected end ``(q, v)`` (global velocities), into ``xi_out``, ``eta_out``: what
    :meth:`mbsim.sensitivity.SensitivityReplay._projected` does with
    :meth:`mbsim.dynamics.Equations.projection_derivative`, call by call, with the same numbers
    (body frames, the difference quotient of the velocity residuals along each ``ξ``, one Schur
    factorisation for the 2k right-hand sides). False if the Schur complement is singular."""
    k, n = xi.shape[0], q1.shape[0]
    m = 6 * n
    u1 = np.empty((n, 6))
    _rotate_rows(q1, v1, u1, True)
    xb, ub = np.empty((k, n, 6)), np.empty((k, n, 6))
    _rotate_rows(q1, xi.reshape(k * n, 6), xb.reshape(k * n, 6), True)
    _rotate_rows(q1, eta.reshape(k * n, 6), ub.reshape(k * n, 6), True)
    for p in range(k):
        for b in range(n):
            c = _cross(xb[p, b, 3:], u1[b, 3:])
            for i in range(3):
                ub[p, b, 3 + i] = ub[p, b, 3 + i] - c[i]
    if system[1] >= 0 and k > 0:
        sigma = np.empty(k)
        states = np.empty((k + 1, n, 7))
        states[0] = q1
        step = np.empty((n, 6))
        for p in range(k):
            size = 0.0
            for b in range(n):
                for c6 in range(6):
                    size = max(size, abs(xb[p, b, c6]))
            sigma[p] = 1e-7 / (size if size > 0 else 1.0)
            for b in range(n):
                for c6 in range(6):
                    step[b, c6] = sigma[p] * xb[p, b, c6]
            _displace(q1, step, states[p + 1])
        velocities = np.empty((k + 1, n, 6))
        for s in range(k + 1):
            velocities[s] = u1
        r, a, vel, w, _ = _kinematics(states, velocities)
        phi, jac, gamma, nu = _joint_terms(table, system[1], r, a, vel, w, nc)
        residual = np.empty((k + 1, nc))
        velocity_residuals(jac, nu, velocities.reshape(k + 1, m), _i2(table, system[2]), residual)
        rhs = np.empty((1, 2 * k, m))
        targets = np.zeros((1, 2 * k, nc))
        for p in range(k):
            for e in range(m):
                rhs[0, p, e] = xb[p, e // 6, e % 6]
                rhs[0, k + p, e] = ub[p, e // 6, e % 6]
            for e in range(nc):
                targets[0, k + p, e] = -((residual[p + 1, e] - residual[0, e]) / sigma[p])
        out = np.empty((1, 2 * k, m))
        if not _project(table, system, rhs, targets, jac[:1].copy(), out):
            return False
        for p in range(k):
            for e in range(m):
                xb[p, e // 6, e % 6] = out[0, p, e]
                ub[p, e // 6, e % 6] = out[0, k + p, e]
    _rotate_rows(q, xb.reshape(k * n, 6), xi_out.reshape(k * n, 6), False)
    _rotate_rows(q, ub.reshape(k * n, 6), eta_out.reshape(k * n, 6), False)
    for p in range(k):
        for b in range(n):
            c = _cross(xi_out[p, b, 3:], v[b, 3:])
            for i in range(3):
                eta_out[p, b, 3 + i] = eta_out[p, b, 3 + i] + c[i]
    return True


@entry("b1(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], f8[:, :, ::1], f8[:, :, ::1], "
       "f8[:, :, ::1])")
def schur_factors(table, scalars, elements, system, q, u, factors):
    """The envelope Cholesky factors (:func:`mbsim.schur._factor`, reordered rows) of the Schur
    complements ``Φ_q M⁻¹ Φ_qᵀ`` at the B states ``q``, ``u`` into ``factors`` (B, nc, nc), for
    :func:`nearby_accelerations`; False if one is singular."""
    nb, n = q.shape[0], q.shape[1]
    nc = factors.shape[1]
    r, a, v, w, _ = _kinematics(q, u)
    _, jac, _, _ = _joint_terms(table, system[1], r, a, v, w, nc)
    plan, bodies = system[2], system[0]
    jm = np.zeros((nc, 2, 6))
    for b in range(nb):
        _weighted_rows(jac, b, _i2(table, plan), _f1(table, bodies + 1), _f3(table, bodies + 2), jm)
        if not _factor(jac, b, jm, _i1(table, plan + 2), _i2(table, plan + 3), _i1(table, plan + 4),
                       _i1(table, plan + 5), factors[b]):
            return False
    return True


@entry("void(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], f8, f8, f8[:, :, ::1], f8[:, :, ::1], "
       "i8[::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1])")
def nearby_accelerations(table, scalars, elements, system, two_alpha, beta2, q, u, base, lam0,
                         factors, udot):
    """Constrained accelerations ``udot`` (B, 6n) of B states ``q``, ``u`` each close to one of
    a few base states, ``base`` (B,) its index, whose multipliers ``lam0`` (S, nc) and Schur
    factors ``factors`` (S, nc, nc) (:func:`schur_factors`) are known: λ is one correction of
    the base's, ``λ = λ_0 + S_0⁻¹ (r − S λ_0)`` (``S``, ``r`` the state's own Schur complement
    and right-hand side, as :func:`mbsim.schur.schur_solve` forms them), instead of a
    factorisation of ``S``. Its error, ``(I − S_0⁻¹ S)(λ − λ_0)``, is second order in the
    distance from the base: for the sensitivities' difference quotients (states a relative
    1e-7 apart) it is of the order of their own truncation error."""
    _nearby(table, scalars, elements, system, two_alpha, beta2, q, u, base, lam0, factors, udot)


@inner
def _nearby(table, scalars, elements, system, two_alpha, beta2, q, u, base, lam0, factors, udot):
    """:func:`nearby_accelerations` (its arguments), inside other kernels."""
    nb, n = q.shape[0], q.shape[1]
    m = 6 * n
    r, a, v, w, wb = _kinematics(q, u)
    a0 = _free_accelerations(table, scalars, elements, system, r, a, v, w, wb)
    if system[1] < 0:
        udot[:, :] = a0
        return
    nc = lam0.shape[1]
    phi, jac, gamma, nu = _joint_terms(table, system[1], r, a, v, w, nc)
    plan, bodies = system[2], system[0]
    row_cols, order, first = _i2(table, plan), _i1(table, plan + 1), _i1(table, plan + 2)
    inv_mass, inv_inertia = _f1(table, bodies + 1), _f3(table, bodies + 2)
    uf = u.reshape((nb, m))
    jm = np.zeros((nc, 2, 6))
    y, residual = np.empty(nc), np.empty(nc)
    moved = np.empty((nb, m))                 # −M⁻¹ Φ_qᵀ λ_0 of each state
    zero = np.zeros(m)
    for b in range(nb):
        s = base[b]
        _weighted_rows(jac, b, row_cols, inv_mass, inv_inertia, jm)
        for e in range(nc):
            y[e] = lam0[s, order[e]]
        _constrained(zero, jm, order, row_cols, y, moved[b])
        for p in range(nc):
            vel = _row_times(jac, b, p, row_cols, uf, -nu[b, p])
            rhs = _row_times(jac, b, p, row_cols, a0, 0.0) - (gamma[b, p] - two_alpha * vel - beta2 * phi[b, p])
            residual[p] = _row_times(jac, b, p, row_cols, moved, rhs)      # r − S λ_0
        for e in range(nc):
            y[e] = residual[order[e]]
        _substitute(factors[s], first, y)
        for e in range(nc):
            y[e] += lam0[s, order[e]]
        _constrained(a0[b], jm, order, row_cols, y, udot[b])


@entry("b1(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], i8[:, ::1], f8[::1], i8[:, ::1], "
       "f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1])")
def parameter_accelerations(table, scalars, elements, system, dtable, dscalars, delements, combine,
                            q, u, factors, out):
    """``∂u̇/∂θ_k`` (B, K, 6n) of B states ``q``, ``u`` (B, n, 7), (B, n, 6) for K combinations
    ``θ_k`` of the parameters, positions and velocities held, into ``out``: the derivative
    elements (``dtable, dscalars, delements``: :class:`ParameterPlan`, each row ``(kernel, table
    row, scalar offset, variants V, first column)``) add ``∂(loads)/∂p_c`` for their columns c,
    ``combine`` (K, columns) sums them per θ_k, and with ``∂g/∂θ = [∂f ; Aᵀ ∂n]`` (the gyroscopic
    term does not depend on the parameters), ``∂a0 = M⁻¹ ∂g/∂θ``,

        ∂u̇/∂θ = ∂a0 − M⁻¹ Φ_qᵀ S⁻¹ Φ_q ∂a0

    with the states' Schur factors ``factors`` (B, nc, nc) (:func:`schur_factors`; Φ, Φ_q, γ do
    not depend on the force parameters). The model's plan ``table, scalars, elements, system``
    gives the bodies' masses and the joints. False if a derivative element is not known."""
    nb, n = q.shape[0], q.shape[1]
    r, a, v, w, _ = _kinematics(q, u)
    da0 = np.empty((nb, combine.shape[0], 6 * n))
    if not _parameter_free_accelerations(table, system, dtable, dscalars, delements, combine, r, a,
                                         v, w, da0):
        return False
    if system[1] < 0:
        out[:, :, :] = da0
        return True
    jac = _joint_terms(table, system[1], r, a, v, w, factors.shape[1])[1]
    _parameter_projection(table, system, jac, factors, da0, out)
    return True


@inner
def _parameter_free_accelerations(table, system, dtable, dscalars, delements, combine, r, a, v, w,
                                  da0):
    """``∂a0/∂θ_k = M⁻¹ ∂g/∂θ_k`` (B, K, 6n) into ``da0`` at the kinematics (the first half of
    :func:`parameter_accelerations`, its arguments); False if a derivative element is not
    known."""
    nb, n = r.shape[0], r.shape[1] - 1
    count, kk = combine.shape[1], combine.shape[0]
    dloads = np.zeros((nb, count, n + 1, 2, 3))
    for e in range(delements.shape[0]):
        code, row, s, variants, column = (delements[e, 0], delements[e, 1], delements[e, 2],
                                          delements[e, 3], delements[e, 4])
        if code < 0 or code > DRIVE:
            return False
        part = np.zeros((nb * variants, n + 1, 2, 3))
        _element_loads(code, dtable, row, dscalars, s, r, a, v, w, part)
        for b in range(nb):
            for j in range(variants):
                dloads[b, column + j] = part[b * variants + j]
    bodies = system[0]
    inertia, inv_mass, inv_inertia = _f3(table, bodies), _f1(table, bodies + 1), _f3(table, bodies + 2)
    sums = np.zeros((1, n + 1, 2, 3))         # ∂f, ∂n of each body for one combination
    still, g = np.zeros((1, n + 1, 3)), np.empty((1, 6 * n))     # no gyroscopic term: ω' = 0
    for b in range(nb):
        for c in range(kk):
            sums[:, :, :, :] = 0.0
            for col in range(count):
                weight = combine[c, col]
                if weight != 0.0:
                    for i in range(n):
                        for x in range(3):
                            sums[0, i, 0, x] += weight * dloads[b, col, i, 0, x]
                            sums[0, i, 1, x] += weight * dloads[b, col, i, 1, x]
            _body_forces(sums, a[b:b + 1], still, inertia, inv_mass, inv_inertia, g, da0[b, c:c + 1])
    return True


@inner
def _parameter_projection(table, system, jac, factors, da0, out):
    """``∂u̇/∂θ = ∂a0 − M⁻¹ Φ_qᵀ S⁻¹ Φ_q ∂a0`` (B, K, 6n) into ``out`` with the constraint rows
    ``jac`` (B, nc, 12) and the Schur factors ``factors`` (B, nc, nc) (the second half of
    :func:`parameter_accelerations`)."""
    nb, kk, nc = da0.shape[0], da0.shape[1], factors.shape[1]
    plan, bodies = system[2], system[0]
    inv_mass, inv_inertia = _f1(table, bodies + 1), _f3(table, bodies + 2)
    row_cols, order, first = _i2(table, plan), _i1(table, plan + 1), _i1(table, plan + 2)
    jm = np.zeros((nc, 2, 6))
    y = np.empty(nc)
    for b in range(nb):
        _weighted_rows(jac, b, row_cols, inv_mass, inv_inertia, jm)
        state_jac = jac[b:b + 1]
        for c in range(kk):
            for e in range(nc):                                       # Φ_q ∂a0, reordered
                y[e] = _row_times(state_jac, 0, order[e], row_cols, da0[b, c:c + 1], 0.0)
            _substitute(factors[b], first, y)
            _constrained(da0[b, c], jm, order, row_cols, y, out[b, c])


@entry("i8(i8[:, ::1], f8[::1], i8[:, ::1], i8[::1], i8[:, ::1], f8[::1], i8[:, ::1], "
       "f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8, f8, f8[:, ::1], f8[:, ::1], f8[:, :, ::1], "
       "f8[:, :, ::1])")
def stage_terms(table, scalars, elements, system, dtable, dscalars, delements, combine, q, u,
                two_alpha, beta2, udot, lam, factors, out):
    """What the sensitivities need of their stage states, in one call: the B states' constrained
    accelerations ``udot`` (B, 6n) and multipliers ``lam`` (B, nc) (:func:`constrained_accelerations`
    with Baumgarte terms ``two_alpha``, ``beta2``), their Schur factors ``factors`` (B, nc, nc)
    (:func:`schur_factors`) and the parameter derivatives ``out`` (B, K, 6n) of
    :func:`parameter_accelerations` (its ``dtable, dscalars, delements, combine``) — the
    kinematics and the joint terms evaluated once, each state's Schur complement factored once.
    The same numbers as those three calls. Returns 0, 1 if a Schur complement is singular, 2 if
    a derivative element is not known."""
    nb, n = q.shape[0], q.shape[1]
    r, a, v, w, wb = _kinematics(q, u)
    a0 = _free_accelerations(table, scalars, elements, system, r, a, v, w, wb)
    da0 = np.empty((nb, combine.shape[0], 6 * n))
    if not _parameter_free_accelerations(table, system, dtable, dscalars, delements, combine, r, a,
                                         v, w, da0):
        return 2
    if system[1] < 0:
        udot[:, :] = a0
        out[:, :, :] = da0
        return 0
    phi, jac, gamma, nu = _joint_terms(table, system[1], r, a, v, w, lam.shape[1])
    plan, bodies = system[2], system[0]
    if not _schur_solve(a0, jac, phi, gamma, nu, u.reshape((nb, 6 * n)), _i2(table, plan),
                        _i1(table, plan + 1), _i1(table, plan + 2), _i2(table, plan + 3),
                        _i1(table, plan + 4), _i1(table, plan + 5), _f1(table, bodies + 1),
                        _f3(table, bodies + 2), two_alpha, beta2, udot, lam, np.zeros(2), factors):
        return 1
    _parameter_projection(table, system, jac, factors, da0, out)
    return 0


class Plan:
    """The fixed arrays of one model at one parameter vector, as :func:`constrained_accelerations`
    reads them: built from the elements' :meth:`~mbsim.forces.ForceElement.fused_arguments`, the
    bodies' mass properties, the joint table and the Schur complement's plan (None, None
    without joints), with the number of constraint rows ``nc`` and the Baumgarte terms
    ``two_alpha`` = 2α and ``beta2`` = β²."""

    def __init__(self, parts, bodies, joints, schur, nc, two_alpha, beta2):
        arrays, elements, scalars = _packed(parts)
        system = []
        for group in (bodies, joints, schur):
            system.append(len(arrays) if group is not None else -1)
            arrays += list(group or ())
        self._arrays = tuple(_checked(x) for x in arrays)
        self.table = _table(self._arrays)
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


class ParameterPlan:
    """The derivative elements of :func:`parameter_accelerations` for one model at one parameter
    vector and one list of parameters: ``parts`` the elements'
    :meth:`~mbsim.forces.ForceElement.fused_parameter_arguments`, ``variants`` their numbers of
    variants and ``columns`` the first parameter column of each (their arrays kept alive here)."""

    def __init__(self, parts, variants, columns):
        arrays, elements, scalars = _packed(parts)
        self._arrays = tuple(_checked(x) for x in arrays)
        self.table = _table(self._arrays)
        self.scalars = np.array(scalars, dtype=float)
        self.elements = np.array([row + (v, c) for row, v, c in zip(elements, variants, columns)],
                                 dtype=np.int64).reshape(-1, 5)


def _packed(parts):
    """The arrays, element rows ``(kernel code, first table row, first scalar)`` and scalars of
    elements' ``(kernel, arrays, scalars)`` parts, in order."""
    arrays, elements, scalars = [], [], []
    for kernel, element_arrays, element_scalars in parts:
        elements.append((KERNELS[kernel], len(arrays), len(scalars)))
        arrays += element_arrays
        scalars += [float(x) for x in element_scalars]
    return arrays, elements, scalars


def _table(arrays):
    """The kernels' table of ``arrays``: per array its address and up to four axis lengths."""
    return np.array([(x.ctypes.data,) + x.shape + (0,) * (4 - x.ndim) for x in arrays],
                    dtype=np.int64).reshape(-1, 5)


def _checked(x):
    """``x`` as the kernel reads it: C-contiguous float64 or int64, at most four axes."""
    if not (isinstance(x, np.ndarray) and x.dtype in (np.float64, np.int64) and x.flags.c_contiguous
            and x.ndim <= 4):
        raise TypeError(f"a fused kernel array must be C-contiguous float64 or int64, got "
                        f"{getattr(x, 'dtype', type(x))} {getattr(x, 'shape', '')}")
    return x
