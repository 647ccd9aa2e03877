"""The shipped bushings: valid files, up-to-date tables, usual stiffness ranges, and a fresh
coarse FE run that reproduces each shipped table.

The tables in ``data/bushings/<name>.table.json`` come from the default meshes of the files
(``make curves`` / ``fecharac curves`` then ``fecharac fit``). The fresh run here uses each mesh
scaled by 2/3 (e.g. 4 × 17 × 6 instead of 6 × 26 × 9) and 3 increments. Trilinear hexahedra
converge from above, and at that size the measured discretisation error was −0.2 … +5.5 % of the
force over 3 mm (radial ≈ +4.6 %, conical ≈ +3.5 %, spherical ≈ +5 %); it grows with the
strain, and over the ranges the rides need it reaches +8.9 % (rb2 radial at 9 mm, 45 % of its
20 mm rubber wall) and +7.3 % (sb spherical at 3.5 mm): the stated tolerance is 10 %.
"""

import hashlib
from pathlib import Path

import numpy as np
import pytest

from fecharac.config import load_bushing
from fecharac.loadcases import CASES_OF_KIND, BondedBushing, LoadCase, run_case
from fecharac.mesh import build_mesh
from bushride.table import read_table

DATA = Path(__file__).resolve().parents[1] / "data" / "bushings"
BUSHINGS = sorted(DATA.glob("*.toml"))
TOLERANCE = 0.10
COARSENING = 2 / 3

# usual ranges for such parts (issue §7), in N/m and N·m/rad
RANGES = {"radial": (1e6, 10e6), "axial": (0.2e6, 2e6),
          "conical": (5 * 180 / np.pi, 100 * 180 / np.pi)}


def test_the_vehicle_bushings_are_shipped():
    assert {p.stem for p in BUSHINGS} == {"rb1", "rb2", "rb3", "sb"}


@pytest.mark.parametrize("path", BUSHINGS, ids=lambda p: p.stem)
def test_shipped_table_is_current_and_in_range(path):
    spec = load_bushing(path)
    table = read_table(path.with_suffix(".table.json"))
    assert table.bushing == spec.name
    assert table.provenance["input_hash"] == hashlib.sha256(path.read_bytes()).hexdigest(), \
        f"{path.name} changed since its table was made: regenerate it (docs/bushing-file.md)"
    assert set(table.laws) == {c.case.value for c in spec.cases}       # every case, computed
    axisymmetric = set(CASES_OF_KIND[spec.geometry.kind]) - {LoadCase.RADIAL_Y, LoadCase.CONICAL_Y}
    assert {c.case for c in spec.cases} == axisymmetric                # the y cases repeat x
    for case in spec.cases:
        law = table.law(case.case.value)
        assert law.reach == pytest.approx(case.maximum)
        assert max(table.fit_errors[case.case.value], 0.0) < 0.005
        low, high = RANGES.get(case.case.value, (0.0, np.inf))
        assert low < law.initial_stiffness < high, (case.case.value, law.initial_stiffness)


@pytest.mark.slow
@pytest.mark.parametrize("path", BUSHINGS, ids=lambda p: p.stem)
def test_fresh_coarse_run_reproduces_shipped_table(path):
    spec = load_bushing(path)
    table = read_table(path.with_suffix(".table.json"))
    bushing = BondedBushing.build(build_mesh(spec.geometry, spec.mesh.refined(COARSENING)),
                                  spec.material)
    for case in spec.cases:
        result = run_case(bushing, case.case, case.maximum, 3, spec.solver)
        assert result.success, result.path.message
        x, f = result.curve.abscissa[1:], result.curve.values[1:]
        np.testing.assert_allclose(f, table.law(case.case.value).force(x), rtol=TOLERANCE,
                                   err_msg=f"{path.name}: case {case.case.value}")


# --- the shipped tables cover the shipped rides ---------------------------------------------
# Every component of a vehicle bushing fed by a shipped table, and which table and case feeds it
# (pipeline.coverage); the rides must stay within each law's FE range (its last knot), where the
# law is FE data and not a linear extrapolation.
FE_OF = {"RB1": "rb1", "RB2": "rb2", "RB3": "rb3", "SB": "sb"}
SPEEDS_KMH = (60, 90, 120)


def _components():
    from mbsim.vehicle.data import read_vehicle
    from pipeline.coverage import table_components

    car = read_vehicle(DATA.parent / "vehicle" / "small_car.toml")
    cases = {fe: tuple(read_table(DATA / f"{fe}.table.json").laws) for fe in FE_OF.values()}
    return car, table_components(car, {fe: name for name, fe in FE_OF.items()}, cases)


def _reach(component):
    return read_table(DATA / f"{component.fe_bushing}.table.json").law(component.case).reach


# Largest peak deformation (m, rad) over every bushing ride of the study (`make pipeline`:
# 60/90/120 km/h at rtol 1e-4, sensitivity and tolerance rides included) on these tables, from
# the "all rides" column of the report's table "Bushing deformation against the FE range of its
# law" (results/summary.json, "coverage"). Each range must exceed its peak by at least 1.2: the
# ranges were set to 1.25 x the peaks, rounded up, and a changed vehicle or law shifts the peaks
# by some per cent before the rides (the slow test below) would leave the range.
STUDY_PEAKS = {("RB1", "radial"): 0.802e-3, ("RB1", "axial"): 2.65e-3, ("RB1", "angular"): 0.01944,
               ("RB2", "radial"): 6.50e-3, ("RB2", "axial"): 2.65e-3, ("RB2", "angular"): 0.01944,
               ("RB3", "radial"): 1.82e-3, ("RB3", "axial"): 3.09e-3, ("RB3", "angular"): 0.00234,
               ("SB", "radial"): 2.82e-3}
MARGIN = 1.2


def test_shipped_ranges_exceed_the_study_peaks_with_margin():
    _, components = _components()
    assert {(c.bushing, c.component) for c in components} == set(STUDY_PEAKS)
    short = {(c.bushing, c.component): round(_reach(c) / STUDY_PEAKS[(c.bushing, c.component)], 2)
             for c in components if _reach(c) < MARGIN * STUDY_PEAKS[(c.bushing, c.component)]}
    assert not short, f"FE range / study peak below {MARGIN}: {short}"


@pytest.mark.slow
def test_shipped_rides_stay_within_the_fe_range_of_every_law():
    """The shipped vehicle (its laws from these tables) over the shipped road at 60, 90 and 120
    km/h: every bushing component's peak deformation below the range of the case feeding it."""
    from mbsim.vehicle.ride import ride
    from mbsim.vehicle.road import read_road
    from pipeline.coverage import coverage

    car, components = _components()
    road = read_road(DATA.parent / "roads" / "ten_bumps.toml")
    peaks = {}
    for kmh in SPEEDS_KMH:
        result = ride(car, road, kmh / 3.6, "bushing")
        assert result.success, result.message
        peaks[kmh] = result.summary["peaks"]
    rows = coverage(components, {(c.fe_bushing, c.case): _reach(c) for c in components}, peaks)
    assert len(rows) == len(components) == 10
    beyond = {(r.component.bushing, r.component.component): round(r.ratio, 2)
              for r in rows if not r.covered}
    assert not beyond, f"peak / FE range above 1: {beyond}"
