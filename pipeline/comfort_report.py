"""The report's part on the comfort study (``[comfort]``): ``comfort/comfort.csv`` (ISO 2631-1
values per ride), ``comfort/sensitivities.csv`` (∂a_wz, ∂a_wy, ∂VDV_z per design variable and
speed, beside the bump study's ∂a_wz), ``comfort/comfort.json`` (both, with the road), the
figure ``comfort/comfort.png`` (a_wz and a_wy against speed; the elasticities ∂ln a_wz/∂ln p over
the comfort road and over the bumps as bars), the ride figures of every comfort ride, and the
blocks of the section "Comfort over the ISO road". Every file SI and written atomically; km/h
only in text, labels and folder names.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from bushride.atomic import write_text_atomic
from mbsim.vehicle.road import read_road
from pipeline.analysis import kind
from pipeline.comfort_study import UNITS, BumpComfort, ComfortRide
from pipeline.config import PipelineConfig
from pipeline.document import Heading, Image, Paragraph, Table, copy_file, save_figure

def road_description(path: Path) -> tuple[str, str, dict]:
    """The section's title (over the ISO road, or over the named road if it has no random
    profile), a sentence on the comfort road, and its facts (name, ISO class or G_d(n₀),
    lengths in m)."""
    road = read_road(path)
    facts = {"file": str(path), "name": road.name}
    p = road.profile
    if p is None:
        return f"Comfort over the road {road.name}", f"the road {road.name} ({path.name})", facts
    facts.update(iso8608_class=p.label or None, gd0_m3=p.gd0, waviness=p.waviness,
                 profile_length_m=p.length, seed=p.seed, coherence=p.coherence.value)
    grade = f"class {p.label}" if p.label else f"G_d(n₀) = {p.gd0:.3g} m³"
    return ("Comfort over the ISO road",
            f"the ISO 8608 road {road.name} ({path.name}: {grade}, waviness {p.waviness:g}, "
            f"{p.length:g} m of profile, seed {p.seed}, {p.coherence.value} wheel tracks)", facts)


def elasticity(slope: float, value: float | None) -> float | None:
    """``∂ln ψ/∂ln p = (∂ψ/∂ln p) / ψ`` (dimensionless; None for ψ = 0 or unknown)."""
    return slope / value if value else None


def _fmt(x, digits=3):
    return "–" if x is None else f"{x:.{digits}g}"


def _write_csv(path: Path, header: list[str], rows: list[list]) -> None:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows([["" if v is None else (f"{v:.10g}" if isinstance(v, float) else v) for v in row]
                      for row in rows])
    write_text_atomic(path, buf.getvalue())


def _figure(path: Path, rides: list[ComfortRide], bump: BumpComfort | None, order: list[str],
            direct: ComfortRide | None) -> None:
    fig = Figure(figsize=(11, 4.8))
    ax = fig.add_subplot(1, 2, 1)
    for joints, style, face in (("bushing", "-", None), ("ideal", "--", "none")):
        mine = [r for r in rides if r.joints == joints]
        if not mine:
            continue
        kmh = [3.6 * r.speed for r in mine]
        for name, marker, colour, label in (("a_wz", "o", "C0", "a_wz (W_k, vertical)"),
                                            ("a_wy", "s", "C1", "a_wy (W_d, lateral)")):
            ax.plot(kmh, [np.nan if r.values[name] is None else r.values[name] for r in mine],
                    marker + style, color=colour, markerfacecolor=face, label=f"{label}, {joints}")
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("ISO 2631-1 weighted RMS (m/s²)")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    bars = fig.add_subplot(1, 2, 2)
    if direct is not None:
        y = np.arange(len(order))
        iso = [elasticity(direct.sensitivities[n]["a_wz"], direct.values["a_wz"]) or 0.0 for n in order]
        bars.barh(y - 0.2, iso, height=0.4, color="C0",
                  label=f"comfort road, {3.6 * direct.speed:.0f} km/h")
        if bump is not None:
            there = [elasticity(bump.sensitivities.get(n, 0.0), bump.a_wz) or 0.0 for n in order]
            bars.barh(y + 0.2, there, height=0.4, color="C3",
                      label=f"bumps, {3.6 * bump.speed:.0f} km/h")
        bars.set_yticks(y, order, fontsize=8)
        bars.invert_yaxis()
        bars.axvline(0.0, color="k", lw=0.8)
        bars.set_xlabel("∂ln a_wz/∂ln p (–)")
        bars.set_title("a_wz elasticity: % change of a_wz per % of p", fontsize=10)
        bars.legend(fontsize=8)
        bars.grid(axis="x", alpha=0.3)
    else:
        bars.set_axis_off()
    fig.tight_layout()
    save_figure(fig, path)


def comfort_blocks(config: PipelineConfig, rides: list[ComfortRide], bump: BumpComfort | None,
                   out: Path) -> tuple[list, dict]:
    """Write ``out/comfort/`` and return the report's blocks and the facts (for summary.json)."""
    folder = out / "comfort"
    folder.mkdir(parents=True, exist_ok=True)
    comfort = config.comfort
    title, text, road = road_description(comfort.road)
    blocks = [Heading(title),
              Paragraph(f"Rides over {text} at {', '.join(f'{3.6 * v:.0f}' for v in comfort.speeds)} "
                        f"km/h with {' and '.join(comfort.joints)} joints, on the study's fitted "
                        "tables and tolerances. ISO 2631-1 values of the chassis centre-of-mass "
                        "acceleration over the whole record (the flat approach and the fades "
                        "included; no seat model): weighted RMS a_wz (W_k, vertical) and a_wy (W_d, "
                        "lateral), vibration dose value VDV and crest factor."
                        + (f" Each ride stops at {comfort.duration:g} s (--quick)."
                           if comfort.duration is not None else ""))]
    if config.quick:
        blocks.append(Paragraph("Smoke test: these values only show that the comfort rides run "
                                "over a shortened record; they are not results."))
    value_names = list(UNITS)
    rows = [[r.speed, r.joints, *(r.values[n] for n in value_names), r.t_end, r.wall_time_s]
            for r in rides]
    _write_csv(folder / "comfort.csv", ["speed_mps", "joints", *(f"{n}_{_unit_tag(n)}" for n in
                                                                  value_names), "t_end_s",
                                        "wall_time_s"], rows)
    blocks.append(Table(("speed (km/h)", "joints", "a_wz (m/s²)", "a_wy (m/s²)", "VDV_z (m/s^1.75)",
                         "VDV_y (m/s^1.75)", "crest z", "crest y", "t_end (s)", "wall (s)"),
                        tuple((f"{3.6 * r.speed:.0f}", r.joints,
                               *(_fmt(r.values[n]) for n in value_names),
                               f"{r.t_end:.2f}", f"{r.wall_time_s:.1f}") for r in rides)))
    for r in rides:
        dest = folder / "rides" / f"{r.joints}_{3.6 * r.speed:.0f}kmh"
        dest.mkdir(parents=True, exist_ok=True)
        for name in ("ride.json", "ride.png"):
            if (r.directory / name).is_file():
                copy_file(r.directory / name, dest / name)

    direct = [r for r in rides if r.sensitivities]
    sens_rows, sens_facts = [], []
    for r in direct:
        order = sorted(r.sensitivities, key=lambda n: -abs(r.sensitivities[n]["a_wz"]))
        same = bump is not None and np.isclose(bump.speed, r.speed)
        table = []
        for n in order:
            s = r.sensitivities[n]
            e_iso = elasticity(s["a_wz"], r.values["a_wz"])
            b = bump.sensitivities.get(n) if bump is not None else None
            e_bump = elasticity(b, bump.a_wz) if b is not None else None
            table.append((n, kind(config, n), _fmt(b), _fmt(e_bump), _fmt(s["a_wz"]), _fmt(e_iso),
                          _fmt(s["a_wy"]), _fmt(s["vdv_z"])))
            sens_rows.append([n, kind(config, n), r.speed, s["a_wz"], e_iso, s["a_wy"], s["vdv_z"],
                              bump.speed if b is not None else None, b, e_bump])
            sens_facts.append({"variable": n, "kind": kind(config, n), "speed": r.speed, **s,
                               "a_wz_elasticity": e_iso,
                               "bump": None if b is None else {"speed": bump.speed, "a_wz": b,
                                                               "a_wz_elasticity": e_bump}})
        bump_at = (f"bumps, {3.6 * bump.speed:.0f} km/h" if bump is not None else "bumps")
        blocks += [Heading(f"Sensitivities of the comfort at {3.6 * r.speed:.0f} km/h, beside the "
                           "bump study's", 3),
                   Paragraph("S = ∂ψ/∂ln p by direct differentiation: the bushing ride over the "
                             "comfort road carries the sensitivities of every design variable, and "
                             "the chain rule on the sensitivity histories of the chassis vertical "
                             "and lateral acceleration gives those of a_wz, a_wy and VDV_z (exact "
                             "for the linear weighting). The bump study's ∂a_wz/∂ln p is that of "
                             "its reference ride"
                             + (f" (by {bump.scheme})" if bump is not None else " (not computed)")
                             + "; since a_wz differs between the roads, the elasticities "
                             "∂ln a_wz/∂ln p (the per cent change of a_wz per per cent of p) "
                             "compare them. Ordered by |∂a_wz/∂ln p| over the comfort road."
                             + ("" if same or bump is None else
                                " The two are at different speeds.")),
                   Table(("design variable", "kind", f"{bump_at}: ∂a_wz/∂ln p (m/s²)",
                          f"{bump_at}: ∂ln a_wz/∂ln p", "comfort road: ∂a_wz/∂ln p (m/s²)",
                          "comfort road: ∂ln a_wz/∂ln p", "∂a_wy/∂ln p (m/s²)",
                          "∂VDV_z/∂ln p (m/s^1.75)"), tuple(table))]
    if direct:
        _write_csv(folder / "sensitivities.csv",
                   ["variable", "kind", "speed_mps", "d_a_wz_mps2", "a_wz_elasticity",
                    "d_a_wy_mps2", "d_vdv_z_mps1_75", "bump_speed_mps", "bump_d_a_wz_mps2",
                    "bump_a_wz_elasticity"], sens_rows)
    first = direct[0] if direct else None
    order = (sorted(first.sensitivities, key=lambda n: -abs(first.sensitivities[n]["a_wz"]))
             if first else [])
    _figure(folder / "comfort.png", rides, bump, order, first)
    blocks.append(Image("comfort/comfort.png", "ISO 2631-1 a_wz and a_wy over the comfort road "
                        "against speed" + (f"; the a_wz elasticities at {3.6 * first.speed:.0f} "
                                           "km/h, over the comfort road and over the bumps"
                                           if first else "")))
    facts = {"road": road, "rides": [{"speed": r.speed, "joints": r.joints, **r.values,
                                      "t_end": r.t_end, "wall_time_s": r.wall_time_s} for r in rides],
             "sensitivities": sens_facts,
             "bump": None if bump is None else {"speed": bump.speed, "a_wz": bump.a_wz,
                                                "scheme": bump.scheme}}
    write_text_atomic(folder / "comfort.json", json.dumps(facts, indent=1))
    return blocks, facts


def _unit_tag(name: str) -> str:
    return {"m/s²": "mps2", "m/s^1.75": "mps1_75", "–": "1"}[UNITS[name]]
