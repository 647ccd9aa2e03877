"""End to end: the quick study runs the whole chain, its report states the key facts, an
unchanged rerun does no work, a changed bushing reruns only what depends on it, and a Dask
LocalCluster on loopback gives identical results.

Marked ``e2e`` (``make test-e2e`` runs only these); part of ``make test`` (about a minute)."""

import json
import shutil

import numpy as np
import pytest

from bushride.comfort import Weighting, vibration_dose_value, weighted_rms
from bushride.table import read_table
from pipeline import stages
from pipeline.analysis import read_ride
from pipeline.cache import CacheEntry, file_digest
from pipeline.cli import main
from mbsim.vehicle.data import read_vehicle
from pipeline.config import load_config
from pipeline.design import direct_parameters
from pipeline.stages import vehicle_with_tables
from pipeline.study import run_study
from pipeline_files import (DATA, design_variables_table, quick_variables, study_file,
                            without_comfort, without_design)


def quick_study(tmp_path, variables=None, duration=None):
    edits = [] if variables is None else [design_variables_table(variables), quick_variables(None),
                                          without_design(), without_comfort()]
    if duration is not None:
        edits.append(("ride_duration = 0.8 ", f"ride_duration = {duration} "))
    return study_file(tmp_path, edits)


def check_comfort_sensitivities(config, out, rows, tmp_path):
    """The comfort study's ∂ψ/∂ln p (``rows``: variable → ψ → value) against central differences
    [ψ(1 + h) − ψ(1 − h)] / ln((1 + h)/(1 − h)) of rides over the comfort road on the steps of
    the direct ride (same tables, tolerances and duration), within 2 %."""
    road = file_digest(config.comfort.road)            # the direct ride over the comfort road
    (iso,) = [p.parent for p in (out / "cache").glob("*/*/sensitivities.csv")
              if CacheEntry(p.parent).metadata()["inputs"]["road"] == road]
    fitted = {}
    for table in map(read_table, (out / "cache" / "fit").glob("*/table.json")):
        if table.bushing not in fitted or table.derivatives:     # not the C10 rerun's table
            fitted[table.bushing] = str(table.source)
    tables = {config.table_targets[name]: path for name, path in fitted.items()}
    h = config.perturbation
    moves = {"front_radial": lambda f: {"scales": [["front", "radial", f]]},
             "rb1_C10": lambda f: {"scales": [], "directions": [["RB1", "C10", 0.3955e6, f - 1.0]]}}
    for name, move in moves.items():
        found = {}
        for f in (1.0 + h, 1.0 - h):
            folder = tmp_path / f"comfort_{name}_{f}"
            folder.mkdir()
            stages.ride(str(config.vehicle), str(config.comfort.road), tables, 25.0, "bushing",
                        rtol=config.rtol, atol=config.atol, output_step=config.output_step,
                        duration=config.comfort.duration, out_dir=str(folder),
                        schedule_file=str(iso / "steps.csv"), **move(f))
            cols, _ = read_ride(folder)
            t, az, ay = cols["time"], cols["chassis.az"], cols["chassis.ay"]
            found[f] = {"a_wz": weighted_rms(t, az), "a_wy": weighted_rms(t, ay, Weighting.WD),
                        "vdv_z": vibration_dose_value(t, az)}
        for value in ("a_wz", "a_wy", "vdv_z"):
            central = (found[1.0 + h][value] - found[1.0 - h][value]) / (np.log1p(h) - np.log1p(-h))
            assert rows[name][value] == pytest.approx(central, rel=0.02), (name, value, central)


