"""End to end: the design search on the quick study (coarse meshes, a 0.8 s ride), two
iterations over RB1's C10 and length. The search's baseline ride is the study's direct ride
(same tables, same frozen steps), its gradient that ride's sensitivities, and a real FE + ride
at C10 × e^0.01 moves a_wz by what that gradient predicts; the path and the comparison are
written; a second search costs nothing but reading the cache.

Marked ``e2e`` (``make test-e2e`` runs only these)."""

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from pipeline.analysis import read_direct, read_ride
from pipeline.cache import StageCache
from pipeline.comfort import weighted_rms
from pipeline.config import load_config
from pipeline.design_study import DesignPoints, run_design
from pipeline.report import write_report
from pipeline.study import StageRunner, reference_ride, run_study
from pipeline_files import design_variables_table, quick_variables, study_file, without_comfort

from tqdm import tqdm


@pytest.mark.e2e
def test_design_search_on_the_quick_study(tmp_path):
    path = study_file(tmp_path, [
        without_comfort(),
        design_variables_table({"rb1_C10": "rb1.C10", "rb1_length": "rb1.length"}),
        quick_variables(None),
        ('variables = ["rb1_C10", "rb1_length", "rb1_outer_radius"]',
         'variables = ["rb1_C10", "rb1_length"]'),
        ("max_iterations = 10", "max_iterations = 2"),
        # over C10 and length alone the gradients of a_wz and of the angular peak are parallel at
        # the baseline (both stiffen RB1): the shipped constraint makes it a KKT point at once;
        # the radial peak lets the search move
        ('constraint = "RB1.angle"', 'constraint = "RB1.radial"'),
        ('joints = ["ideal", "bushing"]', 'joints = ["bushing"]'),
        ("validation_step = 0.02 ", "validation_step = 0.0 ")])
    config = load_config(path, quick=True)
    assert config.design is None                      # --quick: no search ...
    config = replace(config, design=load_config(path).design)     # ... unless asked here
    out = tmp_path / "results"
    record = run_study(config, out, jobs=2)
    record.design = run_design(config, out, record, jobs=2)
    assert not record.failures, record.failures
    result = record.design.result
    names = ("rb1_C10", "rb1_length")
    # the baseline point is the study's direct ride: same a_wz, same gradient, same peak
    study_ride = record.rides[reference_ride(config)].directory
    cols, summary = read_ride(study_ride)
    direct = read_direct(study_ride)
    base = result.baseline
    assert base.values == (0.3955e6, 0.07) and result.path[0].evaluation is base
    assert base.objective == pytest.approx(weighted_rms(cols["time"], cols["chassis.az"]), rel=1e-12)
    facts = write_report(record, config, out)
    for name, g in zip(names, base.objective_gradient):
        assert g == pytest.approx(facts["comfort_sensitivity"][name], rel=1e-9)
    assert base.peak == max(summary["peaks"][f"RB1_{s}.radial"] for s in ("left", "right"))
    assert result.limit == base.peak                  # default: no worse than today
    assert direct["chassis.az", "rb1_C10"].shape == cols["time"].shape
    # the gradient is that of a real FE + fit + ride: C10 × e^0.01 moves a_wz by 0.01 ∂a/∂ln p
    # within 5 % (the validation of the study allows the same)
    runner = StageRunner(StageCache(out / "cache"), record, 2, None, False, tqdm(disable=True))
    points = DesignPoints(config, record, runner)
    moved = points.evaluate((0.3955e6 * np.exp(0.01), 0.07))
    change, predicted = moved.objective - base.objective, 0.01 * base.objective_gradient[0]
    assert change != 0.0 and abs(change - predicted) < 0.05 * abs(change), (change, predicted)
    peak_change = moved.peak - base.peak
    assert abs(peak_change - 0.01 * base.peak_gradient[0]) < 0.05 * abs(peak_change)
    # the search moved downhill within the bounds, at most 2 iterations (+ the final point)
    lower, upper = config.design.lower, config.design.upper
    assert 2 <= len(result.path) <= 4 and result.evaluations >= 2
    for it in result.path:
        assert all(lo <= v <= hi for v, lo, hi in zip(it.evaluation.values, lower, upper))
    assert result.final.objective < base.objective
    # the outputs: path (SI) and figures, the report's section
    with open(out / "design" / "path.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["iteration"]) for r in rows] == list(range(len(result.path)))
    assert float(rows[0]["rb1_C10_Pa"]) == 0.3955e6 and float(rows[0]["rb1_length_m"]) == 0.07
    assert float(rows[-1]["a_wz_mps2"]) == pytest.approx(result.path[-1].evaluation.objective)
    saved = json.loads((out / "design" / "path.json").read_text())
    assert saved["final"]["a_wz"] == pytest.approx(result.final.objective)
    assert saved["baseline"]["peak"] == base.peak and len(saved["path"]) == len(rows)
    for figure in ("design_path.png", "chassis_az.png"):
        assert (out / "design" / figure).stat().st_size > 1000
    report = (out / "report.md").read_text()
    assert "## Design search" in report and "### Final design against the baseline" in report
    # a second search: every point from the cache, the same path
    computed = {s: record.computed.get(s, 0) for s in ("design-fe", "design-fit", "design-ride")}
    again = run_design(config, out, record, jobs=2).result
    assert {s: record.computed[s] for s in computed} == computed
    assert [i.evaluation for i in again.path] == [i.evaluation for i in result.path]
