"""Tyre model: static deflection, lift-off, enveloping, slip forces, smoothness."""

import numpy as np
import pytest

from mbsim.vehicle.road import Bump, Road
from mbsim.vehicle.tire import TireParams, TireSet, evaluate

P = TireParams(radius=0.3186, vertical_stiffness=310526.3, vertical_damping=186.49,
               damping_ramp=0.001, envelope_half_length=0.2, samples=21, friction=0.85,
               rolling_resistance=0.01, cornering_stiffness=16.0, slip_stiffness=20.0,
               shape_lateral=1.3, shape_longitudinal=1.65, low_speed=1.0)
FLAT = Road(name="flat", length=100.0, settling_distance=1.0, lateral_ramp=0.1)
BUMP = Road(name="bump", length=100.0, settling_distance=1.0, lateral_ramp=0.1,
            bumps=(Bump(x_start=5.0, length=1.0, height=0.1, y_min=0.2, y_max=1.5),))
Y = np.array([0.0, 1.0, 0.0])


def _eval(road, centre, velocity=(0, 0, 0), omega=(0, 0, 0), axis=Y, params=P):
    c = np.atleast_2d(np.asarray(centre, float))
    n = len(c)
    tires = TireSet.from_params([f"w{i}" for i in range(n)], [params] * n)
    rep = lambda a: np.broadcast_to(np.asarray(a, float), (n, 3))
    return evaluate(tires, road, c, rep(axis), rep(velocity), rep(omega))


def test_static_deflection_is_load_over_stiffness():
    loads = np.array([2000.0, 3590.0, 5000.0])
    dz = loads / P.vertical_stiffness
    centres = np.column_stack([np.zeros(3), np.full(3, 0.74), P.radius - dz])
    out = _eval(FLAT, centres)
    assert np.allclose(out.fz, loads, rtol=1e-12)
    assert np.allclose(out.force[:, 2], loads, rtol=1e-12)
    assert np.allclose(out.force[:, :2], 0.0, atol=1e-9)
    assert np.allclose(out.point[:, 2], 0.0, atol=1e-12)       # contact on the road surface
    assert np.allclose(out.rolling_radius, P.radius - dz / 3)


def test_cambered_wheel_deflection_follows_the_disc_geometry():
    gamma = 0.05                                    # camber (rad): spin axis tilted in the y-z plane
    axis = np.array([0.0, np.cos(gamma), np.sin(gamma)])
    h = 0.31
    out = _eval(FLAT, [0.0, 0.74, h], axis=axis)
    # lowest point of a tilted disc of radius R is R cos(gamma) below the centre
    assert np.isclose(out.deflection[0], P.radius * np.cos(gamma) - h, rtol=1e-12)


def test_lift_off_gives_exactly_zero_force_and_moment():
    out = _eval(FLAT, [0.0, 0.74, P.radius + 1e-4], velocity=(25.0, 0.3, -2.0), omega=(0.0, 70.0, 0.0))
    assert out.fz[0] == 0.0 and np.all(out.force == 0.0) and np.all(out.moment == 0.0)
    # in contact but separating fast: the damper may not pull (no tension)
    out = _eval(FLAT, [0.0, 0.74, P.radius - 5e-4], velocity=(0.0, 0.0, 20.0))
    assert out.fz[0] == 0.0


def test_contact_force_rises_before_the_centre_is_above_the_bump():
    h = P.radius - 3590.0 / P.vertical_stiffness
    xs = np.array([4.75, 4.82, 4.86, 4.9, 4.95, 5.0])   # centre still before the bump start (x = 5)
    out = _eval(BUMP, np.column_stack([xs, np.full_like(xs, 0.74), np.full_like(xs, h)]))
    assert np.isclose(out.fz[0], 3590.0, rtol=1e-9)  # window (0.2 m) does not reach the bump yet
    assert np.all(np.diff(out.fz[1:]) > 0) and out.fz[-1] > 3590.0 * 1.05
    # the enveloped bump pushes the wheel backwards on its rising flank
    assert out.force[-1, 0] < 0.0


