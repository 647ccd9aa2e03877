"""FE design derivatives: partial stresses, shape derivatives, adjoint curve derivatives against
central differences of full FE runs (material constants and dimensions), the exact torsional
stiffness of an annulus, and the CLI's derivatives files."""

import dataclasses
import json

import numpy as np
import pytest
from skfem import MeshHex

from bushride.table import (KnotDerivative, StiffnessLaw, StiffnessTable, TableError, read_table,
                            write_table)
from fecharac import derivatives
from fecharac.cli import main
from fecharac.curve_derivatives import read_derivatives_csv
from fecharac.geometry import CylindricalGeometry, SphericalGeometry
from fecharac.geometry_parameters import geometry_names, geometry_parameter
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.material_parameters import material_parameters, with_value
from fecharac.materials import (MooneyRivlin, NearlyIncompressible, NeoHooke, Ogden, Polynomial,
                                ReducedPolynomial, Volumetric)
from fecharac.mesh import MeshSpec, build_mesh
from fecharac.mixed import MixedHex
from fecharac.newton import NewtonOptions
from bushing_files import coarse_bushing

LAWS = {
    "mooney-rivlin": NearlyIncompressible(MooneyRivlin(0.4e6, 0.1e6), Volumetric((2.0e-9,))),
    "yeoh": NearlyIncompressible(ReducedPolynomial(0.4e6, -0.02e6, 0.005e6),
                                 Volumetric((2.0e-9,))),
    "polynomial": NearlyIncompressible(Polynomial({(1, 0): 0.4e6, (0, 1): 0.05e6,
                                                   (1, 1): 0.01e6}), Volumetric((2.0e-9, 1e-8))),
    "ogden": NearlyIncompressible(Ogden((0.45e6, 0.05e6), (2.2, -1.5)), Volumetric((2.0e-9,))),
}
CYLINDER = CylindricalGeometry(0.012, 0.030, 0.030)
SPHERE = SphericalGeometry(0.012, 0.030)
CASES = {LoadCase.RADIAL: 0.004, LoadCase.AXIAL: 0.004, LoadCase.TORSIONAL: 0.3,
         LoadCase.CONICAL: 0.1, LoadCase.SPHERICAL: 0.004}
TIGHT = NewtonOptions(rtol=1e-11, atol=1e-12)
"""Newton tolerance far below the central differences' step, so that they are not noise."""


def _mesh(case):
    if case is LoadCase.SPHERICAL:
        return build_mesh(SPHERE, MeshSpec(2, 8))
    return build_mesh(CYLINDER, MeshSpec(2, 12, 2))


@pytest.mark.parametrize("law", LAWS.values(), ids=LAWS)
def test_partial_stresses_and_pressures_are_derivatives_of_the_law(law):
    """∂P̄/∂θ and ∂U'/∂θ against central differences of the law with θ(1 ± h)."""
    rng = np.random.default_rng(3)
    F = np.eye(3)[:, :, None] + 0.25 * rng.standard_normal((3, 3, 6))
    J_bar = np.array([0.98, 1.0, 1.03])
    for name, p in material_parameters(law).items():
        h = 1e-6 * abs(p.value)
        plus, minus = with_value(law, name, p.value + h), with_value(law, name, p.value - h)
        if p.dstress is not None:
            fd = (plus.isochoric.stress(F) - minus.isochoric.stress(F)) / (2 * h)
            np.testing.assert_allclose(p.dstress(F), fd, rtol=0, atol=1e-6 * np.abs(fd).max())
        else:
            assert np.array_equal(plus.isochoric.stress(F), law.isochoric.stress(F))
        if p.dpressure is not None:
            fd = (plus.volumetric.dU(J_bar) - minus.volumetric.dU(J_bar)) / (2 * h)
            np.testing.assert_allclose(p.dpressure(J_bar), fd, rtol=0,
                                       atol=1e-6 * np.abs(fd).max())
        else:
            assert np.array_equal(plus.volumetric.dU(J_bar), law.volumetric.dU(J_bar))


def test_parameter_names_are_the_constants_of_each_law():
    assert list(material_parameters(LAWS["ogden"])) == ["mu_1", "alpha_1", "mu_2", "alpha_2",
                                                        "D1"]
    assert list(material_parameters(LAWS["yeoh"])) == ["C10", "C20", "C30", "D1"]
    assert list(material_parameters(LAWS["polynomial"])) == ["C10", "C01", "C11", "D1", "D2"]
    neo = NearlyIncompressible(NeoHooke(0.5e6), Volumetric((1e-9,)))
    assert {n: p.unit for n, p in material_parameters(neo).items()} == {"C10": "Pa",
                                                                         "D1": "Pa^-1"}


