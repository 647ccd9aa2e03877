"""Model-file loader: every documented key, and the bad-input errors of issue §6."""

import textwrap

import numpy as np
import pytest

from bushride.table import StiffnessLaw, StiffnessTable, write_table
from mbsim import bushings
from mbsim.dynamics import equations
from mbsim.forces import (AppliedLoadSet, BumpStopSet, BushingForces, RotationalSpringDamperSet,
                          SpringDamperSet)
from mbsim.integrate import Method
from mbsim.io import ModelFileError, load_model
from mbsim.joints import JointType

LAW = StiffnessLaw(np.array([0.0, 0.001, 0.004]), np.array([0.0, 900.0, 5000.0]),
                   np.array([1.0e6, 8.0e5, 2.0e6]))


def _table(tmp_path):
    laws = {c: LAW for c in ("radial", "axial", "spherical", "torsional", "conical")}
    write_table(StiffnessTable("rb", laws), tmp_path / "tables" / "rb.table.json")


FULL = """
[model]
gravity = [0.0, 0.0, -9.81]

[[body]]
name = "a"
mass = 2.0
inertia = [[0.1, 0.01, 0.0], [0.01, 0.2, 0.0], [0.0, 0.0, 0.25]]
position = [0.0, 0.0, 1.0]
orientation = [1.0, 0.0, 0.0, 0.0]
velocity = [0.1, 0.0, 0.0]
angular_velocity = [0.0, 0.0, 0.2]

[[body]]
name = "b"
mass = 1.0
inertia = [0.05, 0.06, 0.07]
position = [1.0, 0.0, 1.0]

[[body]]
name = "c"
mass = 1.0
inertia = [0.05, 0.06, 0.07]
position = [2.0, 0.0, 1.0]

[[joint]]
name = "j_sph"
type = "spherical"
bodies = ["ground", "a"]
point = [0.0, 0.0, 1.0]

[[joint]]
name = "j_rev"
type = "revolute"
bodies = ["a", "b"]
point = [0.5, 0.0, 1.0]
axis = [0.0, 1.0, 0.0]
x_axis = [1.0, 0.0, 0.0]

[[joint]]
name = "j_cyl"
type = "cylindrical"
bodies = ["b", "c"]
point = [1.5, 0.0, 1.0]
axis = [1.0, 0.0, 0.0]

[[joint]]
name = "j_tra"
type = "translational"
bodies = ["b", "c"]
point = [1.5, 0.0, 1.0]
axis = [1.0, 0.0, 0.0]

[[joint]]
name = "j_uni"
type = "universal"
bodies = ["a", "b"]
point = [0.5, 0.0, 1.0]
axis = [0.0, 1.0, 0.0]
axis_j = [0.0, 0.0, 1.0]

[[joint]]
name = "j_fix"
type = "fixed"
bodies = ["ground", "c"]
point = [2.0, 0.0, 1.0]
axis = [0.0, 0.0, 1.0]
x_axis = [1.0, 0.0, 0.0]

[[joint]]
name = "j_dist"
type = "distance"
bodies = ["ground", "b"]
point = [1.0, 0.0, 2.0]
point_j = [1.0, 0.0, 1.0]
length = 1.0

[[joint]]
name = "j_drv"
type = "driver"
bodies = ["ground", "a"]
point = [0.0, 0.0, 1.0]
axis = [0.0, 0.0, 1.0]
x_axis = [1.0, 0.0, 0.0]
coordinate = "rotation"
motion = { type = "harmonic", amplitude = 0.1, frequency = 2.0, phase = 0.0, offset = 0.0 }

[[bushing]]
name = "bs"
type = "spherical"
bodies = ["ground", "a"]
point = [0.0, 0.0, 1.0]
radial = { table = "tables/rb.table.json", scale = 2.0, damping = 0.02 }

[[bushing]]
name = "bc"
type = "cylindrical"
bodies = ["a", "b"]
point = [0.5, 0.0, 1.0]
axis = [0.0, 1.0, 0.0]
radial = { stiffness = 1.0e5 }
angular = { table = "tables/rb.table.json", case = "torsional" }

[[bushing]]
name = "br"
type = "revolute"
bodies = ["a", "b"]
point = [0.5, 0.0, 1.0]
axis = [0.0, 1.0, 0.0]
x_axis = [1.0, 0.0, 0.0]
radial = { stiffness = 1.0e5 }
axial = { stiffness = 2.0e5 }
angular = { stiffness = 1.0e3 }
damping = 0.03

[[bushing]]
name = "bg"
type = "general"
bodies = ["b", "c"]
point = [1.5, 0.0, 1.0]
axis = [0.0, 0.0, 1.0]
x_axis = [1.0, 0.0, 0.0]
x = { stiffness = 1.0e5 }
y = { stiffness = 1.0e5 }
z = { table = "tables/rb.table.json" }
rx = { stiffness = 1.0e3 }
ry = { stiffness = 1.0e3 }
rz = { stiffness = 0.0 }

[[force]]
name = "spring"
type = "spring_damper"
bodies = ["ground", "b"]
point = [1.0, 0.0, 2.0]
point_j = [1.0, 0.0, 1.0]
free_length = 0.9
force_curve = { x = [-0.1, 0.0, 0.1], f = [-500.0, 0.0, 800.0] }
damping_curve = { v = [-1.0, 0.0, 1.0], f = [-30.0, 0.0, 60.0] }
actuator = { type = "polynomial", coefficients = [5.0] }

[[force]]
name = "spring2"
type = "spring_damper"
bodies = ["a", "c"]
point = [0.0, 0.0, 1.0]
point_j = [2.0, 0.0, 1.0]
free_length = 2.0
stiffness = 100.0
damping = 3.0

[[force]]
name = "stop"
type = "bump_stop"
bodies = ["ground", "b"]
point = [1.0, 0.0, 2.0]
point_j = [1.0, 0.0, 1.0]
contact_length = 1.1
side = "compression"
stiffness = 1.0e4
damping = 50.0

[[force]]
name = "twist"
type = "rotational_spring_damper"
bodies = ["a", "b"]
axis = [0.0, 1.0, 0.0]
x_axis = [1.0, 0.0, 0.0]
torque_curve = { x = [-1.0, 1.0], f = [-20.0, 20.0] }
damping = 0.5
free_angle = 0.0

[[force]]
name = "push"
type = "applied_load"
body = "c"
point = [2.1, 0.0, 1.0]
force = [0.0, 0.0, 10.0]
torque = [0.0, 1.0, 0.0]
frame = "body"
motion = { type = "harmonic", amplitude = 1.0, frequency = 1.0 }

[simulation]
t_end = 0.5
output_step = 0.01
rtol = 1.0e-5
atol = 1.0e-7
method = "trbdf2"
max_step = 0.01
"""


