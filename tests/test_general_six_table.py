"""A general bushing fed by a six-component table (``table = "six.json"``, or per component
``x = { table = "six.json" }``): with linear laws its loads are those of the stiffness matrix
``K = Tᵀ diag(C k_t Cᵀ, C k_r Cᵀ) T`` of a bushing frame ``C`` at an arm ``s`` from the centre of
mass; the finite-difference Jacobian of the generalised forces equals that matrix."""

import numpy as np
import pytest

from bushride.table import COMPONENTS, StiffnessLaw, StiffnessTable, TableKind, write_table
from mbsim.dynamics import equations
from mbsim.io import ModelFileError, load_model
from mbsim.state import kinematics
from mbsim.step_frames import displace

STIFFNESS = {"x": 1.0e6, "y": 3.0e5, "z": 2.0e5, "rx": 500.0, "ry": 800.0, "rz": 100.0}
"""N/m and N m/rad, all different so that a component fed the wrong law shows."""
COM = np.array([0.1, -0.05, 0.2])
AXIS = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
X_AXIS = np.array([1.0, 0.0, 0.0])


def _skew(s):
    return np.array([[0.0, -s[2], s[1]], [s[2], 0.0, -s[0]], [-s[1], s[0], 0.0]])


def expected_stiffness():
    """``∂(−g)/∂(δr, δθ)`` of a body at rest whose CoM is at ``COM``, held at the origin by the
    bushing: translation ``δu = δr − [s]× δθ`` of the attachment point (``s = −COM``)."""
    frame = np.column_stack([X_AXIS, np.cross(AXIS, X_AXIS), AXIS])
    kt = frame @ np.diag([STIFFNESS[c] for c in ("x", "y", "z")]) @ frame.T
    kr = frame @ np.diag([STIFFNESS[c] for c in ("rx", "ry", "rz")]) @ frame.T
    s = _skew(-COM)
    return np.block([[kt, -kt @ s], [s @ kt, kr - s @ kt @ s]])


def model_file(tmp_path, bushing_keys):
    laws = {c: StiffnessLaw.linear(STIFFNESS[c], 0.01) for c in COMPONENTS}
    write_table(StiffnessTable("six", laws, kind=TableKind.SIX), tmp_path / "six.json")
    path = tmp_path / "model.toml"
    path.write_text(f"""
[model]
gravity = [0.0, 0.0, 0.0]
[[body]]
name = "b"
mass = 1.0
inertia = [1.0, 1.0, 1.0]
position = [{COM[0]}, {COM[1]}, {COM[2]}]
[[bushing]]
name = "mount"
type = "general"
bodies = ["ground", "b"]
point = [0.0, 0.0, 0.0]
axis = [0.0, 1.0, 1.0]
x_axis = [1.0, 0.0, 0.0]
damping = 0.0
{bushing_keys}
""")
    return path


WHOLE = 'table = "six.json"'
PER_COMPONENT = "\n".join(f'{c} = {{ table = "six.json" }}' for c in COMPONENTS)


def generalised_force(eq, q0, dx):
    q = displace(q0, dx.reshape(1, 6))
    return eq.generalized_forces(kinematics(q, np.zeros((1, 6))), 0.0).ravel()


@pytest.mark.parametrize("keys", [WHOLE, PER_COMPONENT], ids=["table", "per-component"])
def test_linear_six_component_table_gives_the_stiffness_matrix(tmp_path, keys):
    model, _ = load_model(model_file(tmp_path, keys))
    eq = equations(model)
    q0 = np.concatenate([COM, [1.0, 0.0, 0.0, 0.0]])[None]
    K = expected_stiffness()
    h = 1e-6
    fd = np.column_stack([(generalised_force(eq, q0, h * e) - generalised_force(eq, q0, -h * e))
                          / (2 * h) for e in np.eye(6)])
    np.testing.assert_allclose(-fd, K, rtol=1e-6, atol=1e-6 * np.abs(K).max())
    dx = 1e-7 * np.array([1.0, -2.0, 0.5, 3.0, 1.0, -1.5])
    np.testing.assert_allclose(generalised_force(eq, q0, dx), -K @ dx, rtol=1e-5,
                               atol=1e-6 * np.abs(K @ dx).max())


@pytest.mark.parametrize("bushing, message", [
    ('type = "revolute"\nbodies = ["ground", "b"]\npoint = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\n'
     'radial = { table = "six.json" }\naxial = { stiffness = 1.0 }\nangular = { stiffness = 1.0 }',
     "six-component table (x, y, z, rx, ry, rz) feeds only a general bushing"),
    ('type = "revolute"\nbodies = ["ground", "b"]\npoint = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\n'
     'table = "six.json"', "'bushing[\"mount\"].table'"),
    ('type = "general"\nbodies = ["ground", "b"]\npoint = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 1.0]\n'
     'x_axis = [1.0, 0.0, 0.0]\ntable = "six.json"\nx = { stiffness = 1.0 }', "not both"),
])
def test_a_six_component_table_where_it_does_not_apply_is_one_line(tmp_path, bushing, message):
    path = model_file(tmp_path, "")
    text = path.read_text()
    text = text[:text.index('type = "general"')] + bushing + "\n"
    path.write_text(text)
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert str(path) in str(info.value) and message in str(info.value)
    assert "\n" not in str(info.value)