@pytest.mark.parametrize("law_name", LAWS)
@pytest.mark.parametrize("case", CASES, ids=[c.value for c in CASES])
def test_curve_derivatives_match_central_differences_of_full_runs(case, law_name):
    """dR/dθ at every increment = (R(θ(1 + h)) − R(θ(1 − h))) / (2 h θ) of re-run paths.

    Target 0.5 %; asserted 1e-4 of the largest |dR/dθ| of the curve (measured ≤ 4e-7: the
    differences' truncation, O(h²) with h = 1e-4, and the Newton tolerance 1e-11).
    """
    law, mesh, amplitude = LAWS[law_name], _mesh(case), CASES[case]
    # D2 ((J − 1)⁴ / D2 with J − 1 ~ 1e-4) moves the curve by ~1e-12 relative: below the
    # differences' resolution; its partial is checked in the test above.
    parameters = tuple(p for p in material_parameters(law).values() if p.name != "D2")
    result = run_case(BondedBushing.build(mesh, law), case, amplitude, 3, TIGHT,
                      parameters=parameters)
    assert result.success and result.derivatives.names == tuple(p.name for p in parameters)
    h = 1e-4
    for k, p in enumerate(parameters):
        curves = [run_case(BondedBushing.build(mesh, with_value(law, p.name, p.value * f)), case,
                           amplitude, 3, TIGHT).curve.values for f in (1 + h, 1 - h)]
        fd = (curves[0] - curves[1]) / (2 * h * p.value)
        exact = result.derivatives.values[:, k]
        assert exact[0] == 0.0
        np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-4 * np.abs(fd).max(),
                                   err_msg=f"{case.value} d/d{p.name}")


def test_adjoint_by_factorisation_gives_the_refined_derivatives(monkeypatch):
    """With no refinement sweeps allowed the converged tangent is factorised: same result."""
    law, mesh = LAWS["mooney-rivlin"], _mesh(LoadCase.RADIAL)
    parameters = tuple(material_parameters(law).values())
    refined = run_case(BondedBushing.build(mesh, law), LoadCase.RADIAL, 0.004, 3,
                       parameters=parameters)
    monkeypatch.setattr(derivatives, "MAX_REFINE", 0)
    factorised = run_case(BondedBushing.build(mesh, law), LoadCase.RADIAL, 0.004, 3,
                          parameters=parameters)
    assert refined.adjoint_sweeps[0] == 0 and min(refined.adjoint_sweeps[1:]) >= 1
    assert factorised.adjoint_sweeps == (0, -1, -1, -1)
    np.testing.assert_allclose(factorised.derivatives.values, refined.derivatives.values,
                               rtol=1e-8, atol=0)


def test_torsional_stiffness_derivative_of_a_neo_hookean_annulus():
    """K_t = 4π μ L a² b² / (b² − a²), μ = 2 C10: ∂K_t/∂C10 = K_t/C10 = 8π L a² b² / (b² − a²),
    and ∂K_t/∂D1 = 0 (the shear is isochoric at small strain). The FE derivative (one increment
    of 1e-4 rad) carries the mesh error of K_t itself: 2.0 %, 0.59 %, 0.15 % on the 2 × 32 × 1,
    4 × 64 × 1, 8 × 128 × 1 meshes (second order, measured)."""
    a, b, length, C10, D1 = 0.012, 0.030, 0.020, 0.5e6, 2e-9
    law = NearlyIncompressible(NeoHooke(C10), Volumetric((D1,)))
    exact = 8 * np.pi * length * a**2 * b**2 / (b**2 - a**2)
    parameters = tuple(material_parameters(law).values())
    errors = []
    for n in (2, 4, 8):
        bushing = BondedBushing.build(build_mesh(CylindricalGeometry(a, b, length),
                                                 MeshSpec(n, 16 * n, 1)), law)
        result = run_case(bushing, LoadCase.TORSIONAL, 1e-4, 1, NewtonOptions(rtol=1e-10),
                          parameters=parameters)
        assert result.success
        dK = result.derivatives.values[1] / 1e-4
        stiffness = result.curve.values[1] / 1e-4
        assert dK[0] == pytest.approx(stiffness / C10, rel=1e-9)   # M is linear in C10
        assert abs(dK[1] * D1 / stiffness) < 1e-9                   # ∂ ln K_t / ∂ ln D1 ≈ 0
        errors.append(abs(dK[0] / exact - 1.0))
    assert max(errors) < 0.025 and errors[0] > errors[1] > errors[2], errors
    assert np.log2(errors[1] / errors[2]) > 1.8, errors