def _write(tmp_path, text):
    path = tmp_path / "model.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_every_documented_key_is_loaded(tmp_path):
    _table(tmp_path)
    model, settings = load_model(_write(tmp_path, FULL))
    assert model.body_names == ("a", "b", "c")
    assert np.allclose(model.inertias[0], [[0.1, 0.01, 0.0], [0.01, 0.2, 0.0], [0.0, 0.0, 0.25]])
    assert np.allclose(model.u0[0], [0.1, 0.0, 0.0, 0.0, 0.0, 0.2])
    assert {s.kind for s in model.joint_sets} == set(JointType)
    assert model.n_constraints == 3 + 5 + 4 + 5 + 4 + 6 + 1 + 1
    kinds = {type(e) for e in model.elements}
    assert {BushingForces, SpringDamperSet, BumpStopSet, RotationalSpringDamperSet, AppliedLoadSet} <= kinds
    assert settings.t_end == 0.5 and settings.output_step == 0.01 and settings.method is Method.TRBDF2
    assert settings.rtol == 1e-5 and settings.atol == 1e-7 and settings.max_step == 0.01
    by_kind = {s.kind: s for s in model.bushing_sets}
    sph = by_kind[bushings.BushingType.SPHERICAL]
    x = np.array([0.002])
    assert np.allclose(sph.laws["radial"].force(x), LAW.force(x))                # the table's law
    assert np.allclose(sph.scale["radial"], [2.0])                                  # nominal scale
    assert equations(model).p[equations(model).parameters.slots("bs.radial.scale")] == 2.0
    assert np.allclose(sph.damping["radial"], [0.02])
    assert np.allclose(by_kind[bushings.BushingType.REVOLUTE].damping["axial"], [0.03])
    assert np.allclose(by_kind[bushings.BushingType.CYLINDRICAL].damping["angular"], [0.01])   # default b
    general = by_kind[bushings.BushingType.GENERAL]
    assert np.allclose(general.laws["z"].force(x), LAW.force(x))                     # default case axial
    assert abs(general.laws["rz"].force(np.array([1.0]))[0]) < 1e-100               # stiffness 0: free
    spring = next(e for e in model.elements if isinstance(e, SpringDamperSet))
    assert np.allclose(spring.spring.force(np.array([0.05, 0.0])), [400.0, 0.0])
    eq = equations(model)
    kin = eq.kinematics(model.q0, model.u0)
    assert set(eq.outputs(model.q0, model.u0, 0.0)) >= {"bs.radial", "br.axial", "bc.angle", "bg.rz",
                                                          "spring.length", "stop.force", "twist.angle"}
    assert spring.outputs(kin, 0.0)["spring.force"] == pytest.approx(800.0 * 0.1 / 0.1 + 5.0)


