"""ISO 8608 random road profiles: the class spectra and the two wheel-track profiles of a road.

Spectrum
--------
ISO 8608 reports a road's longitudinal profile ``z(x)`` by its one-sided displacement power
spectral density over spatial frequency ``n`` (cycles/m), fitted by a power law

    G_d(n) = G_d(n₀) (n/n₀)^(−w)    (m³),    n₀ = 0.1 cycles/m,

with the waviness ``w`` (2 for the classes). The classes A–H are bands of ``G_d(n₀)``, each four
times as high as the one before; a class here means the geometric mean of its band,
``G_d(n₀) = 16·10⁻⁶ m³ × 4^k`` for the k-th letter (A 16·10⁻⁶, B 64·10⁻⁶, C 256·10⁻⁶, … H
262144·10⁻⁶ m³; :data:`CLASS_GD0`). Its variance over a band ``[n_a, n_b]`` is

    ∫ G_d dn = G_d(n₀) n₀^w (n_a^(1−w) − n_b^(1−w))/(w − 1)     (w ≠ 1; G_d(n₀) n₀ ln(n_b/n_a) at w = 1).

Generation (one track)
----------------------
``N = L/Δ`` samples ``x_j = jΔ`` of length ``L`` at resolution ``Δ``; harmonics ``k = 1 … N/2 − 1``
at ``n_k = k Δn``, ``Δn = 1/L``, each standing for its bin ``[n_k − Δn/2, n_k + Δn/2]``:

    z(x) = Σ_k a_k cos(2π n_k x + φ_k),     a_k = √(2 ∫_bin G_d dn),

with *deterministic* amplitudes and phases ``φ_k`` uniform in ``[0, 2π)``. The profile's variance
is ``Σ a_k²/2``, i.e. exactly the class's ``∫ G_d dn`` over the band

    n_lo = 1/(2L)  …  n_hi = (N − 1)/(2L) = 1/(2Δ) − 1/(2L)     (cycles/m),

the spatial frequencies the length and the resolution resolve (DC and the Nyquist frequency carry
nothing: a harmonic at Nyquist would have no free phase). Why deterministic amplitudes: with
random (Rayleigh) ones the profile is a Gaussian process, but for ``w = 2`` the first few
harmonics carry most of the variance, so the RMS of one realisation scatters by tens of per cent
between seeds; with deterministic ones every seed has the class's RMS and its spectrum at every
harmonic, only the phases are random. The profile is
periodic with period ``L``. It is evaluated by one inverse real FFT (``numpy.fft.irfft``), equal
to the harmonic sum to rounding (tested).

Reproducibility: the phases are one draw of shape ``(2, K)`` from
``numpy.random.Generator(numpy.random.PCG64(seed))`` (``uniform(0, 2π)``); PCG64 is a specified
algorithm, so the phases are the same on every machine, and the profile is a fixed function of
them (machines may differ in the FFT's last bits, ~1e-18 m; same machine: bitwise). Coherence of the two tracks: ``"independent"``: the left track takes row 0 of the draw and
the right track row 1; ``"identical"``: both take row 0 (so the left track is the same as for
``"independent"`` with that seed); ``"correlated"`` with a correlation ``ρ`` in [0, 1]: the
right track's phases are the left's turned by ``δ_k = a (u_k/π − 1)``, ``u_k`` row 1 of the draw
(``δ_k`` uniform in ``[−a, a)``), with ``sin(a)/a = ρ`` (:func:`phase_spread`). Each track keeps
the class's spectrum exactly, and the expected cross-spectrum is ``ρ G_d(n)`` at every ``n``
(``E cos δ = ρ``, ``E sin δ = 0``): the tracks' correlation coefficient and their coherence
``|G_LR|/G_d`` are ``ρ`` on average, as for two profiles mixed as ``ρ z₁ + √(1 − ρ²) z₂`` (the
``correlation_rl`` of the TeimOrbit/COSIN ``stochastic_uneven`` road type), whose single
realisations would not keep the deterministic amplitudes. ``ρ = 1`` is ``"identical"``; ``ρ = 0``
spreads the turn over the whole circle, independent tracks in distribution (not the same draw
as ``"independent"``). This coherence does not fall with spatial frequency.

``"isotropic"``: the coherence of a homogeneous, isotropic surface (Dodds & Robson, "The
description of road surface roughness", J. Sound Vib. 31 (1973) 175–183), which falls with
spatial frequency as measured roads' does. Its two-dimensional spectrum depends on the
wavenumber's magnitude alone; for the class's line spectrum ``G_d ∝ n^(−w)`` it is
``S(κ) ∝ κ^(−(w+1))``, and the cross-spectrum of two parallel tracks a distance ``B`` apart is the
line integral ``∫ S(√(n² + m²)) cos(2π m B) dm``. Divided by the auto-spectrum (``B = 0``), with
Basset's integral for ``K_ν`` (Abramowitz & Stegun 9.6.25), the coherence is real and

    γ(n) = 2 (x/2)^ν K_ν(x) / Γ(ν),    x = 2π n B,  ν = w/2     (:func:`isotropic_coherence`),

``γ = x K₁(x)`` for ``w = 2`` and ``e^(−x)`` for ``w = 1``; ``γ → 1`` as ``n → 0``. The right
track's phases are the left's turned by ``δ_k`` uniform in ``[−a_k, a_k)`` with
``sin(a_k)/a_k = γ(n_k)``, harmonic by harmonic (the ``"correlated"`` construction with a
correlation that depends on ``n``), so each track keeps the class spectrum and the expected
cross-spectrum is ``γ(n) G_d(n)``. For the default tracks (``B`` = 1.48 m) and ``w = 2``,
``γ`` = 0.63 at 0.1 cycles/m, 0.14 at 0.3 and 3.6·10⁻⁴ at 1 cycle/m.

Lengths in m, spatial frequencies in cycles/m, PSD in m³ (m² per cycle/m).
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass

import numpy as np

N0 = 0.1
"""cycles/m: the reference spatial frequency of ISO 8608."""
CLASS_GD0 = {letter: 16e-6 * 4.0 ** k for k, letter in enumerate("ABCDEFGH")}
"""``G_d(n₀)`` (m³) of the classes: the geometric mean of each class's band."""


