"""ISO 8608 random profiles: spectrum against the class (statistical scatter of the estimator),
RMS, reproducibility, coherence, and the road kernel's evaluation of the sampled profile. Bad
profile tables: the corpus in test_vehicle_inputs.py."""

import numpy as np
import pytest
from scipy import integrate, signal, stats
from scipy.interpolate import CubicHermiteSpline

from mbsim.vehicle.iso8608 import (CLASS_GD0, Coherence, RandomProfile, band_variance,
                                   isotropic_coherence, phase_spread, psd)
from mbsim.vehicle.road import Bump, Road, read_road

DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / "data" / "roads"


def _profile(**kw):
    args = dict(gd0=CLASS_GD0["C"], waviness=2.0, start=6.0, length=1000.0, resolution=0.05,
                taper=5.0, seed=7, tracks=(0.74, -0.74), coherence=Coherence.INDEPENDENT)
    return RandomProfile(**{**args, **kw})


def test_class_values_are_geometric_means_of_bands_four_times_apart():
    # band limits of class A: 8e-6 ... 32e-6 m³; each class 4x the one before
    assert CLASS_GD0["A"] == pytest.approx(np.sqrt(8e-6 * 32e-6), rel=1e-12)
    letters = "ABCDEFGH"
    assert all(CLASS_GD0[b] == pytest.approx(4 * CLASS_GD0[a], rel=1e-12)
               for a, b in zip(letters, letters[1:]))
    assert CLASS_GD0["C"] == pytest.approx(256e-6, rel=1e-12)


@pytest.mark.parametrize("w", [1.0, 2.0, 2.5])
def test_band_variance_is_the_integral_of_the_psd(w):
    exact, _ = integrate.quad(psd, 0.01, 5.0, args=(1e-4, w), limit=200)
    assert band_variance(0.01, 5.0, 1e-4, w) == pytest.approx(exact, rel=1e-10)


def test_welch_psd_matches_the_class_within_the_estimators_scatter():
    """Welch (Hann, 50 % overlap, K segments of 100 m) in octave groups over 0.05–8 cycles/m.

    Each Welch ordinate of a Gaussian process is G·χ²_ν/ν with ν ≈ 2K/(1 + 2ρ²), ρ = 0.167 the
    correlation of half-overlapping Hann segments (Welch 1967); an octave group of m bins has
    ~m/1.5 independent ordinates (the Hann window's noise bandwidth is 1.5 bins), so its mean
    ratio P/G lies within the χ² quantiles of ν m/1.5 degrees of freedom (two-sided 1e-4 per
    group). Deterministic amplitudes scatter less than that bound: it is conservative."""
    p = _profile(length=1000.0, resolution=0.05)
    z = p.tracks_samples
    seg = 2000
    n, pxx = signal.welch(z, fs=1.0 / p.resolution, window="hann", nperseg=seg, axis=1)
    k_seg = (z.shape[1] - seg) // (seg // 2) + 1
    nu = 2 * k_seg / (1 + 2 * 0.167 ** 2)
    edges = 0.05 * 2.0 ** np.arange(8)                     # 0.05 ... 6.4, last group to 8
    edges = np.append(edges, 8.0)
    for lo, hi in zip(edges, edges[1:]):
        sel = (n >= lo) & (n < hi)
        dof = nu * sel.sum() / 1.5
        low, high = stats.chi2.ppf([0.5e-4, 1 - 0.5e-4], dof) / dof
        for track in range(2):
            ratio = np.mean(pxx[track, sel] / psd(n[sel], p.gd0, p.waviness))
            assert low < ratio < high, (lo, hi, track, ratio, low, high)


