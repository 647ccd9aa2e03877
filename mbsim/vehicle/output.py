"""Ride outputs: ride.csv, ride.json and the PNG plots (matplotlib, Agg), all written atomically.

Plots (SI in the data; mm, degrees and km/h only on the axes):
- ``ride.png``: chassis CoM vertical displacement from equilibrium, vertical acceleration, roll
  acceleration (paper Figs. 12–13 quantities);
- ``rb1.png``: RB1 radial, axial and angular deformation (paper Fig. 14), bushing variant only
  (an RB1 given a six-component table: its translations x, y, z and rotations rx, ry, rz);
- ``psd.png``: PSD of the chassis vertical acceleration, as computed and weighted with W_k
  (:mod:`mbsim.vehicle.comfort`), 0.5–25 Hz, log–log;
- overlays for several runs: ``vertical_displacement.png`` (Fig. 12), ``roll_acceleration.png``
  (Fig. 13), ``vertical_acceleration.png``, ``vertical_acceleration_psd.png``.
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
from pathlib import Path

from bushride.atomic import atomic_path, write_text_atomic

DPI = 110
"""Resolution of the PNG plots (dots per inch)."""
PNG = {"compress_level": 1}
"""PNG encoder options (Pillow): fast compression; a ride plot is ~1.2× larger than at the
default level 6 and written ~10 ms faster."""


def write_csv(path: str | os.PathLike, columns: dict) -> Path:
    """All columns (equal length) as CSV, ``%.10g``."""
    import numpy as np
    buf = _io.StringIO()
    names = list(columns)
    csv.writer(buf, lineterminator="\n").writerow(names)
    table = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    row = ",".join(["%.10g"] * len(names)) + "\n"            # one format per row
    buf.writelines(row % tuple(values) for values in table.tolist())
    return write_text_atomic(path, buf.getvalue())


def write_json(path: str | os.PathLike, doc) -> Path:
    return write_text_atomic(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")


def _figure(width: float, height: float, margins: dict):
    """An empty figure (inches) on its own Agg canvas (matplotlib's object API: no pyplot state),
    with fixed ``margins`` (figure fractions, :meth:`matplotlib.figure.Figure.subplots_adjust`)
    instead of a layout pass (``tight_layout`` measured ~40 ms a figure)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(**margins)
    return fig


STACKED = dict(left=0.11, right=0.97, bottom=0.07, top=0.94, hspace=0.12)
"""Margins of the three stacked panels of ``ride.png`` and ``rb1.png`` (8 × 8 in)."""
OVERLAY = dict(left=0.09, right=0.98, bottom=0.12, top=0.97)
"""Margins of the one-panel overlays (9 × 4.5 in)."""
PREPARED_TICKS = 12
"""Tick objects made ahead on each axis of a prepared figure (:func:`prepare_stacked`): more
than the axes' default locator places on these panels; unused ones are not drawn."""
_PREPARED: list = []
"""Empty three-panel stacked figures made ahead, each ``(figure, axes)``."""


def _new_stacked(rows: int):
    """An empty 8 × 8 in figure of ``rows`` panels sharing the time axis."""
    fig = _figure(8, 8, STACKED)
    return fig, fig.subplots(rows, 1, sharex=True)


def prepare_stacked() -> None:
    """Make one empty three-panel figure with its tick objects ahead of the data (the figure
    process calls this while the command computes, :mod:`bushride.figures`): a drawer forked
    from it takes its copy (:func:`_stacked`) instead of making the figure, which costs about
    half of drawing one, mostly matplotlib's ticks. Same pixels either way."""
    fig, ax = _new_stacked(3)
    for panel in ax:
        panel.xaxis.get_major_ticks(PREPARED_TICKS)
        panel.yaxis.get_major_ticks(PREPARED_TICKS)
    _PREPARED.append((fig, ax))


def _stacked(rows: int):
    """A prepared three-panel figure if this process has one (:func:`prepare_stacked`), else
    a new figure of ``rows`` panels."""
    if rows == 3 and _PREPARED:
        return _PREPARED.pop()
    return _new_stacked(rows)


def _save(fig, path):
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, pil_kwargs=PNG)


def _label(summary):
    return f"{summary['joints']}, {summary['speed_kmh']:.0f} km/h"


def plot_ride(path, columns: dict, summary: dict) -> Path:
    """Chassis vertical displacement, vertical and roll acceleration against time."""
    t = columns["time"]
    fig, ax = _stacked(3)
    ax[0].plot(t, 1e3 * (columns["chassis.z"] - columns["chassis.z"][0]))
    ax[0].set_ylabel("CoM vertical displacement (mm)")
    ax[1].plot(t, columns["chassis.az"])
    ax[1].set_ylabel("vertical acceleration (m/s²)")
    ax[2].plot(t, columns["chassis.roll_acc"])
    ax[2].set_ylabel("roll acceleration (rad/s²)")
    ax[2].set_xlabel("time (s)")
    fig.suptitle(f"{summary['vehicle']} on {summary['road']}: {_label(summary)}")
    _save(fig, path)
    return Path(path)


def plot_rb1(path, columns: dict, summary: dict) -> Path:
    """RB1 (left and right) radial and axial deformation (mm) and misalignment (deg) — paper Fig. 14;
    for an RB1 given a six-component table its six deformations (:func:`plot_rb1_six`)."""
    import numpy as np
    if "RB1_left.x" in columns:
        return plot_rb1_six(path, columns, summary)
    t = columns["time"]
    fig, ax = _stacked(3)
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
    _save(fig, path)
    return Path(path)


