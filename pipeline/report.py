"""The study report: figures (PNG), sensitivity CSVs, ``report.md`` and ``report.html``.

The report is built as a list of blocks (:mod:`pipeline.document`) rendered to both Markdown
and HTML, so the two always say the same. Display units (mm, kN/mm, N·m/deg,
km/h) appear only here, at the edge; every file the report writes besides the text is SI.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402

import numpy as np  # noqa: E402

from bushride.atomic import write_text_atomic  # noqa: E402
from pipeline import analysis, comfort_study  # noqa: E402
from pipeline.comfort_report import comfort_blocks  # noqa: E402
from pipeline.design_report import design_blocks  # noqa: E402
from pipeline.search_report import search_blocks  # noqa: E402
from pipeline.document import (Heading, Image, Paragraph, Table, copy_file,  # noqa: E402
                               render_html, render_markdown, save_figure)
from pipeline.config import PipelineConfig  # noqa: E402
from pipeline.study import RideKey, StudyRecord  # noqa: E402

RESPONSE_LABELS = analysis.RESPONSE_LABELS
SMOKE_TEST = ("Smoke test (--quick): the whole chain on coarse meshes, few load increments and "
              "shortened rides, to check that every stage runs and hands its results on. Its numbers "
              "are not results of the study: nothing here is ranked as a finding or compared with the "
              "paper; run the study without --quick for that.")
SCHEME_NAMES = {"direct": "direct differentiation", "forward": "forward differences",
                "central": "central differences"}
RANKING_CHECKS = {**SCHEME_NAMES, "tolerance": "the tightened tolerances"}



RB1_OUTPUTS = ("radial", "axial", "angle", "x", "y", "z", "rx", "ry", "rz")
"""RB1's deformation outputs in the ride's peaks: a revolute bushing's, or a six-component
part's (its x, y, z, rx, ry, rz)."""
RB1_SCALE = {**{o: (1e3, "mm") for o in ("radial", "axial", "x", "y", "z")},
             **{o: (180.0 / np.pi, "deg") for o in ("angle", "rx", "ry", "rz")}}
"""Display factor and unit of each of those outputs (m → mm, rad → deg)."""


def _overlay(path: Path, rows, column: str, ylabel: str, scale: float, relative: bool) -> None:
    fig = Figure(figsize=(9, 4.5))
    ax = fig.add_subplot()
    for row in rows:
        cols, _ = analysis.read_ride(row["directory"])
        y = cols[column] - (cols[column][0] if relative else 0.0)
        ax.plot(cols["time"], scale * y, label=f"{row['joints']}, {row['speed'] * 3.6:.0f} km/h",
                linestyle="-" if row["joints"] == "bushing" else "--")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def _sensitivity_figure(path: Path, items, response: str) -> None:
    label, unit = RESPONSE_LABELS[response]
    fig = Figure(figsize=(9, 4.5))
    ax = fig.add_subplot()
    for s in items:
        ax.plot(s.time, s.history, label=s.variable,
                linestyle="-" if s.kind == "stiffness group" else "--")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"∂({label})/∂ln p ({unit})")
    schemes = ", ".join(sorted({SCHEME_NAMES[s.scheme] for s in items}))
    ax.set_title(f"Sensitivity of the {label} to the bushings ({schemes}; dashed: design "
                 "parameters)", fontsize=10)
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def _write_sensitivity_csv(path: Path, items) -> None:
    names, columns = ["time_s"], [items[0].time]
    for s in items:
        for scheme in analysis.SCHEME_ORDER:
            if getattr(s, scheme) is not None:
                names.append(f"{s.variable}.{scheme}")
                columns.append(getattr(s, scheme))
        if s.tight is not None:
            names.append(f"{s.variable}.{'direct' if s.direct is not None else 'forward'}_tight")
            columns.append(s.tight)
    buf = io.StringIO()
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, np.column_stack(columns), delimiter=",", fmt="%.10g")
    write_text_atomic(path, buf.getvalue())


def _fmt(x, digits=3):
    return "–" if x is None else f"{x:.{digits}g}"


