"""fecharac.config: defaults and limits of the bushing file that the corpus of bad input
(tests/test_malformed.py) does not show: what is accepted at the limits, and the mesh defaults."""

import math

import pytest

from fecharac.config import (DEFAULT_MESH, MAX_ELEMENTS, ConfigError, GeometryKind,
                             load_bushing)
from fecharac.mesh import MeshSpec

CYLINDRICAL = """\
name = "c"
[geometry]
kind = "cylindrical"
inner_radius = 0.012
outer_radius = 0.030
length = 0.050
{mesh}
[material]
model = "neo-hookean"
C10 = 0.5e6
D1 = 2.0e-9
[cases]
{cases}
"""

SPHERICAL = """\
name = "s"
[geometry]
kind = "spherical"
inner_radius = 0.015
outer_radius = 0.025
{mesh}
[material]
model = "neo-hookean"
C10 = 0.5e6
D1 = 2.0e-9
[cases]
spherical = {{ max = 0.003, steps = 2 }}
"""


def load(tmp_path, text):
    path = tmp_path / "b.toml"
    path.write_text(text)
    return load_bushing(path)


def test_mesh_defaults_are_the_documented_ones(tmp_path):
    cases = "radial = { max = 0.003, steps = 2 }"
    graded = MeshSpec(10, 26, 9, axial_grading=0.8)
    assert DEFAULT_MESH[GeometryKind.CYLINDRICAL] == graded
    assert DEFAULT_MESH[GeometryKind.SPHERICAL] == MeshSpec(4, 24, None)
    assert load(tmp_path, CYLINDRICAL.format(mesh="", cases=cases)).mesh == graded
    assert load(tmp_path, SPHERICAL.format(mesh="")).mesh == MeshSpec(4, 24, None)
    partial = CYLINDRICAL.format(mesh="[mesh]\nradial = 2", cases=cases)
    assert load(tmp_path, partial).mesh == MeshSpec(2, 26, 9, axial_grading=0.8)
    stated = CYLINDRICAL.format(mesh="[mesh]\naxial = 9", cases=cases)
    assert load(tmp_path, stated).mesh == MeshSpec(10, 26, 9)          # uniform, as stated
    chosen = CYLINDRICAL.format(mesh="[mesh]\naxial = 12\naxial_grading = 0.5", cases=cases)
    assert load(tmp_path, chosen).mesh == MeshSpec(10, 26, 12, axial_grading=0.5)
    assert load(tmp_path, SPHERICAL.format(mesh="[mesh]\ncircumferential = 8")).mesh == \
        MeshSpec(4, 8, None)


def test_element_limit_is_inclusive(tmp_path):
    """100 × 200 × 10 = MAX_ELEMENTS hexahedra are accepted; 100 × 202 × 10 are refused."""
    cases = "radial = { max = 0.003, steps = 2 }"
    at = "[mesh]\nradial = 100\ncircumferential = 200\naxial = 10"
    assert 100 * 200 * 10 == MAX_ELEMENTS
    assert load(tmp_path, CYLINDRICAL.format(mesh=at, cases=cases)).mesh.axial == 10
    above = at.replace("circumferential = 200", "circumferential = 202")
    with pytest.raises(ConfigError, match="= 202000 hexahedra; at most 200000"):
        load(tmp_path, CYLINDRICAL.format(mesh=above, cases=cases))


@pytest.mark.parametrize("cases", [
    "radial = { max = 0.0179, steps = 2 }",         # just under the thickness 0.018 m
    "axial = { max = 0.0499, steps = 2 }",          # just under the length 0.05 m
    f"torsional = {{ max = {math.pi / 2!r}, steps = 10000 }}",
    f"conical = {{ max = {math.pi / 6!r}, steps = 1 }}",
])
def test_load_ranges_at_their_limits_are_accepted(tmp_path, cases):
    spec = load(tmp_path, CYLINDRICAL.format(mesh="", cases=cases))
    assert len(spec.cases) == 1
