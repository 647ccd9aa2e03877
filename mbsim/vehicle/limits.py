"""A ride's default tolerances and accepted ranges, apart from the ride so that the command line
(``mbsim --help``, option checks) reads them without loading the solver."""

RTOL = 1e-3
ATOL = 1e-5
"""Default integrator tolerances of a ride (atol in SI units of each state component). Against a
run at tolerances 100× tighter, the 90 km/h ten-bump bushing ride at these differs by 0.03 % RMS
in chassis z, 0.06 % in vertical and 0.04 % in roll acceleration and 0.13 % in RB1 radial
deformation, peaks by 0.09 % or less (``benchmarks/ride.py`` prints this comparison). Finite-difference sensitivities
need tighter ones (the pipeline's rides run at 1e-4 / 1e-6)."""

SPEED_RANGE = (1.0 / 3.6, 250.0 / 3.6)
"""m/s: speeds a ride accepts (1 to 250 km/h); with roads of at most 5 km a ride lasts at most 5 h."""
MAX_T_END = 3600.0
"""s: the longest ``t_end`` a ride accepts."""
