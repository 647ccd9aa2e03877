"""When a ride has settled: the chassis rates have stayed below bounds for a hold time.

A road with a ``[road.settling]`` criterion (:class:`mbsim.vehicle.road.Settling`) ends its ride
early: the run is integrated in pieces of :data:`CHECK_FRACTION` × ``hold`` s once the rear tyres'
enveloping windows have left the last bump (time ``t_pass``), and stops at the first piece end
``t`` with ``t − hold ≥ t_pass`` at which, at every output time in ``[t − hold, t]``,

    |v_z| < vertical_velocity   (chassis CoM, global z, m/s),
    |ω_y| < pitch_rate,  |ω_x| < roll_rate   (chassis body axes, rad/s).

The road's ``settling_distance`` stays the hard limit: the ride never runs past the time the rear
axle is that far beyond the last bump.
"""

from __future__ import annotations

import numpy as np

from mbsim.vehicle.road import Settling

CHECK_FRACTION = 0.25
"""The criterion is checked every ``CHECK_FRACTION × hold`` s (the ride overshoots the first
settled time by less than that)."""


def settled(times: np.ndarray, vz: np.ndarray, pitch_rate: np.ndarray, roll_rate: np.ndarray,
            criterion: Settling, t_pass: float) -> bool:
    """True if the bounds of ``criterion`` held over the last ``hold`` s of the outputs and that
    window starts at or after ``t_pass`` (s). Arrays (k,): output times (s), chassis ``v_z``
    (m/s), pitch and roll rates (rad/s)."""
    t = times[-1]
    if t - criterion.hold < t_pass - 1e-12:
        return False
    window = times >= t - criterion.hold - 1e-12
    return bool(np.all(np.abs(vz[window]) < criterion.vertical_velocity)
                and np.all(np.abs(pitch_rate[window]) < criterion.pitch_rate)
                and np.all(np.abs(roll_rate[window]) < criterion.roll_rate))