def write_report(record: StudyRecord, config: PipelineConfig, out: Path) -> dict:
    """Write figures, CSVs and the report into ``out``; return the key facts (also in
    ``out/summary.json``)."""
    figures, sens_dir = out / "figures", out / "sensitivities"
    figures.mkdir(parents=True, exist_ok=True)
    sens_dir.mkdir(parents=True, exist_ok=True)
    blocks = [Heading("Bushing stiffness and vehicle ride sensitivity", 1),
              Paragraph(f"Study {config.source.name}. "
                        "FE characterisation of the bushings, fitted stiffness tables, rides over the road "
                        f"{config.road.name} with ideal and bushing joints, and sensitivities S = ∂ψ/∂ln p "
                        f"({', '.join(SCHEME_NAMES[n] for n in config.schemes)} in the ride) to "
                        "stiffness groups (a law's scale; damping factor b unchanged) and to bushing "
                        "design parameters (the laws moved along their exact FE derivative).")]
    if config.quick:
        blocks.append(Paragraph(SMOKE_TEST))
    facts: dict = {"quick": config.quick, "failures": [list(f) for f in record.failures]}

    # Bushings
    blocks.append(Heading("Bushing stiffness (FE, fitted tables)"))
    rows = []
    for r in analysis.stiffness_rows(record):
        unit, scale, reach_unit, reach_scale = (("N·m/deg", np.pi / 180, "deg", 180 / np.pi)
                                                if r["rotation"] else ("kN/mm", 1e-6, "mm", 1e3))
        rows.append((r["bushing"], r["case"], f"{r['k0'] * scale:.4g} {unit}",
                     f"{r['reach'] * reach_scale:.3g} {reach_unit}",
                     f"{r['secant_at_reach'] * scale:.4g} {unit}",
                     f"{r['tangent_at_reach'] * scale:.4g} {unit}", _fmt(r["fit_error"], 2)))
    facts["stiffness"] = analysis.stiffness_rows(record)
    blocks.append(Table(("bushing", "case", "K(0)", "full deflection", "secant at full", "tangent at full",
                         "fit error"), tuple(rows)))
    for bushing, entry in sorted(record.tables.items()):
        name = f"figures/fig5_{bushing}.png"
        copy_file(entry.directory / "curves.png", out / name)
        blocks.append(Image(name, f"FE curves of {bushing} (paper Fig. 5 equivalent)"))

    # Rides
    ride_rows = analysis.ride_rows(record, config)
    blocks.append(Heading("Rides"))
    rows = []
    for r in ride_rows:
        p = r["peaks"]
        rows.append((f"{r['speed'] * 3.6:.0f}", r["joints"], f"{1e3 * p['chassis.z_displacement_m']:.2f}",
                     f"{p['chassis.az_mps2']:.3g}", f"{p['chassis.roll_acc_radps2']:.3g}",
                     f"{r['comfort_awz']:.3g}", f"{r['t_end']:.2f}", f"{r['wall_time_s']:.1f}"))
        dest = out / "rides" / f"{r['joints']}_{r['speed'] * 3.6:.0f}kmh"
        dest.mkdir(parents=True, exist_ok=True)
        for f in r["directory"].iterdir():
            if f.suffix in (".csv", ".json", ".png") and f.name != "manifest.json":
                copy_file(f, dest / f.name)
    blocks.append(Table(("speed (km/h)", "joints", "peak Δz (mm)", "peak a_z (m/s²)",
                         "peak roll acc. (rad/s²)", "ISO 2631 a_wz (m/s²)", "t_end (s)", "wall (s)"),
                        tuple(rows)))
    facts["rides"] = [{k: v for k, v in r.items() if k != "directory"} for r in ride_rows]
    if ride_rows:
        _overlay(figures / "fig12_vertical_displacement.png", ride_rows, "chassis.z",
                 "CoM vertical displacement (mm)", 1e3, True)
        _overlay(figures / "fig13_roll_acceleration.png", ride_rows, "chassis.roll_acc",
                 "roll acceleration (rad/s²)", 1.0, False)
        blocks += [Image("figures/fig12_vertical_displacement.png", "Vertical displacement of the chassis "
                           "CoM, every speed and variant (paper Fig. 12)"),
                   Image("figures/fig13_roll_acceleration.png", "Roll acceleration of the chassis "
                           "(paper Fig. 13)")]
    rb1 = [r for r in ride_rows if r["joints"] == "bushing"]
    if rb1:
        # RB1's own outputs: radial, axial, angle (revolute) or x ... rz (six-component part)
        outputs = [o for o in RB1_OUTPUTS if f"RB1_left.{o}" in rb1[0]["peaks"]]
        rows = []
        for r in rb1:
            p = r["peaks"]
            rows.append((f"{r['speed'] * 3.6:.0f}",) + tuple(
                f"{RB1_SCALE[o][0] * max(p[f'RB1_left.{o}'], p[f'RB1_right.{o}']):.2f}"
                for o in outputs))
        blocks += [Heading("RB1 peak deformations", 3),
                   Table(("speed (km/h)",) + tuple(f"{o} ({RB1_SCALE[o][1]})" for o in outputs),
                         tuple(rows))]
        if not config.quick and "radial" in outputs:
            blocks.append(Paragraph("The paper reports 2.13 mm radial, 1.34 mm tangential and "
                                    "1.34° at 90 km/h."))
        ref = RideKey(config.sensitivity_speed, "bushing")
        if ref in record.rides and (record.rides[ref].directory / "rb1.png").is_file():
            copy_file(record.rides[ref].directory / "rb1.png", figures / "fig14_rb1.png")
            blocks.append(Image("figures/fig14_rb1.png", "RB1 deformations at "
                                  f"{config.sensitivity_speed * 3.6:.0f} km/h (paper Fig. 14)"))

    blocks += coverage_blocks(record, config)
    facts["coverage"] = [{"bushing": r.component.bushing, "component": r.component.component,
                          "fe_bushing": r.component.fe_bushing, "case": r.component.case,
                          "range": r.reach, "ratio": r.ratio,
                          "peaks": {key.label: peak for key, peak in r.peaks.items()}}
                         for r in record.coverage]
    facts["fe_ranges_extended"] = list(record.extensions)

    # Sensitivities
    items = analysis.sensitivities(record, config)
    facts["sensitivity"] = {}
    if items:
        blocks.append(Heading(f"Sensitivities at {config.sensitivity_speed * 3.6:.0f} km/h"))
        if config.quick:
            blocks.append(Paragraph("Smoke test: the sensitivities below only show that the "
                                    "sensitivity rides run; they are not ranked."))
        used = items[0].scheme
        checked = [n for n in analysis.SCHEME_ORDER
                   if n != used and any(getattr(s, n) is not None for s in items)]
        tight = "direct" if used == "direct" else "forward"

        def tolerance(s):       # the tolerance column, if there is a tolerance study
            return (_fmt(analysis.tolerance_agreement(s), 2),) if config.tolerance_factor else ()

        blocks.append(Paragraph(
            "S = ∂ψ/∂ln p in the unit of the response, p the stiffness of a group or a design "
            "parameter of a bushing: a 1 % increase of p moves ψ by about 0.01 S. Ordered by the "
            f"RMS of S over the ride. Every S below, and every figure derived from it, is by "
            f"{SCHEME_NAMES[used]}"
            + (" (one ride carrying the sensitivities of every design variable, integrated "
               "with the ride on its own steps)" if used == "direct" else
               f" (rides with each stiffness × 1 ± {config.perturbation:g})")
            + ". Every sensitivity ride replays the step sequence of the adaptive reference "
            f"ride (rtol {config.rtol:g}, atol {config.atol:g})"
            + (", so the finite differences carry no step-size switching noise" if checked else "")
            + ". "
            + (f"The columns '{used} vs …' give the relative RMS difference of S by "
               f"{' and by '.join(SCHEME_NAMES[n] for n in checked)} from it. " if checked else "")
            + (f"The column 'tolerance' gives that of S by {SCHEME_NAMES[tight]} at tolerances "
               f"×{config.tolerance_factor:g}." if config.tolerance_factor else "")))
        for number, response in zip((15, 16, 17, 18, 19), config.responses):
            label, unit = RESPONSE_LABELS[response]
            ranked = analysis.ranking(items, response)
            _write_sensitivity_csv(sens_dir / f"{response}.csv", ranked)
            _sensitivity_figure(figures / f"fig{number}_sensitivity_{response}.png", ranked, response)
            rank = () if config.quick else ("rank",)     # a smoke test ranks nothing
            rows = tuple(((() if config.quick else (str(k + 1),)) + (
                s.variable, s.kind, s.scheme, _fmt(s.summary.rms), _fmt(s.summary.peak),
                *(_fmt(analysis.scheme_agreements(s).get(n), 2) for n in checked),
                *tolerance(s)))
                for k, s in enumerate(ranked))
            order = [s.variable for s in ranked]
            others = analysis.alternative_rankings(items, response)
            same = [name for name, o in others.items() if o == order]
            moved = {name: o for name, o in others.items() if o != order}
            checks = []
            if same:
                checks.append("The ranking is the same with "
                              + " and ".join(RANKING_CHECKS[n] for n in same) + ".")
            checks += [f"With {RANKING_CHECKS[n]} the order is {', '.join(o)}." for n, o in moved.items()]
            blocks += [Heading(f"{label} ({unit})", 3),
                       Table((*rank, "design variable", "kind", "scheme", f"RMS S ({unit})",
                              f"peak S ({unit})", *(f"{used} vs {n}" for n in checked),
                              *(("tolerance ×" + f"{config.tolerance_factor:g}",)
                                if config.tolerance_factor else ())), rows)]
            if checks and not config.quick:
                blocks.append(Paragraph(" ".join(checks)))
            blocks.append(Image(f"figures/fig{number}_sensitivity_{response}.png",
                                f"Sensitivity of the {label} (paper Fig. {number})"))
            facts.setdefault("ranking_unchanged", {})[response] = {n: o == order for n, o in others.items()}
            facts["sensitivity"][response] = [
                {"variable": s.variable, "kind": s.kind, "scheme": s.scheme, "rms": s.summary.rms,
                 "peak": s.summary.peak, "agreement": analysis.scheme_agreements(s),
                 "tolerance_agreement": analysis.tolerance_agreement(s)} for s in ranked]
        comfort = sorted({s.variable: s.comfort for s in items}.items(), key=lambda kv: -abs(kv[1]))
        how = {"direct": "direct differentiation: the chain rule on the sensitivity history of the "
                         "vertical acceleration",
               "central": "central differences of a_wz", "forward": "forward differences of a_wz"}
        blocks += [Heading("Ride comfort (ISO 2631-1 W_k weighted RMS vertical acceleration)", 3),
                   Paragraph(f"∂a_wz/∂ln p by {how[used]}."),
                   Table(("design variable", "∂a_wz/∂ln p (m/s²)"), tuple((k, f"{v:.3g}") for k, v in comfort))]
        facts["comfort_sensitivity"] = dict(comfort)
        design, design_facts = design_blocks(items, analysis.validations(record, config, items),
                                             analysis.law_checks(record, config), config, figures)
        blocks += design
        facts.update(design_facts)

    if config.comfort is not None:
        done = comfort_study.comfort_rides_done(record, config)
        if done:
            section, facts["comfort"] = comfort_blocks(
                config, done, comfort_study.bump_comfort(record, config, items), out)
            blocks += section

    if record.design is not None and config.design is not None:
        search, search_facts = search_blocks(config.design, record.design,
                                             config.sensitivity_speed, out)
        blocks += search
        facts.update(search_facts)
    if not config.quick:
        blocks += comparison_blocks(facts)
    if record.failures:
        blocks.append(Heading("Failures"))
        blocks.append(Table(("stage", "task", "error"), tuple(tuple(f) for f in record.failures)))
    blocks.append(Heading("Run"))
    blocks.append(Paragraph("This run computed the tasks not found in the cache (tasks are "
                            "summed over the FE-range extension rounds and the design search's "
                            "points; its stages are those named design-…); the last column "
                            "sums the time every result took when it was computed (cached ones "
                            "included, one core each)."))
    blocks.append(Table(("stage", "tasks", "computed in this run", "wall of this run (s)",
                         "task time of all results (s)"),
                        tuple((s, str(record.planned.get(s, 0)), str(record.computed.get(s, 0)),
                               f"{t:.1f}", _seconds(record.task_seconds.get(s)))
                              for s, t in record.stage_seconds.items())))
    write_text_atomic(out / "report.md", render_markdown(blocks))
    write_text_atomic(out / "report.html", render_html(blocks, "Bushing ride sensitivity"))
    write_text_atomic(out / "summary.json", json.dumps(facts, indent=1, default=str))
    return facts