BASE = """
[model]
gravity = [0.0, 0.0, -9.81]
[[body]]
name = "a"
mass = 1.0
inertia = [0.1, 0.1, 0.1]
position = [0.0, 0.0, 0.0]
"""


@pytest.mark.parametrize("extra, match", [
    ("[[joint]]\nname = 'j'\ntype = 'spherical'\nbodies = ['ground', 'zz']\npoint = [0, 0, 0]",
     r'''key 'joint\["j"\].bodies' = \['ground', 'zz'\]: unknown body 'zz'; valid: ground, a'''),
    ("[[body]]\nname = 'a'\nmass = 1.0\ninertia = [1, 1, 1]\nposition = [0, 0, 0]",
     r"key 'body\[#2\].name' = 'a': used twice"),
    ("[[body]]\nname = 'b'\nmass = -1.0\ninertia = [1, 1, 1]\nposition = [0, 0, 0]",
     r'''key 'body\["b"\].mass' = -1.0: must be > 0'''),
    ("[[body]]\nname = 'b'\nmass = 1.0\ninertia = [[1, 0, 0], [0, -1, 0], [0, 0, 1]]\nposition = [0, 0, 0]",
     "body 'b': inertia not positive definite"),
    ("[[body]]\nname = 'b'\nmass = 1.0\ninertia = [1, [1, 0, 0], 1]\nposition = [0, 0, 0]",
     r'''key 'body\["b"\].inertia' = \[1, \[1, 0, 0\], 1\]: must be 3 numbers or 3 rows'''),
    ("[[body]]\nname = 'b'\nmass = 1.0\ninertia = [1, 1, 1]\nposition = [0, 0, 0]\norientation = [1, 1, 0, 0]",
     "body 'b': orientation must be unit"),
    ("[[joint]]\nname = 'j'\ntype = 'revolute'\nbodies = ['ground', 'a']\npoint = [0, 0, 0]\naxis = [0, 0, 0]",
     "joint 'j': axis has zero length"),
    ("[[joint]]\nname = 'j'\ntype = 'hinge'\nbodies = ['ground', 'a']",
     r'''key 'joint\["j"\].type' = 'hinge': is not valid; valid: cylindrical, distance, driver'''),
    ("[[joint]]\nname = 'j'\ntype = 'universal'\nbodies = ['ground', 'a']\npoint = [0, 0, 0]\naxis = [1, 0, 0]",
     r'''key 'joint\["j"\].axis_j': a universal joint needs this key'''),
    ("[[body]]\nname = 'b'\nmass = 1.0\ninertia = [1, 1, 1]\nposition = [0, 0, 0]\ncolour = 'red'",
     r'''key 'body\["b"\].colour' = 'red': is not a valid key; valid: name, mass, inertia'''),
    ("[[bushing]]\nname = 'k'\ntype = 'revolute'\nbodies = ['ground', 'a']\npoint = [0, 0, 0]\naxis = [0, 0, 0]\n"
     "radial = { stiffness = 1.0 }\naxial = { stiffness = 1.0 }\nangular = { stiffness = 1.0 }", "bushing 'k'.*axis"),
    ("[[bushing]]\nname = 'k'\ntype = 'spherical'\nbodies = ['ground', 'a']\npoint = [0, 0, 0]\nradial = { table = 'no.json' }",
     "bushing 'k', key 'radial'.*not found"),
    ("[[bushing]]\nname = 'k'\ntype = 'spherical'\nbodies = ['ground', 'a']\npoint = [0, 0, 0]\nradial = { stiffness = 1.0 }\n"
     "axial = { stiffness = 1.0 }", r'''key 'bushing\["k"\].axial' = \{'stiffness': 1.0\}: is not a component'''),
    ("[[bushing]]\nname = 'k'\ntype = 'general'\nbodies = ['ground', 'a']\npoint = [0, 0, 0]\naxis = [0, 0, 1]\n"
     + "\n".join(f"{c} = {{ stiffness = 1.0 }}" for c in ("x", "y", "z", "rx", "ry", "rz")),
     r'''key 'bushing\["k"\].x_axis': a general bushing needs this key'''),
    ("[[force]]\nname = 's'\ntype = 'spring_damper'\nbodies = ['ground', 'a']\npoint = [0, 0, 1]\npoint_j = [0, 0, 0]\nstiffness = 10.0",
     r'''key 'force\["s"\].free_length': a spring_damper force needs this key'''),
    ("[[force]]\nname = 's'\ntype = 'applied_load'\nbody = 'a'\nfree_length = 1.0",
     r'''key 'force\["s"\].free_length' = 1.0: does not apply to a applied_load force; valid: body, point'''),
    ("[[force]]\nname = 's'\ntype = 'bump_stop'\nbodies = ['ground', 'a']\npoint = [0, 0, 1]\npoint_j = [0, 0, 0]\n"
     "contact_length = 0.5\nforce_curve = { x = [0.0, 0.1, 0.05], f = [0.0, 1.0, 2.0] }",
     r'''key 'force\["s"\].force_curve.x' = \[0.0, 0.1, 0.05\]: must be strictly increasing'''),
    ("[simulation]\nmethod = 'euler'", r"key 'simulation.method' = 'euler': is not valid; valid: bdf"),
    ("[simulation]\nt_end = -1.0", r"key 'simulation.t_end' = -1.0: must be > 0"),
    ("[simulation]\nrtol = '1e-3'", r"key 'simulation.rtol' = '1e-3': expected a number, got a string"),
    ("[simulation]\nt_end = 10.0\noutput_step = 1e-7", r"key 'simulation.output_step' = 1e-07: must be at least"),
    ("[output]\nx = 1", r"key 'output' = \{'x': 1\}: is not a valid key; valid: model, body"),
])
def test_bad_input_names_file_element_and_key(tmp_path, extra, match):
    path = _write(tmp_path, BASE + "\n" + extra + "\n")
    with pytest.raises(ModelFileError, match=match) as err:
        load_model(path)
    assert str(err.value).startswith(str(path))


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ModelFileError, match="not found"):
        load_model(tmp_path / "nope.toml")
    with pytest.raises(ModelFileError, match="not a valid TOML file"):
        load_model(_write(tmp_path, "[model\n"))