@pytest.mark.parametrize("geometry,spec", [(CYLINDER, MeshSpec(2, 12, 2)),
                                           (SPHERE, MeshSpec(2, 8))], ids=["annulus", "shell"])
def test_mesh_nodes_are_linear_in_the_dimensions(geometry, spec):
    """The design velocity does not depend on the difference step, and a mesh at θ + δ is the
    mesh at θ moved by δ V (same topology): the meshers' maps are linear in each dimension."""
    mesh = build_mesh(geometry, spec)
    for name in geometry_names(geometry):
        p = geometry_parameter(geometry, spec, name)
        np.testing.assert_allclose(geometry_parameter(geometry, spec, name, step=0.05).velocity,
                                   p.velocity, rtol=0, atol=1e-9)
        delta = 0.1 * p.value
        moved = build_mesh(dataclasses.replace(geometry, **{name: p.value + delta}), spec)
        assert np.array_equal(moved.mesh.t, mesh.mesh.t)
        np.testing.assert_allclose(moved.mesh.p.T, mesh.mesh.p.T + delta * p.velocity, rtol=0,
                                   atol=1e-15)


@pytest.mark.parametrize("law", [LAWS["mooney-rivlin"], LAWS["ogden"]], ids=["mr", "ogden"])
def test_shape_forces_are_the_derivative_of_the_residual_in_the_nodes(law):
    """∂r/∂X·V at fixed nodal u against central differences of the residual of moved meshes."""
    rng = np.random.default_rng(4)
    base = build_mesh(CylindricalGeometry(0.012, 0.030, 0.020), MeshSpec(2, 8, 2))
    model = MixedHex.from_mesh(base, law)
    u = 1e-3 * rng.standard_normal((model.n_nodes, 3))
    V = 1e-2 * rng.standard_normal((model.n_nodes, 3))

    def moved(h):
        mesh = MeshHex(base.mesh.p + h * V.T, base.mesh.t, validate=False)
        return MixedHex.from_mesh(dataclasses.replace(base, mesh=mesh), law)

    fd = (moved(1e-6).residual(u) - moved(-1e-6).residual(u)) / 2e-6
    np.testing.assert_allclose(model.shape_forces(u, V[None])[0], fd, rtol=0,
                               atol=1e-7 * np.abs(fd).max())


GEOMETRY_CASES = [(case, name) for case in CASES for name in geometry_names(
    SPHERE if case is LoadCase.SPHERICAL else CYLINDER)]


@pytest.mark.parametrize("case,name", GEOMETRY_CASES,
                         ids=[f"{c.value}-{n}" for c, n in GEOMETRY_CASES])
def test_dimension_derivatives_match_central_differences_of_remeshed_runs(case, name):
    """dR/dθ for a dimension against full runs on meshes of θ(1 ± h) (same counts); asserted
    1e-4 of the largest |dR/dθ| (measured ≤ 1e-7)."""
    geometry = SPHERE if case is LoadCase.SPHERICAL else CYLINDER
    spec = MeshSpec(2, 8) if case is LoadCase.SPHERICAL else MeshSpec(2, 12, 2)
    law, amplitude = LAWS["mooney-rivlin"], CASES[case]
    p = geometry_parameter(geometry, spec, name)
    result = run_case(BondedBushing.build(build_mesh(geometry, spec), law), case, amplitude, 3,
                      TIGHT, parameters=(p,))
    h = 1e-4
    curves = [run_case(BondedBushing.build(build_mesh(dataclasses.replace(
        geometry, **{name: p.value * f}), spec), law), case, amplitude, 3, TIGHT).curve.values
        for f in (1 + h, 1 - h)]
    fd = (curves[0] - curves[1]) / (2 * h * p.value)
    np.testing.assert_allclose(result.derivatives.column(name), fd, rtol=0,
                               atol=1e-4 * np.abs(fd).max())


