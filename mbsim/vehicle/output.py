"""Ride outputs: ride.csv, ride.json and the PNG plots (matplotlib, Agg), all written atomically.

Plots (SI in the data; mm, degrees and km/h only on the axes):
- ``ride.png``: chassis CoM vertical displacement from equilibrium, vertical acceleration, roll
  acceleration (paper Figs. 12–13 quantities);
- ``rb1.png``: RB1 radial, axial and angular deformation (paper Fig. 14), bushing variant only;
- overlays for several runs: ``vertical_displacement.png`` (Fig. 12), ``roll_acceleration.png``
  (Fig. 13), ``vertical_acceleration.png``.
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
from pathlib import Path

from bushride.atomic import atomic_path, write_text_atomic


def _pyplot():
    """matplotlib's pyplot on the Agg backend, imported when the first plot is made (~0.5 s)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def write_csv(path: str | os.PathLike, columns: dict) -> Path:
    """All columns (equal length) as CSV, ``%.10g``."""
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(columns)
    w.writerow(names)
    for row in zip(*(columns[n] for n in names)):
        w.writerow([f"{v:.10g}" for v in row])
    return write_text_atomic(path, buf.getvalue())


def write_json(path: str | os.PathLike, doc) -> Path:
    return write_text_atomic(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")


def _save(fig, path):
    plt = _pyplot()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def _label(summary):
    return f"{summary['joints']}, {summary['speed_kmh']:.0f} km/h"


def plot_ride(path, columns: dict, summary: dict) -> Path:
    """Chassis vertical displacement, vertical and roll acceleration against time."""
    plt = _pyplot()
    t = columns["time"]
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax[0].plot(t, 1e3 * (columns["chassis.z"] - columns["chassis.z"][0]))
    ax[0].set_ylabel("CoM vertical displacement (mm)")
    ax[1].plot(t, columns["chassis.az"])
    ax[1].set_ylabel("vertical acceleration (m/s²)")
    ax[2].plot(t, columns["chassis.roll_acc"])
    ax[2].set_ylabel("roll acceleration (rad/s²)")
    ax[2].set_xlabel("time (s)")
    fig.suptitle(f"{summary['vehicle']} on {summary['road']}: {_label(summary)}")
    fig.tight_layout()
    _save(fig, path)
    return Path(path)


def plot_rb1(path, columns: dict, summary: dict) -> Path:
    """RB1 (left and right) radial and axial deformation (mm) and misalignment (deg) — paper Fig. 14."""
    plt = _pyplot()
    import numpy as np
    t = columns["time"]
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for side in ("left", "right"):
        ax[0].plot(t, 1e3 * columns[f"RB1_{side}.radial"], label=f"RB1_{side}")
        ax[1].plot(t, 1e3 * columns[f"RB1_{side}.axial"], label=f"RB1_{side}")
        ax[2].plot(t, np.degrees(columns[f"RB1_{side}.angle"]), label=f"RB1_{side}")
    ax[0].set_ylabel("(a) radial (mm)")
    ax[1].set_ylabel("(b) axial / tangential (mm)")
    ax[2].set_ylabel("(c) angular (deg)")
    ax[2].set_xlabel("time (s)")
    ax[0].legend()
    fig.suptitle(f"RB1 deformation: {_label(summary)}")
    fig.tight_layout()
    _save(fig, path)
    return Path(path)


def plot_overlay(path, runs, column: str, ylabel: str, scale: float = 1.0, relative: bool = False) -> Path:
    """One quantity of several runs (``runs``: list of (columns, summary)) on one axis."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for cols, summ in runs:
        y = cols[column] - (cols[column][0] if relative else 0.0)
        ax.plot(cols["time"], scale * y, label=_label(summ),
                linestyle="-" if summ["joints"] == "bushing" else "--")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.legend()
    fig.tight_layout()
    _save(fig, path)
    return Path(path)
