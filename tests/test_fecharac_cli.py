"""``python -m fecharac``: files, headers, run record, atomic output, bad input, failures."""

import hashlib
import json
import subprocess
import sys

import meshio
import numpy as np
import pytest

from fecharac import cli, config
from fecharac.cli import main
from fecharac.mesh import MeshError
from fecharac.loadcases import MOTIONS, LoadCase
from bushride.table import read_table
from bushing_files import coarse_bushing

COARSE = coarse_bushing()


@pytest.fixture
def bushing(tmp_path):
    path = tmp_path / "coarse.toml"
    path.write_text(COARSE)
    return path


def _no_temporaries(folder):
    return not [p.name for p in folder.iterdir() if p.name.startswith(".") or ".tmp" in p.name]


def test_help_lists_subcommands(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "curves" in out and "fit" in out


def test_curves_and_fit_end_to_end(bushing, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out), "--plot", "--vtu",
                 "--cases", "radial,torsional"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["curves.png", "radial.csv", "radial.vtu", "run.json", "torsional.csv",
                     "torsional.vtu"]
    assert _no_temporaries(out)
    assert (out / "radial.csv").read_text().splitlines()[0] == "displacement_m,force_N"
    assert (out / "torsional.csv").read_text().splitlines()[0] == "angle_rad,moment_Nm"
    radial = np.loadtxt(out / "radial.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(radial[:, 0], [0.0, 0.001, 0.002, 0.003])
    assert radial[0, 1] == pytest.approx(0.0, abs=1e-6) and np.all(np.diff(radial[:, 1]) > 0)
    assert (out / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    run = json.loads((out / "run.json").read_text())
    assert run["success"] is True and run["bushing"] == "coarse"
    assert run["input_hash"] == hashlib.sha256(bushing.read_bytes()).hexdigest()
    assert run["mesh"]["elements"] == 2 * 10 * 3
    assert {"python", "numpy", "scipy", "scikit-fem", "meshio"} <= set(run["versions"])
    case = run["cases"]["radial"]
    assert case["success"] and len(case["newton_iterations"]) == 3
    assert len(case["residual_norms_N"]) == 3 and case["load_factors"][-1] == 1.0
    # reactions in run.json agree with the curve
    np.testing.assert_allclose(np.array(case["reaction_force_N"])[:, 0], radial[:, 1], rtol=1e-9)

    vtu = meshio.read(out / "radial.vtu")
    assert vtu.cells[0].type == "hexahedron" and len(vtu.cells[0].data) == 60
    outer = np.isclose(np.hypot(vtu.points[:, 0], vtu.points[:, 1]), 0.030)
    sleeve = vtu.point_data["displacement"][outer]                  # the sleeve's rigid motion
    np.testing.assert_allclose(sleeve, np.broadcast_to([0.003, 0, 0], sleeve.shape), atol=1e-12)
    assert {"pressure", "von_mises"} <= set(vtu.cell_data)
    assert np.all(vtu.cell_data["von_mises"][0] > 0)

    table = tmp_path / "table.json"
    assert main(["fit", str(out), "--out", str(table)]) == 0
    law = read_table(table).law("radial")
    np.testing.assert_allclose(law.force(radial[:, 0]), radial[:, 1], rtol=1e-9, atol=1e-6)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert f"wrote {out}/ (all cases converged): curves.png, radial.csv, radial.vtu, run.json, " \
        f"torsional.csv, torsional.vtu" in captured.out


@pytest.mark.parametrize("command", [[], ["curves"], ["fit"]])
def test_help_states_units_defaults_and_an_example(capsys, command):
    assert main(command + ["--help"]) == 0
    text = capsys.readouterr().out
    assert "example:" in text and "fecharac " in text.split("example:")[1]
    assert "(default: None)" not in text
    if command:
        assert "units:" in text and " m " in text and "rad" in text and "required" in text
    if command == ["curves"]:
        assert "(default: all of them)" in " ".join(text.split())


def snapshot(folder):
    return {p.relative_to(folder): p.stat().st_mtime_ns for p in folder.rglob("*")}


def test_curves_folder_holds_exactly_one_run(bushing, tmp_path):
    """A second run into the same folder, with fewer cases and no plot, leaves only its own files;
    a run of another bushing replaces it too."""
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out), "--plot", "--vtu",
                 "--cases", "radial,torsional"]) == 0
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "axial"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["axial.csv", "run.json"]
    assert list(json.loads((out / "run.json").read_text())["cases"]) == ["axial"]
    other = tmp_path / "other.toml"
    other.write_text(COARSE.replace('name = "coarse"', 'name = "other"'))
    assert main(["curves", str(other), "--out", str(out), "--cases", "radial"]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["bushing"] == "other" and sorted(p.name for p in out.iterdir()) == \
        ["radial.csv", "run.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["coarse.toml", "other.toml", "out"]


def test_interrupted_run_leaves_the_previous_run_intact(bushing, tmp_path, capsys, monkeypatch):
    """Ctrl-C during the second case: exit 130, one line, the folder exactly as the previous
    run left it, and no temporary folder beside it."""
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "axial"]) == 0
    before = snapshot(out)
    real = cli.run_case
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(args[1])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(cli, "run_case", interrupted)
    capsys.readouterr()
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "radial,torsional"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert [line for line in err if line.startswith("fecharac")] == \
        ["fecharac: interrupted; results written before the interruption are intact"]
    assert snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["coarse.toml", "out"]
    fresh = tmp_path / "fresh"                               # a first run interrupted: nothing
    calls.clear()
    assert main(["curves", str(bushing), "--out", str(fresh), "--cases", "radial,axial"]) == 130
    assert not fresh.exists() and sorted(p.name for p in tmp_path.iterdir()) == \
        ["coarse.toml", "out"]


