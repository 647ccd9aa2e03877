"""The report's part on design variables: every design variable (stiffness groups and bushing
design parameters together) by its effect per 1 % change, with a figure; the sensitivities of
the bushings' peak deformations; and the validation of each design parameter's first-order
prediction against a rerun of FE, fit and ride. Display units (mm, degrees) only here.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from pipeline.analysis import RESPONSE_LABELS, LawCheck, Sensitivity, Validation, ranking
from pipeline.config import PipelineConfig
from pipeline.document import Heading, Image, Paragraph, Table, save_figure

_HOW = {"direct": "direct differentiation (the sensitivity of the direction's amplitude, "
                  "integrated with the reference ride)",
        "central": "central differences (rides on F ± h p ∂F/∂p, the reference ride's frozen "
                   "steps)",
        "forward": "forward differences (a ride on F + h p ∂F/∂p, the reference ride's frozen "
                   "steps)"}
"""How the ride part of S is computed, by scheme."""
_PEAK_HOW = {"direct": "direct differentiation (the sensitivity of the deformation at the time "
                       "and side of its peak)",
             "central": "central differences on the frozen steps",
             "forward": "forward differences on the frozen steps"}
PERCENT = 0.01
"""A 1 % change of a design variable: the effect of a 1 % change is about 0.01 S."""
COLOURS = {"stiffness group": "tab:blue", "design parameter": "tab:orange"}
DISPLAY = {"m": ("mm", 1e3), "rad": ("deg", 180 / np.pi)}
"""SI unit → display unit and factor, for positions and deformations."""


def effects(items: list[Sensitivity], responses: tuple[str, ...]) -> dict[str, dict[str, float]]:
    """Variable → response → effect of a 1 % change (SI): 0.01 × the RMS of S over the ride for
    a time history, 0.01 × |S| for the ISO 2631-1 a_wz (``"a_wz"``)."""
    out: dict[str, dict[str, float]] = {}
    for s in items:
        if s.response in responses:
            row = out.setdefault(s.variable, {})
            row[s.response] = PERCENT * s.summary.rms
            row["a_wz"] = PERCENT * abs(s.comfort)
    return out


def design_blocks(items: list[Sensitivity], checks: list[Validation], laws: list[LawCheck],
                  config: PipelineConfig, figures: Path) -> tuple[list, dict]:
    """The report blocks and the facts (for summary.json) of the design variables; writes
    ``figures/ranking.png``."""
    if not items:
        return [], {}
    responses = tuple(r for r in config.responses if any(s.response == r for s in items))
    effect = effects(items, responses)
    kinds = {s.variable: s.kind for s in items}
    order = [s.variable for s in ranking(items, responses[0])]
    columns = (*responses, "a_wz")
    _ranking_figure(figures / "ranking.png", effect, kinds, columns)
    blocks = [Heading("Every design variable by its effect per 1 % change"),
              Paragraph(
                  "Stiffness groups (a bushing law scaled) and bushing design parameters (a "
                  "constant of the rubber law or a dimension) side by side: the effect of a 1 % "
                  "increase is 0.01 × the RMS over the ride of S = ∂ψ/∂ln p for the time "
                  "histories, 0.01 × |S| for the ISO 2631-1 a_wz. For a design parameter p the "
                  "FE gives the exact derivatives ∂F/∂p of the bushing's laws on their knots "
                  "(adjoint of the converged FE states), and the ride moves every law of every "
                  "vehicle bushing that table feeds along the law direction p ∂F/∂p, every other "
                  f"law unchanged: exact in the FE; in the ride by {_HOW[items[0].scheme]}. "
                  "Ordered by the first column.")]
    if config.quick:
        blocks.append(Paragraph("Smoke test: the order below is not a finding."))
    header = ("design variable", "kind",
              *(f"{_label(c)} per 1 % ({_unit(c)[0]})" for c in columns))
    rows = tuple((v, kinds[v], *(f"{effect[v][c] * _unit(c)[1]:.3g}" for c in columns))
                 for v in order)
    blocks += [Table(header, rows),
               Image("figures/ranking.png", "Effect of a 1 % change of each design variable")]
    blocks += _peak_blocks(items, order)
    blocks += _validation_blocks(checks, laws, config)
    facts = {"effect_per_percent": {v: effect[v] for v in order}, "kinds": kinds,
             "validation": [vars(c) for c in checks], "law_validation": [vars(c) for c in laws]}
    return blocks, facts


def _label(column: str) -> str:
    return "a_wz" if column == "a_wz" else RESPONSE_LABELS[column][0]


def _unit(column: str) -> tuple[str, float]:
    """Display unit and factor from SI of a response or ``"a_wz"``."""
    unit = "m/s²" if column == "a_wz" else RESPONSE_LABELS[column][1]
    return DISPLAY.get(unit, (unit, 1.0))


def _ranking_figure(path: Path, effect: dict, kinds: dict, columns: tuple[str, ...]) -> None:
    fig = Figure(figsize=(4.2 * len(columns), 0.32 * len(effect) + 1.6))
    for k, column in enumerate(columns):
        ax = fig.add_subplot(1, len(columns), k + 1)
        unit, scale = _unit(column)
        ranked = sorted(effect, key=lambda v: effect[v][column])
        ax.barh(range(len(ranked)), [scale * effect[v][column] for v in ranked],
                color=[COLOURS[kinds[v]] for v in ranked])
        ax.set_yticks(range(len(ranked)), ranked, fontsize=8)
        ax.set_xlabel(f"per 1 % ({unit})")
        ax.set_title(_label(column), fontsize=10)
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3))
        ax.grid(axis="x", alpha=0.3)
    fig.legend(handles=[Patch(color=c, label=k) for k, c in COLOURS.items()], loc="lower center",
               ncol=2, fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    save_figure(fig, path)


def _peak_blocks(items: list[Sensitivity], order: list[str]) -> list:
    """0.01 S of each bushing component's peak deformation, per design variable."""
    first = {s.variable: s for s in items}
    components = sorted({c for s in items for c in s.peaks})
    if not components:
        return []
    units = {c: DISPLAY["rad" if c.endswith(".angle") else "m"] for c in components}
    header = ("design variable", *(f"{c} ({units[c][0]})" for c in components))
    rows = tuple((v, *(f"{PERCENT * first[v].peaks[c] * units[c][1]:+.2g}"
                       for c in components)) for v in order)
    return [Heading("Peak bushing deformation per 1 % change", 3),
            Paragraph("Change of each bushing component's peak deformation over the ride (the "
                      "larger of the left and right bushing) for a 1 % increase of each design "
                      f"variable: 0.01 S, by {_PEAK_HOW[items[0].scheme]}. A peak is a "
                      "maximum over the ride: where the time of the peak moves, its derivative "
                      "is only piecewise smooth."),
            Table(header, rows)]


