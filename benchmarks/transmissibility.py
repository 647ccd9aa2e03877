"""Cross-check of the transmissibility (issue 12 §4) against a random-road ride.

The 90 km/h ride over ``data/roads/iso_c.toml`` (or ``--road``: an ISO 8608 profile; independent
tracks), while all four wheels are on the profile, two ways: the Welch PSD of the chassis's
vertical acceleration against the linear prediction ``(|H_left|² + |H_right|²) G_d(f/V)/V``
(:mod:`mbsim.vehicle.transmissibility`), and the acceleration itself against the linear model's
steady response to the profile's own harmonics (:func:`~mbsim.vehicle.transmissibility.
profile_response`: the same record, no statistics). Prints the ratios measured/predicted of the
mean PSD in octave bands 1–16 Hz both ways, the relative RMS difference of the second, the wall
times, and writes ``--out`` (a PNG of the spectra).

    .venv/bin/python benchmarks/transmissibility.py [--speed 90] [--road R] [--out transmissibility_check.png]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from scipy import signal

from mbsim.vehicle.data import read_vehicle
from mbsim.vehicle.iso8608 import psd
from mbsim.vehicle.ride import ride
from mbsim.vehicle.road import read_road
from mbsim.vehicle.transmissibility import profile_response, transmissibility

ROOT = Path(__file__).resolve().parents[1]


BAND = (0.5, 25.0)
"""Hz: the band of the time-domain comparison."""


def harmonic_check(car, road, speed: float, columns: dict) -> dict:
    """The ride's chassis vertical acceleration against the linear model's steady response to
    the very harmonics of the road's profile (:func:`profile_response`: same record, same
    realisation, no statistics), over the part of the ride with both axles on the class section
    and the body's start-up transient (2 s) gone, both band-limited to :data:`BAND` by an FFT
    mask. Returns the octave PSD ratios (Welch, 2 s Hann) on that window and the relative RMS
    difference."""
    prof = road.profile
    t, az = columns["time"], columns["chassis.az"]
    predicted, x = profile_response(car, "bushing", speed, prof, columns["chassis.x"],
                                    max_frequency_Hz=2.0 * BAND[1])
    keep = (x - car.wheelbase >= prof.start) & (t >= t[0] + 2.0) & (x <= prof.start + prof.length)
    dt = t[1] - t[0]

    def band_limited(signal_):
        spectrum = np.fft.rfft(signal_ - signal_.mean())
        f = np.fft.rfftfreq(signal_.size, dt)
        spectrum[(f < BAND[0]) | (f > BAND[1])] = 0.0
        return np.fft.irfft(spectrum, n=signal_.size)

    measured, model = band_limited(az[keep]), band_limited(predicted[keep])
    f, p_meas = signal.welch(az[keep], fs=1.0 / dt, window="hann", nperseg=int(2.0 / dt))
    _, p_model = signal.welch(predicted[keep], fs=1.0 / dt, window="hann", nperseg=int(2.0 / dt))
    ratios = {lo: p_meas[(f >= lo) & (f < 2 * lo)].mean() / p_model[(f >= lo) & (f < 2 * lo)].mean()
              for lo in (1.0, 2.0, 4.0, 8.0)}
    return {"ratios": ratios, "window": (t[keep][0], t[keep][-1]),
            "relative_error": float(np.sqrt(np.mean((measured - model) ** 2) / np.mean(measured ** 2)))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--speed", type=float, default=90.0, help="km/h")
    p.add_argument("--out", default="transmissibility_check.png")
    p.add_argument("--road", default=str(ROOT / "data/roads/iso_c.toml"),
                   help="a road file with an ISO 8608 profile (default: data/roads/iso_c.toml)")
    args = p.parse_args(argv)
    speed = args.speed / 3.6
    car = read_vehicle(ROOT / "data/vehicle/small_car.toml")
    road = read_road(args.road)
    start = time.perf_counter()
    res = ride(car, road, speed, "bushing")
    t_ride = time.perf_counter() - start
    prof = road.profile
    on = (prof.start + car.wheelbase) / speed, (prof.start + prof.length) / speed
    t, az = res.columns["time"], res.columns["chassis.az"]
    keep = (t >= on[0]) & (t <= on[1])
    dt = t[1] - t[0]
    freq, measured = signal.welch(az[keep], fs=1.0 / dt, window="hann", nperseg=int(2.0 / dt),
                                  detrend="constant")
    start = time.perf_counter()
    band = (freq >= 0.5) & (freq <= 25.0)
    tr = transmissibility(car, "bushing", speed, freq[band])
    t_lin = time.perf_counter() - start
    road_psd = psd(freq[band] / speed, prof.gd0, prof.waviness) / speed        # m²/Hz per track
    predicted = (np.abs(tr.response["left"]) ** 2 + np.abs(tr.response["right"]) ** 2) * road_psd
    print(f"ride {t_ride:.1f} s wall ({res.summary['t_end']:.2f} s simulated), linearisation and "
          f"response {t_lin:.1f} s; record on the profile {on[0]:.2f}-{on[1]:.2f} s")
    f = freq[band]
    for lo in (1.0, 2.0, 4.0, 8.0):
        sel = (f >= lo) & (f < 2 * lo)
        ratio = measured[band][sel].mean() / predicted[sel].mean()
        print(f"  {lo:g}-{2 * lo:g} Hz: measured/predicted PSD {ratio:.3f}")
    harmonic = harmonic_check(car, road, speed, res.columns)
    for lo in (1.0, 2.0, 4.0, 8.0):
        print(f"  {lo:g}-{2 * lo:g} Hz: same record, measured/harmonic prediction PSD "
              f"{harmonic['ratios'][lo]:.3f}")
    print(f"  time domain over {harmonic['window'][0]:.2f}-{harmonic['window'][1]:.2f} s: RMS of "
          f"(measured - harmonic prediction) / RMS measured = {harmonic['relative_error']:.3f} "
          f"(both band-limited to {BAND[0]:g}-{BAND[1]:g} Hz)")
    from matplotlib.figure import Figure
    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.subplots()
    ax.loglog(f, measured[band], label="ride over iso_c (Welch, 2 s Hann)")
    ax.loglog(f, predicted, "--", label="linear model: (|H_L|² + |H_R|²) G_d(f/V)/V")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD of chassis vertical acceleration ((m/s²)²/Hz)")
    ax.set_title(f"transmissibility against a class C random road, {args.speed:g} km/h")
    ax.grid(True, which="both", lw=0.3)
    ax.legend()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
