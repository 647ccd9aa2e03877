"""``python -m mbsim`` end to end on small models (called through ``main([...])``)."""

import json
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from mbsim.cli import main
from mbsim.io import read_result_csv

MODEL = """
[model]
gravity = [0.0, 0.0, -9.81]

[[body]]
name = "rod1"
mass = 1.0
inertia = [0.0834, 0.0834, 1.0e-4]
position = [0.5, 0.0, 0.0]
orientation = [1.0, 0.0, 0.0, 0.0]
velocity = [0.0, 0.5, 0.0]
angular_velocity = [0.0, 0.0, 1.0]

[[joint]]
name = "pivot"
type = "spherical"
bodies = ["ground", "rod1"]
point = [0.0, 0.0, 0.0]

[[bushing]]
name = "hinge"
type = "revolute"
bodies = ["ground", "rod1"]
point = [0.0, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]
radial = { stiffness = 1.0e6 }
axial = { stiffness = 1.0e6 }
angular = { stiffness = 1.0e4 }
damping = 0.01

[[bushing]]
name = "mount"
type = "general"
bodies = ["ground", "rod1"]
point = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
x_axis = [1.0, 0.0, 0.0]
x = { stiffness = 1.0e6 }
y = { stiffness = 1.0e6 }
z = { stiffness = 1.0e6 }
rx = { stiffness = 1.0e4 }
ry = { stiffness = 1.0e4 }
rz = { stiffness = 0.0 }
damping = 0.01

[simulation]
t_end = 0.1
output_step = 0.01
rtol = 1.0e-6
atol = 1.0e-8
"""


@pytest.fixture
def model(tmp_path):
    path = tmp_path / "model.toml"
    path.write_text(textwrap.dedent(MODEL))
    return path


def test_simulate_writes_the_listed_columns_and_summary(model, tmp_path, capsys):
    out = tmp_path / "res" / "result.csv"
    assert main(["simulate", str(model), "--out", str(out), "--quiet"]) == 0
    data = read_result_csv(out)
    body = [f"rod1.{c}" for c in ("x", "y", "z", "e0", "e1", "e2", "e3", "vx", "vy", "vz",
                                  "wx", "wy", "wz", "ax", "ay", "az")]
    bush = ["hinge.radial", "hinge.axial", "hinge.angle"] + [f"mount.{c}" for c in ("x", "y", "z", "rx", "ry", "rz")]
    assert list(data) == ["time"] + body + bush + ["energy"]
    assert np.allclose(data["time"], np.arange(11) * 0.01)
    assert np.allclose(data["rod1.e0"] ** 2 + data["rod1.e1"] ** 2 + data["rod1.e2"] ** 2 + data["rod1.e3"] ** 2, 1.0)
    assert np.allclose(data["rod1.wz"][0], 1.0) and np.allclose(data["rod1.vy"][0], 0.5)
    assert np.allclose(data["energy"][0], 0.5 * 0.25 + 0.5 * 1e-4, atol=1e-12)   # ½mv² + ½J_zω², V = 0
    assert np.all(np.diff(data["energy"]) < 1e-9)                                  # damped, no input
    summary = json.loads(out.with_suffix(".json").read_text())
    assert (summary["rtol"], summary["atol"], summary["method"], summary["max_step"]) == (1e-6, 1e-8, "radau5", None)
    for key in ("steps", "rejected_steps", "function_evaluations", "wall_time_s",
                "max_position_violation", "max_velocity_violation"):
        assert key in summary
    assert summary["success"] and summary["max_position_violation"] < 1e-9
    assert "completed" in capsys.readouterr().out


