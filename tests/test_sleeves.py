"""Rigid intermediate sleeves: series-of-annuli stiffnesses, an exactly rigid sleeve carrying no
net load at finite rotation, the reduced tangent against finite differences, and the file keys."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fecharac.cli import main
from fecharac.geometry import CylindricalGeometry, Sleeve
from fecharac.geometry_parameters import geometry_parameter, with_dimensions
from fecharac.loadcases import BondedBushing, LoadCase, run_case
from fecharac.material_parameters import material_parameters, with_value
from fecharac.materials import MooneyRivlin, NearlyIncompressible, NeoHooke, Volumetric
from fecharac.mesh import MeshSpec, build_mesh
from fecharac.newton import NewtonOptions

G = 1.0e6                                            # Pa, small-strain shear modulus
NEO_HOOKE = NearlyIncompressible(NeoHooke(G / 2), Volumetric((2.0 / (1000 * G),)))
A, S_IN, S_OUT, B = 0.010, 0.0145, 0.0155, 0.020     # m: tube, thin sleeve, outer sleeve
LONG = 20 * (B - A)                                  # m, long enough for the axial formula
SPEC = MeshSpec(2, 24, 10)                           # two elements through each layer


def stiffness(geometry, case, amplitude=1e-6):
    """Reaction over motion of one tiny increment (N/m or N·m/rad)."""
    result = run_case(BondedBushing.build(build_mesh(geometry, SPEC), NEO_HOOKE), case,
                      amplitude, 1)
    assert result.success
    return result.curve.values[1] / amplitude


def test_axial_and_torsional_stiffness_are_the_series_of_the_two_annuli():
    """A thin rigid sleeve leaves axial and torsional stiffness those of the two rubber annuli
    in series, 1/k = Σ ln(r_o/r_i)/(2πGL) and 1/K_t = Σ (1/r_i² − 1/r_o²)/(4πGL), and raises the
    radial stiffness (it stops the rubber's flow around the tube)."""
    sleeved = CylindricalGeometry(A, B, LONG, sleeves=(Sleeve(S_IN, S_OUT),))
    layers = ((A, S_IN), (S_OUT, B))
    axial = 1.0 / sum(np.log(ro / ri) / (2 * np.pi * G * LONG) for ri, ro in layers)
    torsional = 1.0 / sum((1 / ri**2 - 1 / ro**2) / (4 * np.pi * G * LONG) for ri, ro in layers)
    assert stiffness(sleeved, LoadCase.AXIAL) == pytest.approx(axial, rel=0.02)
    assert stiffness(sleeved, LoadCase.TORSIONAL) == pytest.approx(torsional, rel=0.02)
    plain = CylindricalGeometry(A, B, LONG)
    assert stiffness(sleeved, LoadCase.RADIAL) > 2.0 * stiffness(plain, LoadCase.RADIAL)


@pytest.fixture(scope="module")
def coarse():
    geometry = CylindricalGeometry(0.012, 0.030, 0.030, sleeves=(Sleeve(0.019, 0.021),))
    material = NearlyIncompressible(MooneyRivlin(0.4e6, 0.1e6), Volumetric((2e-9,)))
    return BondedBushing.build(build_mesh(geometry, MeshSpec(2, 12, 2)), material)


@pytest.mark.parametrize("case, amplitude", [(LoadCase.TORSIONAL, 0.6), (LoadCase.CONICAL, 0.2),
                                             (LoadCase.RADIAL, 0.005)])
def test_sleeve_stays_rigid_and_carries_no_net_load(coarse, case, amplitude):
    """At a finite motion the sleeve's nodes keep their distances exactly, the rubber's net
    force and moment on it vanish, and it turns (or moves) part of the way of the outer sleeve."""
    result = run_case(coarse, case, amplitude, 3, NewtonOptions(rtol=1e-10))
    assert result.success
    nodes = coarse.mesh.sleeves[0]
    X = coarse.mesh.mesh.p.T[nodes]
    x = X + result.path.u[nodes]
    R, t = coarse.unknowns.rigid_motion(result.path.u.ravel())[0]
    np.testing.assert_allclose(x - x.mean(axis=0), (X - X.mean(axis=0)) @ R.T, atol=1e-15)
    f = coarse.model.residual(result.path.u)[nodes]
    scale = np.abs(result.reactions[-1]).max()
    assert np.abs(f.sum(axis=0)).max() < 1e-8 * scale
    assert np.abs(np.cross(x - x.mean(axis=0), f).sum(axis=0)).max() < 1e-8 * scale
    axis = {LoadCase.TORSIONAL: 2, LoadCase.CONICAL: 0}.get(case)
    fraction = (t[0] if axis is None else Rotation.from_matrix(R).as_rotvec()[axis]) / amplitude
    assert 0.2 < fraction < 0.8, fraction


def test_reduced_tangent_is_the_derivative_of_the_reduced_residual(coarse):
    """K_yy v = d/dh r_y(advance(u, h v)) at h = 0 (central differences) to 1e-6, at the
    equilibrium of a 5 mm radial deflection; the rotation's geometric term is ≈ 6e-4 of it,
    so the match needs it. Off equilibrium the two differ by the skew term ½[M_s]× of the sleeve's net
    moment, which K_yy leaves out to stay symmetric (rigid.py)."""
    result = run_case(coarse, LoadCase.RADIAL, 0.005, 2, NewtonOptions(rtol=1e-12))
    sleeves, model, assembler = coarse.unknowns, coarse.model, coarse.assembler
    u = result.path.u.ravel()
    r = model.residual(u.reshape(-1, 3)).ravel()
    kyy, _ = sleeves.tangent(*assembler.matrices(model.stiffness(u.reshape(-1, 3))), u, r)
    v = np.random.default_rng(3).standard_normal(sleeves.n_unknowns) * 1e-3
    h = 1e-4

    def reduced(step):
        w = sleeves.advance(u, step * v)
        return sleeves.residual(w, model.residual(w.reshape(-1, 3)).ravel())

    fd = (reduced(h) - reduced(-h)) / (2 * h)
    np.testing.assert_allclose(kyy @ v, fd, rtol=0, atol=1e-6 * np.abs(fd).max())
    rotation = slice(sleeves.keep.size + 3, sleeves.keep.size + 6)
    geometric_share = np.abs((kyy @ v)[rotation] - (sleeves.basis(u).T @ assembler.matrices(
        model.stiffness(u.reshape(-1, 3)))[0] @ sleeves.basis(u) @ v)[rotation]).max()
    assert geometric_share > 1e-4 * np.abs(fd[rotation]).max()      # the term is tested


def test_mesh_layers_are_meshed_apart_with_the_sleeve_faces_as_its_node_set():
    mesh = build_mesh(CylindricalGeometry(A, B, 0.02, sleeves=(Sleeve(S_IN, S_OUT),)),
                      MeshSpec(4, 12, 2))
    r = np.hypot(*mesh.mesh.p[:2])
    np.testing.assert_allclose(np.sort(np.unique(np.round(r[mesh.sleeves[0]], 12))),
                               [S_IN, S_OUT])
    assert mesh.sleeves[0].size == 2 * 12 * 3
    # no element spans the sleeve: every element lies inside one of the two layers
    r_el = r[mesh.mesh.t]
    assert np.all((r_el.max(axis=0) <= S_IN + 1e-12) | (r_el.min(axis=0) >= S_OUT - 1e-12))


BASE = """\
name = "s"
[geometry]
kind = "{kind}"
inner_radius = 0.012
outer_radius = 0.030
{extra}
[mesh]
radial = 4
circumferential = 8
{axial}
[material]
model = "neo-hookean"
C10 = 0.5e6
D1 = 2e-9
[cases]
{case} = {{ max = 0.002, steps = 1 }}
"""


@pytest.mark.parametrize("kind, extra, expected", [
    ("cylindrical", "length = 0.02\n[[geometry.sleeve]]\ninner_radius = 0.012\nouter_radius = 0.02",
     "key 'geometry.sleeve' = [{'inner_radius': 0.012, 'outer_radius': 0.02}]: sleeve #1: "
     "inner_radius 0.012 must exceed the inner tube's radius 0.012"),
    ("cylindrical", "length = 0.02\n[[geometry.sleeve]]\ninner_radius = 0.015\nouter_radius = 0.02"
     "\n[[geometry.sleeve]]\ninner_radius = 0.019\nouter_radius = 0.025",
     "sleeve #2: inner_radius 0.019 must exceed sleeve #1's outer_radius 0.02"),
    ("cylindrical", "length = 0.02\n[[geometry.sleeve]]\ninner_radius = 0.02\nouter_radius = 0.019",
     "sleeve #1: inner_radius 0.02 must be less than its outer_radius 0.019"),
    ("spherical", "[[geometry.sleeve]]\ninner_radius = 0.015\nouter_radius = 0.02",
     "key 'geometry.sleeve'"),
])
def test_bad_sleeves_are_one_line_errors_naming_the_key(tmp_path, capsys, kind, extra, expected):
    path = tmp_path / "bad.toml"
    path.write_text(BASE.format(kind=kind, extra=extra, axial="axial = 1" if kind == "cylindrical"
                                else "", case="radial" if kind == "cylindrical" else "spherical"))
    assert main(["curves", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err and str(path) in err, err
    assert not (tmp_path / "out").exists()


SLEEVED = CylindricalGeometry(0.012, 0.030, 0.030, sleeves=(Sleeve(0.0195, 0.0215),))
TIGHT = NewtonOptions(rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("case, amplitude, names", [
    (LoadCase.RADIAL, 0.003, ("sleeve1_inner_radius", "length", "C10")),
    (LoadCase.TORSIONAL, 0.1, ("sleeve1_outer_radius", "inner_radius")),
], ids=["radial", "torsional"])
def test_sleeved_design_derivatives_match_central_differences(case, amplitude, names):
    """dF/dθ through the reduced adjoint (the sleeve's rigid motion and moment arms moving with
    its radii and the length, fecharac/rigid.py design_terms) against full FE runs at
    θ(1 ± 1e-4) at the full amplitude, on a coarse mesh (2 per layer × 12 × 2) with a tight
    Newton tolerance."""
    spec = MeshSpec(2, 12, 2)
    material = material_parameters(NEO_HOOKE)
    parameters = tuple(material[n] if n in material else geometry_parameter(SLEEVED, spec, n)
                       for n in names)
    result = run_case(BondedBushing.build(build_mesh(SLEEVED, spec), NEO_HOOKE), case,
                      amplitude, 1, TIGHT, parameters=parameters)
    for p in parameters:
        value = p.value
        runs = []
        for f in (1 + 1e-4, 1 - 1e-4):
            if p.name in material:
                geometry, law = SLEEVED, with_value(NEO_HOOKE, p.name, value * f)
            else:
                geometry, law = with_dimensions(SLEEVED, {p.name: value * f}), NEO_HOOKE
            runs.append(run_case(BondedBushing.build(build_mesh(geometry, spec), law), case,
                                 amplitude, 1, TIGHT).curve.values[-1])
        fd = (runs[0] - runs[1]) / (2e-4 * value)      # at the full amplitude (the paths may
        assert fd != 0.0                               # cut back differently on the way)
        assert result.derivatives.column(p.name)[-1] == pytest.approx(fd, rel=1e-5), p.name


def test_sleeve_radii_are_design_parameters_of_the_cli(tmp_path, capsys):
    """--derivatives takes a sleeve's radii (and lists them among the valid names)."""
    path = tmp_path / "s.toml"
    path.write_text(BASE.format(kind="cylindrical", extra="length = 0.02\n[[geometry.sleeve]]\n"
                                "inner_radius = 0.015\nouter_radius = 0.02", axial="axial = 1",
                                case="radial"))
    assert main(["curves", str(path), "--out", str(tmp_path / "bad"), "--derivatives", "sleeve1_span"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "sleeve1_inner_radius, sleeve1_outer_radius" in err, err


@pytest.mark.parametrize("amplitude", [0.0, 0.003])
def test_reduced_tangent_is_PtKP_plus_the_rotation_term_on_the_fixed_pattern(coarse, amplitude):
    """K_yy equals the dense Pᵀ K_ff P + geometric term (to round-off), always on the one
    pattern (at rest and deflected: the fast path for an equal pattern and the general one)."""
    sleeves, model, assembler = coarse.unknowns, coarse.model, coarse.assembler
    u = run_case(coarse, LoadCase.RADIAL, amplitude, 1).path.u.ravel() if amplitude else \
        np.zeros(model.n_dofs)
    r = model.residual(u.reshape(-1, 3)).ravel()
    kff, kfp = assembler.matrices(model.stiffness(u.reshape(-1, 3)))
    kyy, _ = sleeves.tangent(kff, kfp, u, r)
    P = sleeves.basis(u).toarray()
    dense = P.T @ kff.toarray() @ P
    rotation = sleeves.keep.size + 3 + np.arange(3)
    arms, _ = sleeves._arms(u)[0]
    fa = r.reshape(-1, 3)[sleeves.sleeves[0]].T @ arms
    dense[np.ix_(rotation, rotation)] += (0.5 * (fa + fa.T) - np.trace(fa) * np.eye(3)) \
        / sleeves.radii[0] ** 2
    np.testing.assert_array_equal(kyy.indptr, sleeves.pattern.indptr)
    np.testing.assert_array_equal(kyy.indices, sleeves.pattern.indices)
    np.testing.assert_allclose(kyy.toarray(), dense, rtol=0, atol=1e-13 * np.abs(dense).max())