@pytest.mark.e2e
def test_quick_study_end_to_end_and_warm_rerun(tmp_path):
    config = quick_study(tmp_path)
    out = tmp_path / "results"
    assert main(["run", str(config), "--out", str(out), "--quick", "--jobs", "2"]) == 0
    facts = json.loads((out / "summary.json").read_text())
    report = (out / "report.md").read_text()
    assert (out / "report.html").is_file() and (out / "pipeline.log").is_file()
    # FE: every bushing and case, stiffness in the ranges (coarse mesh, so loosely)
    k0 = {(r["bushing"], r["case"]): r["k0"] for r in facts["stiffness"]}
    assert len(k0) == 13
    for bushing in ("rb1", "rb2", "rb3"):
        assert 1e6 < k0[(bushing, "radial")] < 1e7
        assert 2e5 < k0[(bushing, "axial")] < 2e6
        assert 5 < k0[(bushing, "conical")] * np.pi / 180 < 100
    # rides: both variants ran; tire loads of the static equilibrium add up to the weight
    assert {r["joints"] for r in facts["rides"]} == {"ideal", "bushing"}
    for r in facts["rides"]:        # 0.8 s: the front wheels cross the first 0.1 m bump
        assert 0.01 < r["peaks"]["chassis.z_displacement_m"] < 0.1
        if r["joints"] == "bushing":          # RB1: millimetres and about a degree (paper, Fig. 14)
            assert 1e-4 < r["peaks"]["RB1_left.radial"] < 1e-2
            assert np.radians(0.1) < r["peaks"]["RB1_left.angle"] < np.radians(5.0)
        ride = json.loads((out / "rides" / f"{r['joints']}_90kmh" / "ride.json").read_text())
        assert ride["static"]["sum_tire_loads_N"] == pytest.approx(ride["static"]["weight_N"], rel=1e-3)
    # sensitivities: the seven stiffness groups and RB1's C10 for each response, finite, by RMS,
    # all from the one direct ride (no finite-difference ride: 2 sensitivity rides, the direct
    # one and the validation rerun)
    for response in ("chassis.z", "chassis.az", "chassis.roll_acc"):
        ranked = facts["sensitivity"][response]
        assert len(ranked) == 8 and {s["scheme"] for s in ranked} == {"direct"}
        rms = [s["rms"] for s in ranked]
        assert rms == sorted(rms, reverse=True) and all(np.isfinite(rms)) and rms[-1] > 0.0
        assert (out / "sensitivities" / f"{response}.csv").is_file()
        assert facts["ranking_unchanged"][response] == {}     # quick: direct only
    assert any("stage sensitivity: 2 tasks, 0 cached" in line
               for line in (out / "pipeline.log").read_text().splitlines())
    (direct,) = [p.parent for p in (out / "cache" / "sensitivity").glob("*/sensitivities.csv")]
    header = (direct / "sensitivities.csv").read_text().splitlines()[0].split(",")
    assert {h.split("/")[1] for h in header[1:]} == set(facts["kinds"])
    # the design parameter: its law directions are RB1's laws moved along the exact FE
    # derivative that the fitted table carries (C10 is 80 % of the modulus 2 (C10 + C01), so a
    # 1 % change moves the forces by about 0.8 %), in RB1's three components on both sides
    assert facts["kinds"]["rb1_C10"] == "design parameter"
    (base,) = [t for t in map(read_table, (out / "cache" / "fit").glob("*/table.json"))
               if t.bushing == "rb1" and t.derivatives]
    for case, law in base.laws.items():
        ratio = 0.3955e6 * base.derivatives[case]["C10"].df[1:] / law.f[1:]
        assert np.all((0.7 < ratio) & (ratio < 0.9)), (case, ratio)
    car = vehicle_with_tables(read_vehicle(DATA / "vehicle/small_car.toml"),
                              {"RB1": str(base.source)})
    combined, directions = direct_parameters(car, {"RB1": base}, [
        ["rb1_C10", "direction", "C10", 0.3955e6, ["RB1"]], ["f", "scale", "front", "radial"]])
    assert combined["f"] == ("front.radial.scale",) and len(combined["rb1_C10"]) == 6
    radial = directions["RB1_left.radial.direction:rb1_C10"]
    np.testing.assert_allclose(radial.f[1:], 0.3955e6 * base.derivatives["radial"]["C10"].df[1:],
                               rtol=1e-15)
    # validation against the FE + fit + ride rerun at C10 x 1.02: the first-order prediction of
    # every change (responses, a_wz, RB1's peaks) within 5 % of the rerun's
    checks = {row["response"]: row for row in facts["validation"]}
    assert set(checks) == {"chassis.z", "chassis.az", "chassis.roll_acc", "a_wz", "RB1.angle",
                           "RB1.axial", "RB1.radial"}
    assert all(row["variable"] == "rb1_C10" and row["error"] < 0.05 and row["actual"] != 0.0
               for row in checks.values()), checks
    assert "Validation: first-order prediction against a rerun at p × 1.02" in report
    # its FE part alone: the forces are linear in C10 but for the bulk coupling (C10 D1 ~ 4e-4),
    # so the first-order laws are those of the rerun to well below 0.1 % of the change; the
    # rerun computed only the cases the car uses
    laws = {row["case"]: row for row in facts["law_validation"]}
    assert set(laws) == {"radial", "axial", "conical"}
    assert all(row["change"] > 0.0 and row["error"] < 1e-3 for row in laws.values()), laws
    for figure in ("fig5_rb1", "fig12_vertical_displacement", "fig13_roll_acceleration",
                   "fig14_rb1", "fig15_sensitivity_chassis.z", "ranking"):
        assert (out / "figures" / f"{figure}.png").stat().st_size > 1000
    # the comfort study over the ISO road (0.8 s rides: the smoke test's record): its section
    # beside the bump study's, the files, and the direct sensitivities of a_wz, a_wy and VDV_z
    # (chain rule on the sensitivity histories of the chassis accelerations) against central
    # differences of rides at p (1 ± h) on the direct ride's own steps, for a stiffness group
    # and a design parameter (its law moved along the exact FE derivative)
    comfort = facts["comfort"]
    assert [(r["speed"], r["joints"]) for r in comfort["rides"]] == [(25.0, "ideal"), (25.0, "bushing")]
    assert "## Comfort over the ISO road" in report and "comfort road: ∂ln a_wz/∂ln p" in report
    assert "bumps, 90 km/h: ∂a_wz/∂ln p (m/s²)" in report
    assert (out / "comfort" / "comfort.png").stat().st_size > 1000
    assert (out / "comfort" / "sensitivities.csv").read_text().count("\n") == 1 + 8
    assert json.loads((out / "comfort" / "comfort.json").read_text()) == json.loads(json.dumps(comfort))
    rows = {r["variable"]: r for r in comfort["sensitivities"]}
    assert all(r["bump"]["a_wz"] == facts["comfort_sensitivity"][n] for n, r in rows.items())
    check_comfort_sensitivities(load_config(config, quick=True), out, rows, tmp_path)
    # a smoke test: said so, no comparison with the paper, nothing ranked
    assert "Smoke test (--quick)" in report and "front_axial" in report
    assert "Comparison with the paper" not in report and "| rank |" not in report
    # every table-fed bushing component (both sides) within its FE range
    assert len(facts["coverage"]) == 10 and facts["fe_ranges_extended"] == []
    assert all(0.0 < row["ratio"] <= 1.0 for row in facts["coverage"])
    assert "| RB2 | radial | rb2 radial | 9 mm |" in report
    assert "Every bushing component stays within the FE range of its law" in report
    # figures: only the adaptive rides draw theirs (the ones the reports show)
    entries = {stage: [p for p in (out / "cache" / stage).iterdir() if not p.name.startswith(".")]
               for stage in ("rides", "sensitivity")}
    assert all((p / "ride.png").is_file() for p in entries["rides"])
    assert entries["sensitivity"] and not any((p / "ride.png").exists() for p in entries["sensitivity"])
    # warm rerun: everything from the cache
    assert main(["run", str(config), "--out", str(out), "--quick"]) == 0
    log = (out / "pipeline.log").read_text().splitlines()
    assert any("stage rides: 3 tasks, 3 cached" in line for line in log[-8:])   # + the direct comfort ride
    assert any("stage fe: 16 tasks, 16 cached" in line for line in log[-8:])
    assert any("stage comfort: 1 tasks, 1 cached" in line for line in log[-8:])  # the ideal one
    run_rows = {row.split("|")[1].strip(): row.split("|")[2:6]
                for row in (out / "report.md").read_text().splitlines() if row.startswith("| fe |")
                or row.startswith("| rides |")}
    for stage, tasks in (("fe", "16"), ("rides", "3")):     # nothing computed, the cost remembered
        planned, computed, _, task_time = (c.strip() for c in run_rows[stage])
        assert (planned, computed) == (tasks, "0") and float(task_time) > 0.0
    # central differences as a check: only their rides run (16: 1 ± h for each variable); the
    # direct sensitivity of the front stiffness groups and of rb1_C10 equals the central
    # difference on the same frozen steps within 2 % (RMS, every response)
    config.write_text(config.read_text().replace('schemes = ["direct"]\n',
                                                 'schemes = ["direct", "central"]\n'))
    assert main(["run", str(config), "--out", str(out), "--quick", "--jobs", "2"]) == 0
    log = (out / "pipeline.log").read_text().splitlines()[-8:]
    assert any("stage sensitivity: 18 tasks, 2 cached" in line for line in log), log
    assert any("stage comfort: 1 tasks, 1 cached" in line for line in log), log   # schemes: no input
    facts = json.loads((out / "summary.json").read_text())
    for response in ("chassis.z", "chassis.az", "chassis.roll_acc"):
        rows = {s["variable"]: s for s in facts["sensitivity"][response]}
        assert set(rows["front_radial"]["agreement"]) == {"central", "forward"}
        for name in ("front_radial", "front_axial", "rb1_C10"):
            assert rows[name]["scheme"] == "direct"
            assert rows[name]["agreement"]["central"] < 0.02, (response, rows[name])
    assert "| direct vs central | direct vs forward |" in (out / "report.md").read_text()
    # one bushing changed (same files elsewhere): only its FE cases, its fit and what uses the
    # tables rerun; the ideal-joint ride stays cached
    bushings = tmp_path / "bushings"
    shutil.copytree(DATA / "bushings", bushings)
    rb3 = bushings / "rb3.toml"
    rb3.write_text(rb3.read_text().replace("length = 0.065 ", "length = 0.070 "))
    config.write_text(config.read_text().replace(f'directory = "{DATA / "bushings"}"',
                                                 f'directory = "{bushings}"'))
    assert main(["run", str(config), "--out", str(out), "--quick", "--jobs", "2"]) == 0
    log = (out / "pipeline.log").read_text().splitlines()[-8:]
    for stage in ("fe: 16 tasks, 12 cached", "fit: 5 tasks, 4 cached", "rides: 3 tasks, 1 cached",
                  "comfort: 1 tasks, 1 cached"):
        assert any(f"stage {stage}" in line for line in log), (stage, log)


