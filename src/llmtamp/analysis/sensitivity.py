"""Sensitivity to LLM errors: success rate and time against the simulated model's error rate, per planner design.

Runs on simulated models (`sim:...`, llmtamp.sim) are grouped by error kind: **PDDL errors** (models whose
non-zero rates are among p_invalid / p_precondition; x = the largest) and **pose collisions** (p_collide only);
an error-free model (`sim:ideal` or all rates 0) is the x = 0 point of both; other mixes are left out. Per domain and kind, one figure: success rate with Wilson 95% intervals, and mean time to solve over
solved runs, against x, one line per planner (nudged sideways so the intervals stay apart). Nothing is drawn unless a kind has at least two error rates.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from llmtamp.analysis.document import Block, Heading, Image, Paragraph, Table
from llmtamp.analysis.stats import wilson_interval
from llmtamp.errors import ConfigError
from llmtamp.records import RunRecord

if TYPE_CHECKING:  # figures imports matplotlib: only load it when drawing
    from llmtamp.analysis.figures import FigureFile

KINDS = {"pddl": ("p_invalid", "p_precondition"), "collide": ("p_collide",)}
KIND_TITLES = {"pddl": "PDDL errors (invalid action / broken precondition)", "collide": "pose collisions"}


@dataclass(frozen=True)
class Point:
    domain: str
    kind: str
    planner: str
    rate: float
    n: int
    solved: int
    ci: tuple[float, float]
    mean_s: float | None


def error_axis(model: str) -> list[tuple[str, float]]:
    """(kind, x) pairs a simulated model belongs to; [] for real models and mixed error models."""
    from llmtamp.sim.errormodel import PROBABILITIES, ErrorModel, is_sim

    if not is_sim(model):
        return []
    try:
        em = ErrorModel.parse(model)
    except ConfigError:
        return []
    if em.calibration:  # a calibrated model's rates vary per answer: it lies on no error axis
        return []
    nonzero = {p for p in PROBABILITIES if getattr(em, p) > 0}
    if not nonzero:
        return [(k, 0.0) for k in KINDS]
    for kind, keys in KINDS.items():
        if nonzero <= set(keys):
            return [(kind, max(getattr(em, k) for k in keys))]
    return []


def points(records: list[RunRecord]) -> list[Point]:
    runs: dict[tuple[str, str, str, float], list[RunRecord]] = defaultdict(list)
    for r in records:
        for kind, x in error_axis(r.model):
            runs[(r.domain, kind, r.planner, x)].append(r)
    out = []
    for (domain, kind, planner, x), rs in sorted(runs.items()):
        solved = [r for r in rs if r.outcome == "solved"]
        mean = sum(r.run_time_s for r in solved) / len(solved) if solved else None
        out.append(Point(domain, kind, planner, x, len(rs), len(solved), wilson_interval(len(solved), len(rs)), mean))
    return out


def _figure(pts: list[Point], domain: str, kind: str, out_dir: Path) -> FigureFile:
    from matplotlib.figure import Figure

    from llmtamp.analysis.figures import line_style, save_figure, slug

    fig = Figure(figsize=(9.5, 3.6), layout="constrained")
    ax_s, ax_t = fig.subplots(1, 2)
    by_planner: dict[str, list[Point]] = defaultdict(list)
    for p in pts:
        by_planner[p.planner].append(p)
    rates_seen = sorted({p.rate for p in pts})
    step = min(b - a for a, b in zip(rates_seen, rates_seen[1:])) if len(rates_seen) > 1 else 1.0
    for i, (planner, ps) in enumerate(sorted(by_planner.items())):
        ps.sort(key=lambda p: p.rate)
        colour, style = line_style(planner)
        nudge = (i - (len(by_planner) - 1) / 2) * 0.3 * step / max(1, len(by_planner))
        xs = [p.rate + nudge for p in ps]
        rates = [p.solved / p.n for p in ps]
        err = [[r - p.ci[0] for r, p in zip(rates, ps)], [p.ci[1] - r for r, p in zip(rates, ps)]]
        ax_s.errorbar(xs, rates, yerr=err, color=colour, linestyle=style, linewidth=1.1, capsize=2, label=planner)
        timed = [(p.rate + nudge, p.mean_s) for p in ps if p.mean_s is not None]
        if timed:
            ax_t.plot(*zip(*timed), color=colour, linestyle=style, linewidth=1.1, marker="o", markersize=3)
    ax_s.set_ylim(-0.02, 1.05)
    ax_s.set_ylabel("success rate (Wilson 95%)", fontsize=8)
    ax_t.set_ylabel("mean time to solve (s)", fontsize=8)
    for ax in (ax_s, ax_t):
        ax.set_xlabel(f"error rate: {KIND_TITLES[kind]}", fontsize=8)
        ax.spines[["top", "right"]].set_visible(False)
    fig.suptitle(f"{domain} \u00b7 SIMULATED LLM: sensitivity to {KIND_TITLES[kind]}", fontsize=9)
    fig.legend(*ax_s.get_legend_handles_labels(), loc="outside right upper", fontsize=6, frameon=False)
    return save_figure(fig, out_dir, f"sensitivity_{slug(domain)}_{kind}", "sensitivity", domain,
                       f"Sensitivity of {domain} to {KIND_TITLES[kind]} (simulated LLM)")


def sensitivity_blocks(records: list[RunRecord], figures_dir: Path, link_dir: str) -> list[Block]:
    """The report section (figures written into `figures_dir`, linked as `link_dir/<name>`); [] without data."""
    pts = points(records)
    blocks: list[Block] = []
    for domain in sorted({p.domain for p in pts}):
        for kind in KINDS:
            sel = [p for p in pts if p.domain == domain and p.kind == kind]
            if len({p.rate for p in sel}) < 2:
                continue
            if not blocks:
                blocks += [Heading(2, "Sensitivity to LLM errors (simulated LLM)"), Paragraph(__doc__.split("\n\n")[1])]
            figure = _figure(sel, domain, kind, figures_dir)
            blocks += [
                Heading(3, f"{domain} \u00b7 {KIND_TITLES[kind]}"),
                Image(f"{link_dir}/{figure.png.name}", figure.title, f"{link_dir}/{figure.pdf.name}"),
                Table(["planner", "error rate", "runs", "solved", "rate", "95% CI (Wilson)", "mean s (solved)"],
                      [[p.planner, f"{p.rate:g}", str(p.n), str(p.solved), f"{p.solved / p.n:.2f}",
                        f"[{p.ci[0]:.2f}, {p.ci[1]:.2f}]", "-" if p.mean_s is None else f"{p.mean_s:.2f}"] for p in sel],
                      [False, True, True, True, True, True, True]),
            ]
    return blocks