@pytest.mark.parametrize("which", ["lateral", "longitudinal"])
def test_slip_force_is_odd_and_starts_with_the_slip_stiffness(which):
    v = 25.0
    h = P.radius - 3590.0 / P.vertical_stiffness
    small = 1e-5
    r_e = P.radius - (P.radius - h) / 3
    big_v = np.hypot(v, P.low_speed)
    if which == "lateral":
        slips = np.array([-0.2, -small, small, 0.2])           # tan(alpha) = vy / V
        outs = [_eval(FLAT, [0, 0.74, h], velocity=(v, s * big_v, 0), omega=(0, v / r_e, 0)) for s in slips]
        f = np.array([o.fy[0] for o in outs])
        slope = P.cornering_stiffness
        measured = np.array([o.alpha[0] for o in outs])
    else:
        slips = np.array([-0.2, -small, small, 0.2])
        outs = [_eval(FLAT, [0, 0.74, h], velocity=(v, 0, 0), omega=(0, (v + s * big_v) / r_e, 0)) for s in slips]
        f = np.array([o.fx[0] for o in outs])
        slope = -P.slip_stiffness
        measured = np.array([o.kappa[0] for o in outs])
    fz = outs[0].fz[0]
    assert np.allclose(measured, np.arctan(slips) if which == "lateral" else slips, rtol=1e-9)
    assert np.isclose(f[0], -f[3], rtol=1e-12) and np.isclose(f[1], -f[2], rtol=1e-12)
    assert np.isclose(f[2] / measured[2], -slope * fz, rtol=1e-6)
    assert abs(f[3]) < P.friction * fz          # saturates below the friction limit


def test_forces_are_smooth_functions_of_the_centre_position():
    """Central differences of F_z along x (over the bump flank) converge at second order."""
    h = P.radius - 3590.0 / P.vertical_stiffness
    x0 = np.array([4.9, 5.13, 5.4])
    def fz(x):
        return _eval(BUMP, np.column_stack([x, np.full_like(x, 0.74), np.full_like(x, h)])).fz
    d1 = (fz(x0 + 1e-3) - fz(x0 - 1e-3)) / 2e-3
    d2 = (fz(x0 + 5e-4) - fz(x0 - 5e-4)) / 1e-3
    d3 = (fz(x0 + 2.5e-4) - fz(x0 - 2.5e-4)) / 5e-4
    ratio = np.abs(d1 - d2) / np.maximum(np.abs(d2 - d3), 1e-12)
    assert np.all(np.abs(d2) > 1e3) and np.all(ratio > 3.0)       # ~4 for a C² function


def test_effective_road_sums_every_bump_that_the_window_reaches():
    """The tyre samples the road only for the bumps whose x-span meets its window: its deflection
    equals the one from the window sum over the whole road (Road.height_and_gradient at every
    sample), for straight and yawed wheels entering, on, between and leaving bumps of several
    lengths, lateral bands and overlaps in x."""
    road = Road(name="bumps", length=100.0, settling_distance=1.0, lateral_ramp=0.1, bumps=(
        Bump(x_start=5.0, length=1.0, height=0.1, y_min=0.2, y_max=1.5),
        Bump(x_start=5.3, length=0.2, height=0.05, y_min=-1.5, y_max=0.05),
        Bump(x_start=6.1, length=0.3, height=0.08, y_min=0.2, y_max=1.5),
        Bump(x_start=9.0, length=2.0, height=0.02, y_min=-1.5, y_max=1.5)))
    xs = np.linspace(4.5, 11.5, 71)
    for yaw, y in ((0.0, 0.74), (0.0, 0.1), (0.4, 0.74), (-0.3, -0.2)):
        axis = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
        centres = np.column_stack([xs, np.full_like(xs, y), np.full_like(xs, 0.30)])
        out = _eval(road, centres, axis=axis)
        tires = TireSet.from_params(["w"], [P])
        heading = np.cross(axis, [0.0, 0.0, 1.0])
        heading /= np.linalg.norm(heading)
        px = centres[:, :1] + tires.offsets[0] * heading[0]
        py = centres[:, 1:2] + tires.offsets[0] * heading[1]
        z, zx, zy = road.height_and_gradient(px, py)
        z_e, gx, gy = (np.sum(tires.weights[0] * f, axis=1) for f in (z, zx, zy))
        normal = np.column_stack([-gx, -gy, np.ones_like(gx)])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        r_hat = normal - (normal @ axis)[:, None] * axis
        r_hat /= np.linalg.norm(r_hat, axis=1, keepdims=True)
        expected = P.radius * np.sum(r_hat * normal, axis=1) - (centres[:, 2] - z_e) * normal[:, 2]
        assert np.allclose(out.deflection, expected, rtol=0.0, atol=1e-13)
        assert np.ptp(z_e) > 0.01                       # the sweep does meet the bumps