class Coherence(enum.Enum):
    """How the two wheel-track profiles relate (module docstring)."""

    INDEPENDENT = "independent"
    IDENTICAL = "identical"
    CORRELATED = "correlated"
    ISOTROPIC = "isotropic"


def phase_spread(correlation):
    """Half-width ``a`` (rad, in [0, π]) of the uniform phase turn with ``E cos δ = sin(a)/a =
    correlation`` (``correlation`` in [0, 1], a number or an array; bisection to round-off,
    ``sin(a)/a`` decreasing)."""
    target = np.asarray(correlation, dtype=float)
    lo, hi = np.zeros_like(target), np.full_like(target, np.pi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        above = np.sinc(mid / np.pi) > target
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    spread = 0.5 * (lo + hi)
    return float(spread) if spread.ndim == 0 else spread


def isotropic_coherence(n, spacing: float, waviness: float) -> np.ndarray:
    """Coherence ``γ(n) = 2 (x/2)^ν K_ν(x)/Γ(ν)``, ``x = 2π n B``, ``ν = w/2`` (–) of two parallel
    tracks ``spacing = B`` (m) apart on an isotropic surface whose line spectrum has waviness
    ``w``, at spatial frequencies ``n`` (cycles/m, > 0) (module docstring)."""
    from scipy.special import gamma, kv

    nu = 0.5 * waviness
    x = 2.0 * np.pi * np.asarray(n, dtype=float) * spacing
    return 2.0 * (0.5 * x) ** nu * kv(nu, x) / gamma(nu)


def psd(n, gd0: float, waviness: float) -> np.ndarray:
    """``G_d(n) = G_d(n₀)(n/n₀)^(−w)`` (m³) at spatial frequencies ``n`` (cycles/m, > 0)."""
    return gd0 * (np.asarray(n, dtype=float) / N0) ** (-waviness)


def band_variance(n_a, n_b, gd0: float, waviness: float) -> np.ndarray:
    """``∫_{n_a}^{n_b} G_d dn`` (m²) in closed form (module docstring), elementwise."""
    n_a, n_b = np.asarray(n_a, dtype=float), np.asarray(n_b, dtype=float)
    scale = gd0 * N0 ** waviness
    if waviness == 1.0:
        return scale * np.log(n_b / n_a)
    e = 1.0 - waviness
    return scale * (n_b ** e - n_a ** e) / e


@dataclass(frozen=True)
class RandomProfile:
    """An ISO 8608 profile on two wheel tracks, placed on the road (m, road frame: x forward,
    y left).

    The class section covers ``start ≤ x ≤ start + length``; the periodic profile continues over
    ``taper`` m on either side, faded in and out with a half-cosine, so the road is flat up to
    ``start − taper`` and beyond ``start + length + taper`` (:meth:`road_samples`).

    Parameters
    ----------
    gd0 : ``G_d(n₀)`` (m³).
    waviness : ``w`` (–).
    start, length, resolution, taper : m; ``length`` and ``taper`` are whole multiples of
        ``resolution`` (the file's checks, :mod:`mbsim.vehicle.schema`).
    seed : PCG64 seed of the phases.
    tracks : ``(y_left, y_right)``, lateral positions of the two tracks (m), ``y_left > y_right``.
    coherence : :class:`Coherence`.
    label : class letter, or ``""`` for a profile given by ``gd0``.
    correlation : ``ρ`` of ``Coherence.CORRELATED`` (–, in [0, 1]).
    """

    gd0: float
    waviness: float
    start: float
    length: float
    resolution: float
    taper: float
    seed: int
    tracks: tuple[float, float]
    coherence: Coherence
    label: str = ""
    correlation: float = 0.0

    @property
    def n_samples(self) -> int:
        """``N = L/Δ``."""
        return int(round(self.length / self.resolution))

    @property
    def band(self) -> tuple[float, float]:
        """``(n_lo, n_hi)`` (cycles/m): the band the harmonics cover (module docstring)."""
        return 0.5 / self.length, (self.n_samples - 1) * 0.5 / self.length

    @property
    def end(self) -> float:
        """x of the last sample (m): the road is flat beyond (:meth:`road_samples`)."""
        return self.start + self.length + self.taper + self.resolution

    def variance(self) -> float:
        """The class's ``∫ G_d dn`` over :attr:`band` (m²): the variance of each track."""
        return float(band_variance(*self.band, self.gd0, self.waviness))

    def amplitudes(self) -> tuple[np.ndarray, np.ndarray]:
        """Spatial frequencies ``n_k`` (cycles/m) and amplitudes ``a_k`` (m), k = 1 … N/2 − 1."""
        k = np.arange(1, (self.n_samples + 1) // 2)
        dn = 1.0 / self.length
        n = k * dn
        return n, np.sqrt(2.0 * band_variance(n - 0.5 * dn, n + 0.5 * dn, self.gd0, self.waviness))

    def phases(self) -> np.ndarray:
        """``(2, K)`` phases (rad) of the left and right track (module docstring)."""
        n_harm = self.amplitudes()[0].size
        draw = np.random.Generator(np.random.PCG64(self.seed)).uniform(0.0, 2.0 * np.pi,
                                                                       size=(2, n_harm))
        if self.coherence is Coherence.IDENTICAL:
            return draw[[0, 0]]
        if self.coherence is Coherence.INDEPENDENT:
            return draw
        turn = phase_spread(self.track_coherence()) * (draw[1] / np.pi - 1.0)
        return np.stack([draw[0], draw[0] + turn])

    def track_coherence(self) -> np.ndarray | float:
        """The tracks' expected coherence at every harmonic ``n_k`` (–): ``correlation`` for
        ``"correlated"``, ``γ(n_k)`` (:func:`isotropic_coherence`) for ``"isotropic"``."""
        if self.coherence is Coherence.ISOTROPIC:
            return isotropic_coherence(self.amplitudes()[0], self.tracks[0] - self.tracks[1],
                                       self.waviness)
        return self.correlation

    @functools.cached_property
    def tracks_samples(self) -> np.ndarray:
        """``(2, N)`` periodic profiles (m) of the left and right track at ``x_j = jΔ`` from the
        start of the class section (generated once per object)."""
        n, a = self.amplitudes()
        spectrum = np.zeros((2, self.n_samples // 2 + 1), dtype=complex)
        spectrum[:, 1:1 + n.size] = 0.5 * self.n_samples * a * np.exp(1j * self.phases())
        return np.fft.irfft(spectrum, n=self.n_samples, axis=1)

    def road_samples(self) -> tuple[float, np.ndarray]:
        """The profile as the road kernel reads it: ``(x_first, z)`` with ``z`` (2, M) the
        left/right heights (m) at ``x_first + jΔ``, ``x_first = start − taper − Δ``.

        ``z = h(x) · z_track(x − start)`` (the track periodic beyond its length) with the fade
        ``h = 1`` on the class section, ``½(1 − cos(π s/taper))`` at distance ``taper − s``
        outside it (``0 ≤ s ≤ taper``), 0 beyond; the first and last samples are 0 (with a
        taper, the first two and last two). The interpolated surface (:mod:`mbsim.vehicle.road`)
        is zero before the first sample and beyond the last (:attr:`end`); within one step
        inside them the interpolant's end slopes leave heights of order
        ``(πΔ/2 taper)² |z|``, ~1e-6 m."""
        d = self.resolution
        m = int(round(self.taper / d))
        j = np.arange(-m - 1, self.n_samples + m + 2)
        outside = np.maximum(np.maximum(-j, j - self.n_samples), 0) * d   # m beyond the section
        fade = np.where(outside == 0.0, 1.0, 0.0)
        if m:
            fade = np.where(outside <= self.taper,
                            0.5 * (1.0 + np.cos(np.pi * outside / self.taper)), 0.0)
        fade[[0, -1]] = 0.0
        z = self.tracks_samples[:, j % self.n_samples] * fade
        return self.start - (m + 1) * d, np.ascontiguousarray(z)