def coverage_blocks(record: StudyRecord, config: PipelineConfig) -> list:
    """The table "peak deformation / FE range" per bushing component and speed, the FE ranges the
    study extended, and one line per component used beyond its FE range (none, normally)."""
    if not record.coverage:
        return []
    blocks = [Heading("Bushing deformation against the FE range of its law"),
              Paragraph("Peak deformation of each bushing component (the larger of the left and "
                        "right bushing), and in brackets that peak divided by the range of the FE "
                        "case its stiffness law comes from (the law's last knot). Above 1 a ride used the law beyond its FE range, "
                        "where it is only extrapolated linearly. Columns: the bushing ride at each "
                        "speed, and the largest over every bushing ride of the study (sensitivity, "
                        "tolerance and comfort rides included). FE ranges that fall short of a ride over "
                        f"the study's road are extended to {config.coverage_margin:g} × its peak "
                        "and the study is rerun "
                        f"(at most {config.coverage_rounds} times; this run: {record.rounds} "
                        f"round{'s' if record.rounds != 1 else ''}).")]
    speeds = [v for v in config.speeds if any(RideKey(v, "bushing") in r.peaks for r in record.coverage)]
    rows = []
    for r in record.coverage:
        unit, scale = ("deg", 180 / np.pi) if r.component.rotation else ("mm", 1e3)
        per_speed = [r.peaks.get(RideKey(v, "bushing")) for v in speeds]
        rows.append((r.component.bushing, r.component.component, f"{r.component.fe_bushing} "
                     f"{r.component.case}", f"{r.reach * scale:.3g} {unit}",
                     *("–" if p is None else f"{p * scale:.3g} {unit} ({p / r.reach:.2f})"
                       for p in per_speed),
                     f"{r.worst[1] * scale:.3g} {unit} ({r.ratio:.2f})"))
    blocks.append(Table(("bushing", "component", "FE case", "range",
                         *(f"{v * 3.6:.0f} km/h" for v in speeds), "all rides"), tuple(rows)))
    if record.extensions:
        blocks.append(Paragraph("FE ranges extended to cover the rides: "
                                + "; ".join(record.extensions) + "."))
    outside = [r for r in record.coverage if not r.covered]
    for r in outside:
        unit, scale = ("deg", 180 / np.pi) if r.component.rotation else ("mm", 1e3)
        ride, peak = r.worst
        blocks.append(Paragraph(
            f"OUTSIDE ITS FE RANGE: {r.component.bushing} {r.component.component} deforms by "
            f"{peak * scale:.3g} {unit} in the ride {ride.label}, beyond the {r.reach * scale:.3g} "
            f"{unit} of {r.component.fe_bushing} {r.component.case} (ratio {r.ratio:.2f}); results "
            "of that ride rely on the linear extrapolation of the law."))
    if not outside:
        blocks.append(Paragraph("Every bushing component stays within the FE range of its law in "
                                "every ride."))
    return blocks