def test_describe_and_modes(model, tmp_path, capsys):
    assert main(["describe", str(model)]) == 0
    text = capsys.readouterr().out
    assert "constraints: 3; degrees of freedom: 3" in text and "hinge: revolute" in text
    out = tmp_path / "modes.json"
    assert main(["modes", str(model), "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["model"] == str(model) and len(doc["variants"]) == 1
    variant = doc["variants"][0]
    assert variant["joints"] is None and variant["degrees_of_freedom"] == 3 and len(variant["modes"]) >= 1
    assert set(variant) == {"joints", "degrees_of_freedom", "real_eigenvalues", "equilibrium_residual", "modes"}
    for m in variant["modes"]:
        assert m["frequency_Hz"] > 0 and m["label"] is None and set(m["shape"]) == {"rod1"}
        assert m["damped_frequency_Hz"] == pytest.approx(m["frequency_Hz"] * (1 - m["damping_ratio"] ** 2) ** 0.5)


@pytest.mark.parametrize("text", [MODEL.replace("mass = 1.0", "mass = 0.0"),
                                  MODEL.replace('"ground", "rod1"]\npoint = [0.0, 0.0, 0.0]\n\n[[bushing]]\nname = "hinge"',
                                                '"ground", "rodX"]\npoint = [0.0, 0.0, 0.0]\n\n[[bushing]]\nname = "hinge"'),
                                  MODEL + "\n[extra]\n"])
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, text, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(textwrap.dedent(text))
    out = tmp_path / "out.csv"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mbsim: error: ") and "\n" not in err and str(path) in err
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_integrator_failure_keeps_results_and_reports_time(tmp_path, capsys):
    text = """
    [model]
    gravity = [0.0, 0.0, 0.0]
    [[body]]
    name = "bob"
    mass = 1.0
    inertia = [0.01, 0.01, 0.01]
    position = [0.0, 0.0, -0.5]
    [[joint]]
    name = "rope"
    type = "distance"
    bodies = ["ground", "bob"]
    point = [0.0, 0.0, 0.0]
    point_j = [0.0, 0.0, -0.5]
    [[joint]]
    name = "pull"
    type = "driver"
    bodies = ["ground", "bob"]
    point = [0.0, 0.0, -0.5]
    axis = [1.0, 0.0, 0.0]
    coordinate = "translation"
    motion = { type = "polynomial", coefficients = [0.0, 5.0] }
    [simulation]
    t_end = 1.0
    output_step = 0.01
    """
    path = tmp_path / "fail.toml"
    path.write_text(textwrap.dedent(text))
    out = tmp_path / "fail.csv"
    assert main(["simulate", str(path), "--out", str(out), "--quiet"]) == 1       # a computation failed
    err = capsys.readouterr().err.strip()
    assert re.search(r"integrator failed at t = 0\.(09|1)", err) and "\n" not in err   # rope taut at 0.1 s
    data = read_result_csv(out)
    assert 0.05 < data["time"][-1] <= 0.1
    assert np.allclose(data["bob.x"], 5.0 * data["time"], atol=1e-6)
    summary = json.loads(out.with_suffix(".json").read_text())
    assert not summary["success"] and len(summary["last_state"]["q"]) == 1


def test_options_override_the_file_and_are_recorded(model, tmp_path, capsys):
    out = tmp_path / "run"                                        # no suffix: summary run.json
    assert main(["simulate", str(model), "--out", str(out), "--quiet", "--t-end", "0.02",
                 "--output-step", "0.005", "--rtol", "1e-4", "--atol", "1e-6", "--method", "sdirk3"]) == 0
    summary = json.loads((tmp_path / "run.json").read_text())
    assert (summary["rtol"], summary["atol"], summary["method"]) == (1e-4, 1e-6, "sdirk3")
    assert summary["t_end"] == pytest.approx(0.02) and summary["outputs"] == 5
    assert np.allclose(read_result_csv(out)["time"], [0.0, 0.005, 0.01, 0.015, 0.02])


def test_interrupt_exits_130_and_keeps_earlier_results(model, tmp_path, capsys, monkeypatch):
    import mbsim.integrate

    out = tmp_path / "result.csv"
    assert main(["simulate", str(model), "--out", str(out), "--quiet"]) == 0
    before = out.read_bytes(), out.with_suffix(".json").read_bytes()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(mbsim.integrate, "simulate", interrupted)
    capsys.readouterr()
    assert main(["simulate", str(model), "--out", str(out), "--quiet"]) == 130
    assert capsys.readouterr().err.strip().splitlines() == [
        "mbsim: interrupted; results written before the interruption are intact"]
    assert (out.read_bytes(), out.with_suffix(".json").read_bytes()) == before


@pytest.mark.parametrize("command, units", [
    ("simulate", ["end time, s", "output step, s", "relative tolerance", "default: [simulation] rtol, else 1e-6"]),
    ("describe", ["mass kg, CoM m"]),
    ("modes", ["Hz", "rotations rad body axes"]),
])
def test_help_states_units_defaults_and_an_example(command, units, capsys):
    with pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: None)" not in text and f"example: python -m mbsim {command} " in text
    assert all(u in text for u in units), units


def test_joints_option_is_refused_for_a_generic_model(model, capsys):
    assert main(["describe", str(model), "--joints", "ideal"]) == 2
    assert "--joints ideal: applies to vehicle files only" in capsys.readouterr().err


@pytest.mark.parametrize("code, absent", [
    ("from mbsim.cli import main\ntry:\n    main(['simulate', '--help'])\nexcept SystemExit:\n    pass",
     ["numpy", "numba", "scipy"]),                         # help and bad options answer at once
    ("import mbsim.io, mbsim.vehicle.output", ["scipy.interpolate", "scipy.integrate", "matplotlib"]),
])
def test_commands_load_only_what_they_use(code, absent):
    import subprocess
    import sys

    probe = code + "\nimport sys\nprint('loaded:', *[m for m in %r if m in sys.modules])" % absent
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "loaded:"


def test_simulating_a_constrained_model_imports_no_scipy_linalg_sparse_or_numba():
    """Start-up of a short simulation: the Schur complement's row order is computed without
    scipy.sparse (its import is about a tenth of the start-up), the LU factors come without
    scipy.linalg's package import (mbsim/lapack.py, 0.2–0.3 s), a run without a progress bar
    imports no tqdm, the model's set-up no numpy.ma (np.unique would) and, with the kernels
    compiled ahead of time, numba is never imported (mbsim/kernels/compiled.py)."""
    import os
    import subprocess
    import sys

    chain = Path(__file__).resolve().parents[1] / "benchmarks" / "chain16.toml"
    probe = (f"import sys\nfrom mbsim.io import load_model\nfrom mbsim.integrate import simulate\n"
             f"from mbsim.kernels.compiled import mode\nmodel, _ = load_model({str(chain)!r})\n"
             f"res = simulate(model, 0.05, 0.01)\nprint(res.success, res.stats.steps > 3, "
             f"model.n_constraints > 0, mode(), *[m for m in ('scipy.sparse', 'scipy.linalg', "
             f"'tqdm', 'numpy.ma', 'numba') if m in sys.modules])")
    env = {k: v for k, v in os.environ.items() if not k.startswith("MBSIM_KERNELS")}
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True,
                          env=env)
    shown = done.stdout.strip().splitlines()[-1]
    assert shown in ("True True True aot", "True True True jit numba",
                     "True True True jit numpy.ma numba")        # numba's typing imports numpy.ma


