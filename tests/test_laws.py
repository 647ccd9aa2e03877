"""Packed laws: the same law as StiffnessLaw, entry by entry, and the calculus linking F, K, V."""

import numpy as np
import pytest

from bushride.table import StiffnessLaw
from mbsim.laws import LawDirection, LawSet


def random_law(rng, n_knots, reach, k0):
    """A law with ``n_knots`` irregular knots and genuinely cubic pieces (c3 ≠ 0)."""
    x = np.concatenate([[0.0], np.sort(rng.uniform(0.0, reach, n_knots - 2)), [reach]])
    k = k0 * rng.uniform(0.3, 3.0, n_knots)
    chord = 0.5 * (k[1:] + k[:-1]) * rng.uniform(0.8, 1.2, n_knots - 1)
    f = np.concatenate([[0.0], np.cumsum(np.diff(x) * chord)])
    return StiffnessLaw(x, f, k)


@pytest.fixture(scope="module")
def laws():
    rng = np.random.default_rng(7)
    out = [random_law(rng, int(rng.integers(2, 16)), rng.uniform(1e-3, 2e-2), 1e6)
           for _ in range(28)]
    return out + [StiffnessLaw.linear(2.5e5), StiffnessLaw.linear(40.0, reach=0.3)]


def probe_points(laws, rng):
    """Per law: zero, ± every knot, just beside knots, beyond the reach, random; as (n, m)."""
    columns = [np.zeros(len(laws)), [law.reach for law in laws], [-law.reach for law in laws],
               [law.x[1] for law in laws], [-law.x[1] * (1 + 1e-13) for law in laws],
               [law.x[-2] * (1 - 1e-13) for law in laws], [3.0 * law.reach for law in laws],
               [-1.7 * law.reach for law in laws], [1e-9 * law.reach for law in laws]]
    columns += [rng.uniform(-1.5, 1.5, len(laws)) * [law.reach for law in laws]
                for _ in range(20)]
    return np.column_stack(columns)


def test_values_equal_stiffness_law(laws):
    """force, tangent, secant to 1e-12 relative; energy to 1e-12 of the law's scale.

    StiffnessLaw.energy subtracts two antiderivative values, so its absolute error is about
    eps × V(reach); the comparison for energy is therefore relative to that scale.
    """
    packed = LawSet.from_laws(laws)
    points = probe_points(laws, np.random.default_rng(1))
    for column in points.T:
        for name in ("force", "tangent", "secant"):
            ref = np.array([getattr(law, name)(x) for law, x in zip(laws, column)])
            np.testing.assert_allclose(getattr(packed, name)(column), ref, rtol=1e-12, atol=0,
                                       err_msg=name)
        ref = np.array([law.energy(x) for law, x in zip(laws, column)])
        scale = np.array([law.energy(law.reach) for law in laws])
        np.testing.assert_array_less(np.abs(packed.energy(column) - ref), 1e-12 * scale)


def test_linear_law_is_exact_everywhere():
    k = 3.0e5
    packed = LawSet.from_laws([StiffnessLaw.linear(k)] * 4)
    x = np.array([0.0, -2e-3, 0.5, -40.0])
    np.testing.assert_allclose(packed.force(x), k * x, rtol=1e-15)
    np.testing.assert_allclose(packed.tangent(x), k, rtol=1e-15)
    np.testing.assert_allclose(packed.secant(x), k, rtol=1e-15)
    np.testing.assert_allclose(packed.energy(x), 0.5 * k * x**2, rtol=1e-15)


def test_tangent_and_energy_are_consistent_with_force(laws):
    """K = dF/dx and dV/dx = F by central differences, also across knots and the reach."""
    packed = LawSet.from_laws(laws)
    points = probe_points(laws, np.random.default_rng(2))
    reach = np.array([law.reach for law in laws])
    h = 1e-9 * reach  # small: F'' jumps at the knots
    for column in points.T:
        fd_k = (packed.force(column + h) - packed.force(column - h)) / (2 * h)
        np.testing.assert_allclose(packed.tangent(column), fd_k, rtol=1e-5)
        fd_f = (packed.energy(column + h) - packed.energy(column - h)) / (2 * h)
        f = packed.force(column)
        np.testing.assert_allclose(fd_f, f, rtol=1e-6,
                                   atol=1e-9 * np.abs(packed.force(reach)).max())


def test_odd_force_even_tangent_and_energy(laws):
    packed = LawSet.from_laws(laws)
    x = probe_points(laws, np.random.default_rng(3))[:, 9]
    np.testing.assert_array_equal(packed.force(-x), -packed.force(x))
    np.testing.assert_array_equal(packed.tangent(-x), packed.tangent(x))
    np.testing.assert_array_equal(packed.energy(-x), packed.energy(x))
    assert np.all(packed.energy(x) > 0) and np.all(packed.energy(np.zeros(len(laws))) == 0)


def test_secant_limit_at_zero(laws):
    packed = LawSet.from_laws(laws)
    k0 = np.array([law.initial_stiffness for law in laws])
    np.testing.assert_array_equal(packed.secant(np.zeros(len(laws))), k0)
    np.testing.assert_array_equal(packed.initial_stiffness, k0)
    tiny = 1e-12 * np.array([law.reach for law in laws])
    np.testing.assert_allclose(packed.secant(tiny), k0, rtol=1e-9)


def test_a_direction_packs_like_the_law_it_equals(laws):
    """A law direction equal to a law (LawDirection.of) packs to the same pieces: same force,
    tangent and energy bit for bit; and a direction of either sign is accepted."""
    x = probe_points(laws, np.random.default_rng(4))[:, 12]
    direct, as_direction = LawSet.from_laws(laws), LawSet.from_laws([LawDirection.of(law) for law in laws])
    for name in ("force", "tangent", "energy"):
        np.testing.assert_array_equal(getattr(as_direction, name)(x), getattr(direct, name)(x))
    negative = LawDirection(laws[0].x, -laws[0].f, -laws[0].k)
    np.testing.assert_array_equal(LawSet.from_laws([negative]).force(x[:1]),
                                  -LawSet.from_laws(laws[:1]).force(x[:1]))


def test_beyond_reach(laws):
    packed = LawSet.from_laws(laws)
    reach = np.array([law.reach for law in laws])
    assert not packed.beyond_reach(reach).any() and not packed.beyond_reach(-reach).any()
    assert packed.beyond_reach(-reach * (1 + 1e-12)).all()
    x = np.where(np.arange(len(laws)) % 2 == 0, 2.0, 0.5) * reach
    np.testing.assert_array_equal(packed.beyond_reach(x), np.arange(len(laws)) % 2 == 0)


def test_concatenate_equals_packing_all(laws):
    a, b = LawSet.from_laws(laws[:5]), LawSet.from_laws(laws[5:])
    joined, direct = LawSet.concatenate([a, b]), LawSet.from_laws(laws)
    x = probe_points(laws, np.random.default_rng(5))[:, 15]
    for name in ("force", "tangent", "energy", "secant"):
        np.testing.assert_array_equal(getattr(joined, name)(x), getattr(direct, name)(x))
    np.testing.assert_array_equal(joined.reach, direct.reach)


def test_empty_set_and_bad_directions_are_rejected(laws):
    with pytest.raises(ValueError, match="at least one law"):
        LawSet.from_laws([])
    with pytest.raises(ValueError, match="first knot"):
        LawDirection([0.0, 1.0], [1.0, 2.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="strictly increasing"):
        LawDirection([0.0, 0.0], [0.0, 2.0], [1.0, 1.0])