def _seconds(value: float | None) -> str:
    """A task time for the run table; "–" where a cached result did not record its time."""
    return "–" if value is None else f"{value:.1f}"


def comparison_blocks(facts: dict) -> list:
    """Point-by-point comparison with the paper's findings (docs/conventions.md §9), from the numbers, with
    the likely reason of each disagreement."""
    rows, why = [], []
    rides = facts.get("rides", [])
    for joints in ("ideal", "bushing"):
        runs = sorted((r for r in rides if r["joints"] == joints), key=lambda r: r["speed"])
        if len(runs) > 1:
            z = [r["peaks"]["chassis.z_displacement_m"] for r in runs]
            grows = all(b > a for a, b in zip(z, z[1:]))
            rows.append((f"Peak vertical displacement grows with speed ({joints})",
                         "agree" if grows else "disagree",
                         ", ".join(f"{r['speed'] * 3.6:.0f} km/h: {1e3 * v:.1f} mm" for r, v in zip(runs, z))))
    by_speed = {}
    for r in rides:
        by_speed.setdefault(r["speed"], {})[r["joints"]] = r
    pairs = [p for p in by_speed.values() if len(p) == 2]
    if pairs:
        lower = [p["bushing"]["peaks"]["chassis.roll_acc_radps2"] < p["ideal"]["peaks"]["chassis.roll_acc_radps2"]
                 for p in pairs]
        change = [abs(p["bushing"]["peaks"]["chassis.z_displacement_m"] / p["ideal"]["peaks"]["chassis.z_displacement_m"] - 1)
                  for p in pairs]
        rows.append(("Bushings lower the peak roll acceleration",
                     "agree" if all(lower) else ("partly" if any(lower) else "disagree"),
                     f"lower at {sum(lower)} of {len(lower)} speeds"))
        rows.append(("Bushings change the vertical response only a little",
                     "agree" if max(change) < 0.1 else "disagree",
                     f"largest change of peak Δz: {100 * max(change):.1f} %"))
    sens = {response: [s for s in ranked if s["kind"] == "stiffness group"]   # the paper's seven
            for response, ranked in facts.get("sensitivity", {}).items()}
    if sens:
        def top(response):
            return sens[response][0]["variable"] if response in sens and sens[response] else None
        front = [top(r) for r in sens if top(r)]
        rows.append(("Front bushings dominate the sensitivities",
                     "agree" if all(v.startswith("front") for v in front) else "disagree",
                     "most influential: " + ", ".join(f"{r}: {top(r)}" for r in sens)))
        if "chassis.roll_acc" in sens:
            ranked = sens["chassis.roll_acc"]
            rear = max((s["rms"] for s in ranked if s["variable"].startswith("rear")), default=0.0)
            front_max = max((s["rms"] for s in ranked if s["variable"].startswith("front")), default=0.0)
            rear_ok = rear < 0.2 * front_max
            rows.append(("Rear bushings hardly affect roll acceleration",
                         "agree" if rear_ok else "disagree",
                         f"largest rear RMS S {rear:.3g} vs front {front_max:.3g} rad/s²"))
            if not rear_ok:
                why.append("Rear bushings and roll: the torsion beam is located laterally by its two "
                           "pivot bushings alone (RB3, axis lateral), so the rear axial stiffness is "
                           "the rear axle's lateral stiffness; the one-track bumps load the rear tyres "
                           "laterally and that compliance feeds the roll motion. The paper's rear "
                           "bushing data and axle model are not given in enough detail to tell whether "
                           "its rear axle was located differently.")
        axial_first = sum(1 for r in sens if top(r) == "front_axial")
        rows.append(("Front tangential (axial) stiffness matters most",
                     "agree" if axial_first == len(sens) else ("partly" if axial_first else "disagree"),
                     f"first for {axial_first} of {len(sens)} responses"))
        if axial_first < len(sens):
            why.append("Front tangential vs radial: in this McPherson model the strut carries most of "
                       "the vertical wheel load, and the lower-arm bushings (axis fore-aft) take the "
                       "lateral load radially and the longitudinal load of the bump impact axially. "
                       "The radial stiffness sets the arm's lateral and vertical compliance, i.e. the "
                       "camber and track change that the tyre turns into lateral force, which moves "
                       "the chassis; the axial one only the wheel's fore-aft recession. RB1 deforms "
                       "more axially and less radially than the paper's (see its peak table), which "
                       "points to a different load split in the paper's suspension.")
    rb1 = [r for r in rides if r["joints"] == "bushing" and "RB1_left.radial" in r["peaks"]]
    if rb1:
        p = min(rb1, key=lambda r: abs(r["speed"] - 90 / 3.6))["peaks"]     # the paper: 90 km/h
        radial = max(p["RB1_left.radial"], p["RB1_right.radial"])
        axial = max(p["RB1_left.axial"], p["RB1_right.axial"])
        angle = np.degrees(max(p["RB1_left.angle"], p["RB1_right.angle"]))
        order = 2e-4 < radial < 1e-2 and 2e-4 < axial < 1e-2 and 0.3 < angle < 3.0
        rows.append(("RB1 deforms by millimetres and about a degree (paper at 90 km/h: 2.13 mm, "
                     "1.34 mm, 1.34°)", "agree" if order else "disagree",
                     f"{1e3 * radial:.2f} mm radial, {1e3 * axial:.2f} mm axial, {angle:.2f}°"))
    if not rows:
        return []
    blocks = [Heading("Comparison with the paper (Ambrósio & Verissimo 2009, docs/conventions.md §9)"),
              Table(("finding", "here", "evidence"), tuple(rows))]
    blocks += [Paragraph(text) for text in why]
    return blocks + [Paragraph("The model is never tuned to agree: the vehicle data come from public "
                               "sources (data/vehicle/small_car.toml), the bushing tables from the FE "
                               "model.")]
