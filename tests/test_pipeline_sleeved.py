"""The pipeline with a sleeved, voided bushing (data/bushings/examples/sleeved_kidneys.toml):
its FE-range limit is the rubber layers' thickness together, and its design parameters include
the sleeve's and the void's dimensions."""

from pathlib import Path

import pytest

from fecharac.config import load_bushing
from pipeline.config import design_parameters
from pipeline.coverage import deformation_limit

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "bushings" / "examples" / "sleeved_kidneys.toml"


def test_a_sleeved_bushings_range_limit_is_its_rubber_not_its_metal():
    spec = load_bushing(EXAMPLE)
    g = spec.geometry
    assert g.sleeves, "the example has a sleeve"
    rubber = sum(b - a for a, b in g.layers)
    metal = sum(s.outer_radius - s.inner_radius for s in g.sleeves)
    assert rubber == pytest.approx(g.outer_radius - g.inner_radius - metal, rel=1e-12)
    assert deformation_limit(spec, "radial") == pytest.approx(rubber, rel=1e-12)
    assert deformation_limit(spec, "torsional") == pytest.approx(rubber / g.outer_radius, rel=1e-12)
    found = design_parameters(spec)
    assert found["sleeve1_inner_radius"] == (g.sleeves[0].inner_radius, "m")
    assert found["sleeve1_outer_radius"] == (g.sleeves[0].outer_radius, "m")
    assert found["void1_span"] == (g.voids[0].span, "rad") and "C10" in found