def _validation_blocks(checks: list[Validation], laws: list[LawCheck],
                       config: PipelineConfig) -> list:
    if not checks:
        return []
    step = config.validation_step
    law_rows = tuple((c.variable, c.case, f"{c.change:.4g}", f"{100 * c.error:.2g} %") for c in laws)
    rows = []
    for c in checks:
        unit, scale = DISPLAY.get(c.unit, (c.unit, 1.0))
        what = (f"{_label(c.response)} (RMS over the ride)" if c.response in RESPONSE_LABELS
                else ("a_wz" if c.response == "a_wz" else f"peak {c.response}"))
        rows.append((c.variable, what, c.scheme, f"{c.predicted * scale:.4g} {unit}",
                     f"{c.actual * scale:.4g} {unit}", f"{100 * c.error:.2g} %"))
    return [Heading(f"Validation: first-order prediction against a rerun at p × {1 + step:g}", 3),
            Paragraph(f"For each design parameter, FE, fit and ride were rerun with the parameter "
                      f"at p × {1 + step:g} (the ride on the reference ride's frozen steps), and "
                      f"the change of each response compared with the first-order prediction "
                      f"ln(1 + {step:g}) × S = {np.log1p(step):.4g} S (S per ln p, by the scheme "
                      f"of the column 'S'). For a time "
                      "history the changes are RMS over the ride and the error is "
                      "‖predicted − rerun‖ / ‖rerun‖ of the change histories; for a scalar the "
                      "relative error of the change. The error holds the second-order terms in "
                      f"ln(1 + {step:g}) and the error of S in the ride (integration error for "
                      "direct differentiation, also the difference error for finite "
                      "differences)."),
            Table(("design parameter", "response", "S", "predicted change", "rerun change",
                   "error"), tuple(rows)),
            Paragraph(f"The FE part alone: each law of the rerun against the first-order law "
                      f"F + {step:g} p ∂F/∂p on the knots of the study's law (largest deviation "
                      "over the knots relative to the largest change of the law; N or N·m)."),
            Table(("design parameter", "FE case", "largest change of F", "error"), law_rows)]