def test_torsional_stiffness_dimension_derivatives_of_a_neo_hookean_annulus():
    """∂K_t/∂a = K_t (2/a + 2a/(b² − a²)), ∂K_t/∂b = K_t (2/b − 2b/(b² − a²)), ∂K_t/∂L = K_t/L.
    Mesh errors (measured, 2 × 32 × 1, 4 × 64 × 1, 8 × 128 × 1): a 0.39 %, 0.19 %, 0.057 %;
    b 13 %, 4.3 %, 1.2 % (its two terms nearly cancel: −12 vs +67 and −79 per m); L as K_t,
    2.0 %, 0.59 %, 0.15 %."""
    a, b, length, C10 = 0.012, 0.030, 0.020, 0.5e6
    law = NearlyIncompressible(NeoHooke(C10), Volumetric((2e-9,)))
    stiffness = 8 * np.pi * C10 * length * a**2 * b**2 / (b**2 - a**2)
    exact = stiffness * np.array([2 / a + 2 * a / (b**2 - a**2), 2 / b - 2 * b / (b**2 - a**2),
                                  1 / length])
    geometry = CylindricalGeometry(a, b, length)
    errors = []
    for n in (2, 4, 8):
        spec = MeshSpec(n, 16 * n, 1)
        parameters = tuple(geometry_parameter(geometry, spec, name)
                           for name in ("inner_radius", "outer_radius", "length"))
        result = run_case(BondedBushing.build(build_mesh(geometry, spec), law),
                          LoadCase.TORSIONAL, 1e-4, 1, NewtonOptions(rtol=1e-10),
                          parameters=parameters)
        errors.append(np.abs(result.derivatives.values[1] / 1e-4 / exact - 1.0))
    errors = np.array(errors)                                    # (mesh, parameter)
    assert np.all(errors[0] > errors[1]) and np.all(errors[1] > errors[2]), errors
    assert np.all(np.log2(errors[1] / errors[2]) > 1.5), errors
    assert np.all(errors[2] < [0.001, 0.015, 0.002]), errors


COARSE = coarse_bushing(axial_elements=2, steps=2, cases=("radial", "torsional"))


@pytest.fixture
def bushing(tmp_path):
    path = tmp_path / "coarse.toml"
    path.write_text(COARSE)
    return path


def test_cli_writes_derivatives_and_fit_accepts_the_folder(bushing, tmp_path):
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out), "--derivatives",
                 "D1,C10,length"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "radial.csv", "radial.derivatives.csv", "run.json", "torsional.csv",
        "torsional.derivatives.csv"]
    header = (out / "torsional.derivatives.csv").read_text().splitlines()[0]
    assert header == "angle_rad,dmoment_Nm/dD1_Pa^-1,dmoment_Nm/dC10_Pa,dmoment_Nm/dlength_m"
    radial = read_derivatives_csv(out / "radial.derivatives.csv")
    assert radial.names == ("D1", "C10", "length") and radial.units == ("Pa^-1", "Pa", "m")
    curve = np.loadtxt(out / "radial.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(radial.abscissa, curve[:, 0])
    # stiffer rubber, stiffer bulk (smaller D1) or a longer bushing: a larger force
    assert np.all(radial.column("C10")[1:] > 0) and np.all(radial.column("D1")[1:] < 0)
    assert np.all(radial.column("length")[1:] > 0)
    assert main(["fit", str(out), "--out", str(tmp_path / "t.json")]) == 0
    table = read_table(tmp_path / "t.json")
    np.testing.assert_array_equal(table.law("radial").x, radial.abscissa)
    for name, unit in zip(radial.names, radial.units):
        assert table.derivatives["radial"][name].unit == unit
        np.testing.assert_array_equal(table.derivatives["radial"][name].df, radial.column(name))
    assert set(table.derivatives) == {"radial", "torsional"}
    (out / "radial.derivatives.csv").write_text(header + "\n")
    assert main(["fit", str(out), "--out", str(tmp_path / "t2.json")]) == 2
    assert not (tmp_path / "t2.json").exists()


def test_cli_refuses_an_unknown_parameter_and_writes_nothing(bushing, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["curves", str(bushing), "--out", str(out), "--derivatives", "C10,mu_1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--derivatives: 'mu_1'" in err[0]
    assert "valid: C10, C01, D1, inner_radius, outer_radius, length" in err[0]
    assert not out.exists()


def test_table_without_derivatives_reads_as_before_and_bad_ones_are_refused(tmp_path):
    x = np.array([0.0, 1e-3, 2e-3])
    law = StiffnessLaw(x, 1e6 * x, np.full(3, 1e6))
    plain = read_table(write_table(StiffnessTable("b", {"radial": law}), tmp_path / "p.json"))
    assert plain.derivatives == {}
    assert "derivatives" not in json.loads((tmp_path / "p.json").read_text())["cases"]["radial"]
    table = StiffnessTable("b", {"radial": law}, derivatives={
        "radial": {"C10": KnotDerivative("Pa", np.array([0.0, 2e-3, 4e-3]))}})
    path = write_table(table, tmp_path / "d.json")
    np.testing.assert_array_equal(read_table(path).derivatives["radial"]["C10"].df,
                                  [0.0, 2e-3, 4e-3])
    doc = json.loads(path.read_text())
    doc["cases"]["radial"]["derivatives"]["C10"]["df"] = [0.0, 1.0]
    path.write_text(json.dumps(doc))
    with pytest.raises(TableError, match=r"cases\.radial.*derivatives\.C10\.df.*has 2 values"):
        read_table(path)