def test_each_harmonic_carries_its_bins_variance():
    """Full-record periodogram (exact for a periodic record): the power of harmonic k times Δn
    equals ∫ G_d over its bin, and tends to G_d(n_k) Δn away from the lowest bins."""
    p = _profile(length=200.0, resolution=0.05)
    n, pxx = signal.periodogram(p.tracks_samples, fs=1.0 / p.resolution, window="boxcar",
                                detrend=False, axis=1)
    dn = 1.0 / p.length
    k = np.arange(1, p.n_samples // 2)
    expected = band_variance(n[k] - dn / 2, n[k] + dn / 2, p.gd0, p.waviness) / dn
    assert np.allclose(pxx[:, k], expected, rtol=1e-9, atol=0)
    high = n[k] > 0.1
    assert np.allclose(expected[high], psd(n[k][high], p.gd0, p.waviness), rtol=0.02)


def test_rms_is_the_class_value_over_the_band():
    """Deterministic amplitudes: the RMS is the class's √∫G_d dn over the band exactly (to
    rounding), for every seed; this checks the generator, not a statistic."""
    p = _profile(length=200.0, resolution=0.05)
    lo, hi = p.band
    assert (lo, hi) == pytest.approx((1 / 400.0, 1 / 0.1 - 1 / 400.0))
    exact = np.sqrt(integrate.quad(psd, lo, hi, args=(p.gd0, p.waviness), limit=500,
                                   points=[0.01, 0.1, 1.0])[0])
    for seed in (1, 2, 3):
        z = _profile(length=200.0, resolution=0.05, seed=seed).tracks_samples
        assert np.sqrt(np.mean(z ** 2, axis=1)) == pytest.approx([exact, exact], rel=1e-6)
        assert np.abs(z.mean(axis=1)).max() < 1e-12


def test_fft_generation_equals_the_harmonic_sum():
    p = _profile(length=20.0, resolution=0.05)
    n, a = p.amplitudes()
    phi = p.phases()
    x = np.arange(p.n_samples) * p.resolution
    direct = (a[None, :, None] * np.cos(2 * np.pi * n[None, :, None] * x + phi[:, :, None])).sum(1)
    assert np.allclose(p.tracks_samples, direct, rtol=0, atol=1e-14)


def test_same_seed_same_profile_other_seed_other_profile():
    a, b = _profile(length=200.0).tracks_samples, _profile(length=200.0).tracks_samples
    assert np.array_equal(a, b)
    c = _profile(length=200.0, seed=8).tracks_samples
    assert np.abs(a - c).max() > 1e-3


def test_coherence():
    """Identical: one profile on both tracks (the independent left track). Independent: the
    tracks' Fourier phases differ by uniformly distributed angles (Rayleigh test, p < 1e-4)."""
    ind = _profile(length=200.0).tracks_samples
    same = _profile(length=200.0, coherence=Coherence.IDENTICAL).tracks_samples
    assert np.array_equal(same[0], same[1]) and np.array_equal(same[0], ind[0])
    spec = np.fft.rfft(ind, axis=1)[:, 1:-1]
    unit = np.exp(1j * (np.angle(spec[0]) - np.angle(spec[1])))
    resultant = np.abs(unit.mean())
    assert resultant < np.sqrt(-np.log(1e-4) / unit.size)       # Rayleigh: P(R > r) ≈ e^{−K r²}
    angles = np.angle(np.fft.rfft(same, axis=1)[:, 1:-1])
    assert np.abs(np.exp(1j * (angles[0] - angles[1])).mean()) == pytest.approx(1.0)


def _class_spectra_and_turns(p, z):
    """Assert that both tracks' periodograms are their bins' ∫G_d exactly; return the harmonics'
    spatial frequencies n_k (cycles/m) and the right track's phase turns δ_k (rad)."""
    n, pxx = signal.periodogram(z, fs=1.0 / p.resolution, window="boxcar", detrend=False, axis=1)
    dn, k = 1.0 / p.length, np.arange(1, p.n_samples // 2)
    expected = band_variance(n[k] - dn / 2, n[k] + dn / 2, p.gd0, p.waviness) / dn
    assert np.allclose(pxx[:, k], expected, rtol=1e-9, atol=0)
    spec = np.fft.rfft(z, axis=1)[:, 1:-1]
    return n[k], np.angle(spec[1] * np.conj(spec[0]))


@pytest.mark.parametrize("rho", [0.3, 0.8])
def test_correlated_tracks_keep_the_class_spectrum_and_have_coherence_rho(rho):
    """Correlated: the right track's phases are the left's turned by δ_k uniform in [−a, a]
    with sin(a)/a = ρ. Each track's periodogram is still its bins' ∫G_d exactly; the mean of
    cos δ_k over the K harmonics is ρ within 4 standard errors, and of sin δ_k 0; ρ = 1 is the
    identical profile."""
    p = _profile(length=200.0, coherence=Coherence.CORRELATED, correlation=rho)
    a = phase_spread(rho)
    assert np.sinc(a / np.pi) == pytest.approx(rho, abs=1e-14)
    z = p.tracks_samples
    n, turn = _class_spectra_and_turns(p, z)
    assert np.abs(turn).max() <= a + 1e-9
    var_cos = 0.5 * (1.0 + np.sin(2 * a) / (2 * a)) - rho ** 2
    stderr = np.sqrt(var_cos / turn.size)
    assert abs(np.cos(turn).mean() - rho) < 4 * stderr
    assert abs(np.sin(turn).mean()) < 4 * np.sqrt((0.5 - 0.5 * np.sin(2 * a) / (2 * a)) / turn.size)
    one = _profile(length=200.0, coherence=Coherence.CORRELATED, correlation=1.0).tracks_samples
    assert np.allclose(one[0], one[1], rtol=0, atol=1e-15) and np.array_equal(one[0], z[0])
    assert phase_spread(0.0) == pytest.approx(np.pi)



@pytest.mark.parametrize("w", [1.0, 2.0, 2.7, 4.0])
def test_isotropic_coherence_is_the_ratio_of_the_surfaces_line_integrals(w):
    """γ(n) = ∫ S(√(n²+m²)) cos(2πmB) dm / ∫ S(√(n²+m²)) dm with S(κ) = κ^−(w+1), by quadrature
    (Fourier-weighted QUADPACK, in u = m/n), against the Bessel closed form; and its two
    elementary cases."""
    spacing = 1.48

    def ratio(n):
        s = lambda u: (1.0 + u * u) ** (-(w + 1) / 2)
        cross, _ = integrate.quad(s, 0.0, np.inf, weight="cos", wvar=2 * np.pi * n * spacing)
        auto, _ = integrate.quad(s, 0.0, np.inf)
        return cross / auto

    n = np.array([0.01, 0.05, 0.1, 0.3, 0.6])
    assert np.allclose(isotropic_coherence(n, spacing, w), [ratio(v) for v in n], rtol=1e-6,
                       atol=1e-9)
    x = 2 * np.pi * n * spacing
    if w == 1.0:
        assert np.allclose(isotropic_coherence(n, spacing, w), np.exp(-x), rtol=1e-12)
    if w == 2.0:
        from scipy.special import k1
        assert np.allclose(isotropic_coherence(n, spacing, w), x * k1(x), rtol=1e-12)


def test_isotropic_tracks_keep_the_class_spectrum_and_have_the_isotropic_coherence():
    """Isotropic: harmonic k's phase turn is uniform in [−a_k, a_k] with sin(a_k)/a_k = γ(n_k).
    Each track's periodogram is its bins' ∫G_d exactly; Σ_k (cos δ_k − γ_k) is 0 within 4 standard
    errors (its variance Σ var cos δ_k); the turns stay within their spreads; and the band-averaged
    coherence estimate follows γ: above 0.9 in the first harmonics, below 0.05 beyond 1 cycle/m."""
    p = _profile(length=400.0, coherence=Coherence.ISOTROPIC)
    z = p.tracks_samples
    n, turn = _class_spectra_and_turns(p, z)
    gamma = isotropic_coherence(n, 1.48, 2.0)
    a = phase_spread(gamma)
    assert np.sinc(a / np.pi) == pytest.approx(gamma, abs=1e-12)
    assert np.all(np.abs(turn) <= a + 1e-9)
    var_cos = 0.5 * (1.0 + np.sinc(2 * a / np.pi)) - gamma ** 2
    assert abs(np.sum(np.cos(turn) - gamma)) < 4 * np.sqrt(var_cos.sum())
    assert np.cos(turn[:8]).mean() > 0.9
    beyond = n > 1.0
    assert abs(np.exp(1j * turn[beyond]).mean()) < 0.05

def _road(profile, bumps=()):
    return Road(name="t", length=2000.0, settling_distance=0.0, lateral_ramp=0.1, bumps=bumps,
                profile=profile)


def test_kernel_is_the_cubic_hermite_interpolant_of_the_samples():
    p = _profile(length=40.0, resolution=0.05, taper=2.0)
    road = _road(p)
    x_first, samples = p.road_samples()
    xs = x_first + p.resolution * np.arange(samples.shape[1])
    rng = np.random.default_rng(3)
    x = rng.uniform(x_first - 1.0, xs[-1] + 1.0, 2000)
    for t, y in enumerate(p.tracks):
        padded = np.pad(samples[t], 1)
        slopes = (padded[2:] - padded[:-2]) / (2 * p.resolution)
        spline = CubicHermiteSpline(xs, samples[t], slopes, extrapolate=False)
        inside = (x >= xs[0]) & (x <= xs[-1])
        want = np.where(inside, spline(x), 0.0)
        want_dx = np.where(inside, spline(x, 1), 0.0)
        z, zx, _ = road.height_and_gradient(x, np.full_like(x, y))
        assert np.allclose(z, np.nan_to_num(want), rtol=0, atol=1e-15)
        assert np.allclose(zx, np.nan_to_num(want_dx), rtol=0, atol=1e-12)
        assert np.allclose(road.height(xs, np.full_like(xs, y)), samples[t], rtol=0, atol=1e-14)  # x rounding


def test_surface_across_the_road_and_its_gradient():
    p = _profile(length=40.0, resolution=0.05, taper=2.0)
    road = _road(p)
    rng = np.random.default_rng(4)
    x = rng.uniform(3.0, 50.0, 500)
    left, right = road.height(x, np.full_like(x, 0.74)), road.height(x, np.full_like(x, -0.74))
    assert np.allclose(road.height(x, np.zeros_like(x)), 0.5 * (left + right), atol=1e-15)
    beyond = road.height(x, np.full_like(x, 5.0))
    assert np.allclose(beyond, left + 0.5 * 0.1 / 1.48 * (left - right), atol=1e-15)   # F(1) = ½
    y = rng.uniform(-1.2, 1.2, 500)
    h = 1e-6
    _, zx, zy = road.height_and_gradient(x, y)
    assert np.allclose(zx, (road.height(x + h, y) - road.height(x - h, y)) / (2 * h), atol=1e-6)
    assert np.allclose(zy, (road.height(x, y + h) - road.height(x, y - h)) / (2 * h), atol=1e-7)


def test_profile_fades_in_and_out_and_adds_to_bumps():
    p = _profile(length=40.0, resolution=0.05, taper=2.0)
    x = np.linspace(0.0, 60.0, 6001)
    y = np.full_like(x, 0.74)
    z = _road(p).height(x, y)
    first = p.road_samples()[0]
    assert first == pytest.approx(p.start - p.taper - p.resolution)
    assert np.all(z[x <= first] == 0.0) and np.all(z[x >= p.end] == 0.0)
    fading = (x < p.start - p.taper) | (x > p.end - p.resolution)       # the one-step tails
    assert np.abs(z[fading]).max() < 1e-5
    section = (np.arange(p.n_samples) * p.resolution + p.start)
    assert np.allclose(_road(p).height(section, np.full_like(section, 0.74)), p.tracks_samples[0],
                       rtol=0, atol=1e-15)
    bump = (Bump(x_start=20.0, length=1.0, height=0.05, y_min=0.2, y_max=1.5),)
    both = _road(p, bump).height_and_gradient(x, y)
    alone = _road(None, bump).height_and_gradient(x, y)
    for a, b, c in zip(both, alone, _road(p).height_and_gradient(x, y)):
        assert np.allclose(a, b + c, rtol=0, atol=1e-15)


def test_shipped_iso_c_road():
    road = read_road(DATA / "iso_c.toml")
    p = road.profile
    assert p.label == "C" and p.gd0 == CLASS_GD0["C"] and p.coherence is Coherence.INDEPENDENT
    assert (p.start, p.length, p.resolution) == (6.0, 200.0, 0.05)
    assert road.last_feature_end == pytest.approx(211.05)
    assert road.profile_samples.shape == (2, p.n_samples + 2 * 100 + 3 + 2)    # + the pads
    assert np.sqrt(np.mean(p.tracks_samples ** 2)) == pytest.approx(np.sqrt(p.variance()), rel=1e-9)