def plot_rb1_six(path, columns: dict, summary: dict) -> Path:
    """RB1 (left and right) given a six-component table: translations x, y, z (mm) and rotations
    rx, ry, rz (deg) in its bushing frame."""
    import numpy as np
    t = columns["time"]
    fig, ax = _stacked(2)
    for panel, components, scale in ((ax[0], ("x", "y", "z"), 1e3),
                                     (ax[1], ("rx", "ry", "rz"), np.degrees(1.0))):
        for side, style in (("left", "-"), ("right", "--")):
            for c in components:
                panel.plot(t, scale * columns[f"RB1_{side}.{c}"], style, label=f"RB1_{side}.{c}")
        panel.legend(ncol=2, fontsize="small")
    ax[0].set_ylabel("(a) translation x, y, z (mm)")
    ax[1].set_ylabel("(b) rotation rx, ry, rz (deg)")
    ax[1].set_xlabel("time (s)")
    fig.suptitle(f"RB1 deformation (six-component table): {_label(summary)}")
    _save(fig, path)
    return Path(path)


def plot_overlay(path, runs, column: str, ylabel: str, scale: float = 1.0, relative: bool = False) -> Path:
    """One quantity of several runs (``runs``: list of (columns, summary)) on one axis."""
    fig = _figure(9, 4.5, OVERLAY)
    ax = fig.subplots()
    for cols, summ in runs:
        y = cols[column] - (cols[column][0] if relative else 0.0)
        ax.plot(cols["time"], scale * y, label=_label(summ),
                linestyle="-" if summ["joints"] == "bushing" else "--")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.legend()
    _save(fig, path)
    return Path(path)


TITLED = dict(left=0.11, right=0.97, bottom=0.11, top=0.92)
"""Margins of the one-panel ``psd.png`` with its title (8 × 5 in)."""
PSD_BAND = (0.5, 25.0)
"""Hz: the frequency axis of the PSD plots."""


def psd_columns(frequency, psd) -> dict:
    """The psd.csv columns: frequency (Hz), PSD of ``chassis.az`` and its W_k-weighted PSD
    (m²/s⁴/Hz)."""
    import numpy as np
    from bushride.comfort import wk_weighting
    f = np.asarray(frequency, dtype=float)
    return {"frequency_Hz": f, "chassis.az_psd": np.asarray(psd, dtype=float),
            "chassis.az_weighted_psd": wk_weighting(f) ** 2 * np.asarray(psd, dtype=float)}


def _psd_axes(ax, empty: bool):
    if empty:                         # a record too short to have a spectrum in the band
        ax.text(0.5, 0.5, "no spectrum in the band: record too short", ha="center",
                transform=ax.transAxes)
    else:
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(*PSD_BAND)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("PSD of vertical acceleration ((m/s²)²/Hz)")
    ax.grid(True, which="both", alpha=0.3)


def _in_band(columns):
    f = columns["frequency_Hz"]
    return (f >= PSD_BAND[0]) & (f <= PSD_BAND[1])


def _awz(summary) -> str:
    z = summary["comfort"]["z"]
    return "" if z is None else f"; a_wz = {z['a_w_mps2']:.3f} m/s²"


def plot_psd(path, columns: dict, summary: dict) -> Path:
    """PSD of the chassis vertical acceleration (``psd_columns``), unweighted and W_k-weighted."""
    fig = _figure(8, 5, TITLED)
    ax = fig.subplots()
    sel = _in_band(columns)
    f = columns["frequency_Hz"][sel]
    ax.plot(f, columns["chassis.az_psd"][sel], label="chassis CoM, unweighted")
    ax.plot(f, columns["chassis.az_weighted_psd"][sel], label="W_k weighted (ISO 2631-1)")
    _psd_axes(ax, not sel.any())
    ax.set_title(f"{summary['vehicle']} on {summary['road']}: {_label(summary)}"
                 f"{_awz(summary)}")
    ax.legend()
    _save(fig, path)
    return Path(path)


def write_psd(folder, columns: dict, summary: dict) -> Path:
    """``psd.csv`` (:func:`psd_columns` of the Welch PSD of ``columns["chassis.az"]``,
    :func:`mbsim.vehicle.comfort.acceleration_psd`) and ``psd.png`` of one ride, atomically
    (run by the figure process, which has SciPy's signal module loaded)."""
    from mbsim.vehicle.comfort import acceleration_psd
    folder = Path(folder)
    spectrum = psd_columns(*acceleration_psd(columns))
    write_csv(folder / "psd.csv", spectrum)
    return plot_psd(folder / "psd.png", spectrum, summary)


def plot_psd_overlay(path, runs) -> Path:
    """The vertical-acceleration PSD of several runs (``runs``: list of (ride columns with
    ``time`` and ``chassis.az``, summary))."""
    from mbsim.vehicle.comfort import acceleration_psd
    fig = _figure(9, 4.5, OVERLAY)
    ax = fig.subplots()
    empty = True
    for ride_columns, summ in runs:
        cols = psd_columns(*acceleration_psd(ride_columns))
        sel = _in_band(cols)
        empty = empty and not sel.any()
        ax.plot(cols["frequency_Hz"][sel], cols["chassis.az_psd"][sel],
                label=f"{_label(summ)}{_awz(summ)}",
                linestyle="-" if summ["joints"] == "bushing" else "--")
    _psd_axes(ax, empty)
    ax.legend()
    _save(fig, path)
    return Path(path)
