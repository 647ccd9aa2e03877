"""``--sensitivity`` of ``mbsim simulate`` and ``mbsim ride``: the file it writes holds what the
Python call computes; bad names and methods are one-line input errors before any work."""

from pathlib import Path

import numpy as np
import pytest

from mbsim import io
from mbsim.cli import main
from mbsim.integrate import simulate

ROOT = Path(__file__).resolve().parents[1]
CORNER = ROOT / "data" / "models" / "suspension_corner.toml"
VEHICLE = ["ride", str(ROOT / "data/vehicle/small_car.toml"), "--road", str(ROOT / "data/roads/ten_bumps.toml"),
           "--speed", "90", "--joints", "bushing", "--quiet"]


def _read(path):
    return io.read_result_csv(path)


def test_simulate_writes_the_sensitivities_the_python_call_gives(tmp_path):
    out = tmp_path / "corner.csv"
    names = "arm_front.radial.scale,coil.spring.scale"
    assert main(["simulate", str(CORNER), "--out", str(out), "--t-end", "0.5", "--quiet",
                 "--sensitivity", names]) == 0
    written = _read(tmp_path / "corner.sensitivities.csv")
    model, settings = io.load_model(CORNER)
    res = simulate(model, 0.5, settings.output_step, rtol=settings.rtol, atol=settings.atol,
                   sensitivity=names.split(","))
    np.testing.assert_allclose(written["time"], res.times, rtol=1e-9)
    column = "wheel.z/coil.spring.scale"
    assert column in written and np.max(np.abs(written[column])) > 0
    np.testing.assert_allclose(written[column], res.sensitivities["wheel.z", "coil.spring.scale"],
                               rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("extra, message", [
    (["--sensitivity", "coil.spring.scal"], "--sensitivity coil.spring.scal: unknown parameter"),
    (["--sensitivity", "coil.spring.scale,coil.spring.scale"], "give distinct names"),
    (["--sensitivity", "coil.spring.scale", "--method", "sdirk3"], "needs --method radau5"),
])
def test_bad_sensitivity_options_are_input_errors(tmp_path, capsys, extra, message):
    out = tmp_path / "r.csv"
    assert main(["simulate", str(CORNER), "--out", str(out), "--quiet"] + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not out.exists()


def test_ride_writes_sensitivities_of_its_columns(tmp_path, capsys):
    out = tmp_path / "ride"
    assert main(VEHICLE + ["--out", str(out), "--t-end", "0.3", "--sensitivity", "rear.radial.scale"]) == 0
    assert "--rtol 0.001: the sensitivities carry" in capsys.readouterr().err   # the default
    written = _read(out / "sensitivities.csv")
    ride = _read(out / "ride.csv")
    np.testing.assert_array_equal(written["time"], ride["time"])
    assert {c.split("/")[0] for c in written if c != "time"} == set(ride) - {"time"}
    assert np.max(np.abs(written["chassis.z/rear.radial.scale"])) > 1e-6   # the car sits lower


def test_ride_with_an_unknown_parameter_fails_before_riding(tmp_path, capsys):
    out = tmp_path / "ride"
    assert main(VEHICLE + ["--out", str(out), "--sensitivity", "rear.radial.scal"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--sensitivity rear.radial.scal: unknown parameter" in err[0]
    assert not (out / "ride.csv").exists()