def test_schema_tables_agree_with_the_builder():
    from bushride.schema import decode
    from bushride.table import ROTATION_CASES, TRANSLATION_CASES
    from mbsim import modelfile
    from mbsim.joints.types import JOINT_KINDS
    from mbsim.model import _FORCE_BUILDERS, DEFAULT_BUSHING_DAMPING
    from mbsim.motion import MOTIONS
    assert modelfile.JOINT_KEYS == {t.value: (k.required, k.optional) for t, k in JOINT_KINDS.items()}
    assert modelfile.BUSHING_COMPONENTS == {t.value: c for t, c in bushings.COMPONENTS.items()}
    assert set(modelfile.FORCE_KEYS) == set(_FORCE_BUILDERS)     # every force type has a builder
    assert modelfile.METHODS == tuple(m.value for m in Method)
    assert set(modelfile.MOTION_KEYS) == set(MOTIONS)
    assert modelfile.Bushing(name="k", type="spherical", bodies=("ground", "a"), point=(0, 0, 0),
                             radial=modelfile.Component(stiffness=1.0)).damping == DEFAULT_BUSHING_DAMPING
    for case in TRANSLATION_CASES + ROTATION_CASES:                 # every load case is accepted
        assert decode({"table": "t.json", "case": case}, modelfile.Component, "f").case == case


@pytest.mark.parametrize("table, expected", [("", "remove"), ("[simulation]\nredundant = 'error'", "error")])
def test_redundant_setting(tmp_path, table, expected):
    _, settings = load_model(_write(tmp_path, BASE + "\n" + table + "\n"))
    assert settings.redundant == expected and settings.method is Method.RADAU5
    assert (settings.rtol, settings.atol, settings.t_end, settings.max_step) == (1e-6, 1e-8, None, None)