@pytest.mark.e2e
def test_a_short_fe_range_is_extended_until_the_rides_stay_within_it(tmp_path):
    """RB2's radial case cut to 1 mm: the 90 km/h ride deforms it by about 4 mm, so the study
    extends the case to 1.25 x that peak (in 0.25 mm increments, as the quick study's 4 over
    1 mm), refits, reruns the bushing rides, and ends with every component within range."""
    bushings = tmp_path / "bushings"
    shutil.copytree(DATA / "bushings", bushings)
    rb2 = bushings / "rb2.toml"
    rb2.write_text(rb2.read_text().replace("radial = { max = 0.009, steps = 36 }",
                                           "radial = { max = 0.001, steps = 4 }"))
    config = quick_study(tmp_path, {"front_radial": ("front", "radial")})
    config.write_text(config.read_text().replace(f'directory = "{DATA / "bushings"}"',
                                                 f'directory = "{bushings}"'))
    out = tmp_path / "results"
    assert main(["run", str(config), "--out", str(out), "--quick", "--jobs", "2"]) == 0
    facts = json.loads((out / "summary.json").read_text())
    (extension,) = facts["fe_ranges_extended"]
    assert extension.startswith("rb2 radial: 1 -> ")
    new_range = float(extension.split("-> ")[1].split(" mm")[0])
    assert new_range > 1.25 * 3.0 and new_range * 4 == int(extension.split(" in ")[1].split()[0])
    row = next(r for r in facts["coverage"] if (r["bushing"], r["component"]) == ("RB2", "radial"))
    assert row["range"] == pytest.approx(new_range * 1e-3) and row["ratio"] <= 1.0
    assert all(r["ratio"] <= 1.0 for r in facts["coverage"]) and not facts["failures"]
    log = (out / "pipeline.log").read_text()
    assert "coverage round 1: extending rb2 radial" in log
    assert "stage fe: 13 tasks, 12 cached" in log          # round 2: only the extended case


@pytest.mark.e2e
def test_dask_cluster_gives_identical_results(tmp_path):
    from dask.distributed import LocalCluster

    config = load_config(quick_study(tmp_path, {"front_axial": ("front", "axial")}, duration=0.2),
                         quick=True)
    local = run_study(config, tmp_path / "local", jobs=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None, processes=True) as cluster:
        remote = run_study(config, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert not local.failures and not remote.failures
    assert set(local.rides) == set(remote.rides) and len(local.rides) == 3   # + the direct ride
    for key, entry in local.rides.items():
        for name in ("ride.csv",) + (("sensitivities.csv",) if key.direct else ()):
            a = (entry.directory / name).read_text()
            assert a == (remote.rides[key].directory / name).read_text(), (key, name)
    for name, entry in local.tables.items():
        a = json.loads((entry.directory / "table.json").read_text())["cases"]
        assert a == json.loads((remote.tables[name].directory / "table.json").read_text())["cases"]