@pytest.mark.parametrize("argv, shown", [
    (["--help"], "ride      ride a vehicle file over a road file"),   # the vehicle's command listed
    (["ride", "--help"], "--speed KMH[,KMH...]"),
    (["ride", "car.toml", "--road", "road.toml", "--speed", "0", "--out", "out"],
     "argument --speed: '0' must be > 0 km/h"),
])
def test_help_and_bad_options_answer_without_the_solver(argv, shown):
    """``mbsim --help``, ``mbsim ride --help`` and a bad ride option load neither the compiled
    kernels nor SciPy nor matplotlib (the vehicle's modules are imported inside its commands)."""
    import subprocess
    import sys

    absent = ["numpy", "numba", "scipy", "matplotlib", "mbsim.vehicle.ride"]
    probe = (f"import sys\nfrom mbsim.cli import main\ntry:\n    main({argv!r})\nexcept SystemExit:\n"
             f"    pass\nprint('loaded:', *[m for m in {absent!r} if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert " ".join(shown.split()) in " ".join((done.stdout + done.stderr).split())
    assert done.stdout.strip().splitlines()[-1] == "loaded:"


def test_modes_without_equilibrium_fails_with_status_1(tmp_path, capsys):
    path = tmp_path / "free.toml"                  # a free body under gravity has no rest state
    path.write_text("[model]\ngravity = [0.0, 0.0, -9.81]\n[[body]]\nname = 'stone'\nmass = 1.0\n"
                    "inertia = [0.01, 0.01, 0.01]\nposition = [0.0, 0.0, 1.0]\n")
    out = tmp_path / "modes.json"
    assert main(["modes", str(path), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"mbsim: error: {path}: ") and "force residual 9.81 at body 'stone'" in err
    assert "\n" not in err and not out.exists()


@pytest.mark.parametrize("command", ["simulate", "modes"])
def test_the_model_file_is_never_an_output(model, command, capsys):
    before = model.read_bytes()
    assert main([command, str(model), "--out", str(model)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"mbsim: error: --out and the model file would both be written to {model}; give another name"
    assert model.read_bytes() == before