def test_stale_temporary_of_a_killed_run_is_not_results(bushing, tmp_path):
    """A kill leaves a hidden sibling ``.out.*.tmp``; it is outside the folder, so neither a new
    run nor ``fit`` reads it."""
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "axial"]) == 0
    stale = tmp_path / ".out.killed.tmp"
    stale.mkdir()
    (stale / "radial.csv").write_text("displacement_m,force_N\n0,0\n")
    assert main(["fit", str(out), "--out", str(tmp_path / "t.json")]) == 0
    assert sorted(read_table(tmp_path / "t.json").laws) == ["axial"]
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "radial"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["radial.csv", "run.json"]


def test_table_inside_the_curves_folder_as_make_writes_it(bushing, tmp_path):
    """``make curves`` fits into DIR/table.json: fit accepts it, and the next curves run
    replaces the folder (table included) whole."""
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "axial"]) == 0
    assert main(["fit", str(out), "--out", str(out / "table.json")]) == 0
    assert main(["fit", str(out), "--out", str(out / "table.json")]) == 0   # fit again
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "radial"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["radial.csv", "run.json"]


def test_mesh_too_coarse_exits_2(bushing, tmp_path, capsys, monkeypatch):
    """An invalid mesh (MeshError from the Jacobian check) is bad input naming key 'mesh'."""
    def inverted(geometry, spec):
        raise MeshError("mesh too coarse: 1 of 60 elements have a non-positive Jacobian")
    monkeypatch.setattr(config, "build_mesh", inverted)
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "key 'mesh'" in err and "mesh too coarse" in err
    assert str(bushing) in err and not out.exists()


def test_failed_case_writes_converged_part_and_exits_1(bushing, tmp_path, capsys):
    text = COARSE.replace("radial = { max = 0.003, steps = 3 }",
                          "radial = { max = 0.017, steps = 10 }") + "[solver]\nmax_cutbacks = 1\n"
    bushing.write_text(text)
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "radial,axial"]) == 1
    err = capsys.readouterr().err
    assert "case 'radial' failed" in err and "increment" in err
    run = json.loads((out / "run.json").read_text())
    assert run["success"] is False
    assert run["cases"]["radial"]["success"] is False and run["cases"]["axial"]["success"]
    kept = np.loadtxt(out / "radial.csv", delimiter=",", skiprows=1, ndmin=2)
    assert kept.shape[0] >= 2 and kept[-1, 0] < 0.017
    assert len(run["cases"]["radial"]["newton_iterations"]) == kept.shape[0] - 1
    assert _no_temporaries(out) and run["partial"] is True
    assert sorted(p.name for p in out.iterdir()) == ["axial.csv", "radial.csv", "run.json"]
    table = tmp_path / "table.json"                      # fit takes the converged case alone
    assert main(["fit", str(out), "--out", str(table)]) == 0
    assert sorted(read_table(table).laws) == ["axial"]
    assert "left out (failed): radial" in capsys.readouterr().out


def test_every_case_motion_has_its_curve_header(bushing, tmp_path):
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out)]) == 0
    for case in ("radial", "axial", "torsional", "conical"):
        header = (out / f"{case}.csv").read_text().splitlines()[0]
        rotation = MOTIONS[LoadCase(case)].rotation
        assert header == ("angle_rad,moment_Nm" if rotation else "displacement_m,force_N")


def test_module_entry_point_runs(tmp_path):
    """``python -m fecharac`` reaches main: help exits 0, bad input exits 2 in one line."""
    ok = subprocess.run([sys.executable, "-m", "fecharac", "--help"], capture_output=True,
                        text=True)
    assert ok.returncode == 0 and "curves" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "fecharac", "curves", str(tmp_path / "no.toml"),
                          "--out", str(tmp_path / "out")], capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_curves_accepts_an_empty_folder_and_an_earlier_record(bushing, tmp_path):
    """An existing empty folder, or one holding a run.json of fecharac written before run.json
    had a ``format`` key, is replaced; the new record has the format."""
    out = tmp_path / "out"
    out.mkdir()
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "axial"]) == 0
    (out / "run.json").write_text(json.dumps({"bushing": "old", "input_hash": "0" * 64,
                                              "cases": {}}))
    (out / "stale.csv").write_text("x\n")
    assert main(["curves", str(bushing), "--out", str(out), "--cases", "axial"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["axial.csv", "run.json"]
    run = json.loads((out / "run.json").read_text())
    assert (run["format"], run["version"], run["partial"]) == ("fecharac.curves", 1, False)
    assert run["cases"]["axial"]["csv"] == {
        "file": "axial.csv", "sha256": hashlib.sha256((out / "axial.csv").read_bytes()).hexdigest()}
