"""The paper's figures (plus time-to-solve curves), each written as PDF and PNG.

Figures are built on `matplotlib.figure.Figure` directly, never through pyplot, so no GUI backend is
touched and nothing global changes in the calling process (PNG is drawn by Agg).
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path

from matplotlib import colormaps
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.patches import Patch

from llmtamp.analysis.analyze import METRICS, Analysis, Group, planner_sort_key
from llmtamp.errors import ConfigError
from llmtamp.identity import LLM_COMPONENTS, PlannerId
from llmtamp.records import OUTCOMES

log = logging.getLogger(__name__)

COMPONENT_COLOURS = {
    "none": "#262626",
    "pddl": "#1f77b4",
    "poses": "#ff7f0e",
    "pddl+poses": "#2ca02c",
    "integrated": "#d62728",
    "model": "#9467bd",
    "other": "#8c8c8c",
}
COMPONENT_ABBREV = {"none": "No", "pddl": "Pd", "poses": "Ps", "pddl+poses": "PP", "integrated": "In", "model": "Mo"}
OUTCOME_COLOURS = {
    "solved": "#4daf4a",
    "gave_up": "#984ea3",
    "timeout": "#ff7f00",
    "token_limit": "#e41a1c",
    "invalid_plan": "#377eb8",
    "invalid_abstraction": "#a65628",
    "error": "#595959",
}
OUTCOME_LABELS = {
    "solved": "solved", "gave_up": "gave up", "timeout": "timeout", "token_limit": "token limit",
    "invalid_plan": "invalid plan", "invalid_abstraction": "invalid abstraction", "error": "error",
}
EXCLUDED_MARK = "\u2014"  # planner below the success threshold: mean shown, left out of the test
NONE_SOLVED_MARK = "\u00d7"


@dataclass(frozen=True)
class FigureFile:
    kind: str  # success | time | failures | curves | heatmap
    key: str  # domain name, or metric name for heatmaps
    title: str
    png: Path
    pdf: Path


@dataclass(frozen=True)
class _Bar:
    planner: str
    x: float
    component: str
    thinking: bool
    tick: str


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "x"


def _parse(planner: str) -> PlannerId | None:
    try:
        return PlannerId.parse(planner.split("@", 1)[0])  # an ablation variant P@V is drawn as P
    except ConfigError:
        return None


def _cluster(planner: str) -> tuple[str, str]:
    """(BASE, no LLM | DIRECT | THINKING): the paper's bar groups."""
    pid = _parse(planner)
    if pid is None:
        return ("OTHER", "")
    return (pid.base.upper(), "no LLM" if not pid.uses_llm else pid.mode.upper())


def _bars(planners: list[str]) -> list[_Bar]:
    """Bar positions: gaps between mode groups and wider gaps between bases (planners come in paper order)."""
    bars: list[_Bar] = []
    x = 0.0
    previous: tuple[str, str] | None = None
    for planner in planners:
        cluster = _cluster(planner)
        if previous is not None and cluster != previous:
            x += 0.6 if cluster[0] == previous[0] else 1.2
        pid = _parse(planner)
        component = pid.llm if pid else "other"
        tick = COMPONENT_ABBREV[component] if pid else planner
        bars.append(_Bar(planner, x, component, bool(pid and pid.uses_llm and pid.mode == "thinking"), tick))
        previous = cluster
        x += 1.0
    return bars


def _style_axis(ax, bars: list[_Bar]) -> None:
    ax.set_xticks([b.x for b in bars])
    ax.set_xticklabels([b.tick for b in bars], fontsize=7, rotation=0 if all(len(b.tick) <= 3 for b in bars) else 60)
    ax.set_xlim(bars[0].x - 0.8, bars[-1].x + 0.8)
    ax.spines[["top", "right"]].set_visible(False)
    clusters: dict[tuple[str, str], list[float]] = {}
    for b in bars:
        clusters.setdefault(_cluster(b.planner), []).append(b.x)
    bases: dict[str, list[float]] = {}
    for (base, mode), xs in clusters.items():
        ax.annotate(mode, ((min(xs) + max(xs)) / 2, 0), xycoords=("data", "axes fraction"), xytext=(0, -20),
                    textcoords="offset points", ha="center", va="top", fontsize=7)
        bases.setdefault(base, []).extend(xs)
    for base, xs in bases.items():
        ax.annotate(base, ((min(xs) + max(xs)) / 2, 0), xycoords=("data", "axes fraction"), xytext=(0, -31),
                    textcoords="offset points", ha="center", va="top", fontsize=7, fontweight="bold")


def _draw_bars(ax, bars: list[_Bar], heights: list[float], alphas: list[float] | None = None) -> None:
    for i, (b, h) in enumerate(zip(bars, heights)):
        colour = COMPONENT_COLOURS[b.component]
        ax.bar(b.x, h, width=0.8, color=colour, alpha=alphas[i] if alphas else 1.0,
               hatch="////" if b.thinking else None, edgecolor="white" if b.thinking else colour, linewidth=0.0)


def _component_legend(fig: Figure, bars_by_axis: list[list[_Bar]]) -> None:
    used = {b.component for bars in bars_by_axis for b in bars}
    handles = [Patch(color=COMPONENT_COLOURS[c], label=f"{COMPONENT_ABBREV[c]} = {'no LLM' if c == 'none' else c}")
               for c in LLM_COMPONENTS if c in used]
    if "other" in used:
        handles.append(Patch(color=COMPONENT_COLOURS["other"], label="other planner"))
    if any(b.thinking for bars in bars_by_axis for b in bars):
        handles.append(Patch(facecolor="#bbbbbb", hatch="////", edgecolor="white", label="THINKING"))
    fig.legend(handles=handles, loc="upper center", ncol=min(len(handles), 7), fontsize=7, frameon=False)


def _layout(fig: Figure) -> ConstrainedLayoutEngine:
    """The figure's layout engine (every figure here is made with layout="constrained")."""
    engine = fig.get_layout_engine()
    if not isinstance(engine, ConstrainedLayoutEngine):
        raise ValueError("figure has no constrained layout")
    return engine


def save_figure(fig: Figure, out_dir: Path, name: str, kind: str, key: str, title: str) -> FigureFile:
    png, pdf = out_dir / f"{name}.png", out_dir / f"{name}.pdf"
    fig.savefig(png, dpi=130)
    fig.set_layout_engine("none")  # keep the layout just computed: the PDF needs no second pass
    fig.savefig(pdf)
    log.debug("wrote %s and %s", png, pdf)
    return FigureFile(kind, key, title, png, pdf)


def _domain_figure(groups: list[Group], analysis: Analysis) -> tuple[Figure, list]:
    width = max(6.0, 0.32 * max(len(analysis.planners(g)) for g in groups) + 2.5)
    fig = Figure(figsize=(width, 2.5 * len(groups) + 0.6), layout="constrained")
    axes = fig.subplots(len(groups), 1, squeeze=False)[:, 0]
    return fig, list(axes)


def success_figure(analysis: Analysis, domain: str, out_dir: Path) -> FigureFile:
    groups = [g for g in analysis.groups if g.domain == domain]
    fig, axes = _domain_figure(groups, analysis)
    all_bars = []
    for ax, group in zip(axes, groups):
        rows = [analysis.find(analysis.success, group, p) for p in analysis.planners(group)]
        bars = _bars([r.planner for r in rows])
        _draw_bars(ax, bars, [r.rate for r in rows])
        for b, r in zip(bars, rows):
            ax.plot([b.x, b.x], r.ci, color="#555555", linewidth=0.8)
            ax.text(b.x, r.ci[1] + 0.03, r.letters, ha="center", va="bottom", fontsize=7)
        ax.set_ylim(0, 1.3)
        ax.set_yticks([0, 0.25, 0.5, 0.75, 1.0])
        ax.set_ylabel("success rate", fontsize=8)
        ax.set_title(f"{domain} \u00b7 {group.label}", fontsize=9, loc="left")
        _style_axis(ax, bars)
        all_bars.append(bars)
    _component_legend(fig, all_bars)
    _layout(fig).set(rect=(0, 0, 1, 0.93))
    return save_figure(fig, out_dir, f"success_{slug(domain)}", "success", domain,
                 f"Success rate with Wilson 95% intervals and compact letter display: {domain}")


def time_figure(analysis: Analysis, domain: str, out_dir: Path) -> FigureFile:
    groups = [g for g in analysis.groups if g.domain == domain]
    fig, axes = _domain_figure(groups, analysis)
    all_bars = []
    for ax, group in zip(axes, groups):
        rows = [analysis.find(analysis.time, group, p) for p in analysis.planners(group)]
        bars = _bars([r.planner for r in rows])
        top = max([r.mean_s for r in rows if r.mean_s is not None] or [1.0])
        _draw_bars(ax, bars, [r.mean_s or 0.0 for r in rows], [1.0 if r.in_test else 0.45 for r in rows])
        for b, r in zip(bars, rows):
            if r.n_solved == 0:
                ax.text(b.x, 0.02 * top, NONE_SOLVED_MARK, ha="center", va="bottom", fontsize=9, color="#d62728")
            else:
                ax.text(b.x, r.mean_s + 0.03 * top, r.letters if r.in_test else EXCLUDED_MARK,
                        ha="center", va="bottom", fontsize=7)
        ax.set_ylim(0, top * 1.25)
        ax.set_ylabel("mean time to solve (s)", fontsize=8)
        ax.set_title(f"{domain} \u00b7 {group.label}", fontsize=9, loc="left")
        _style_axis(ax, bars)
        all_bars.append(bars)
    _component_legend(fig, all_bars)
    _layout(fig).set(rect=(0, 0, 1, 0.93))
    return save_figure(fig, out_dir, f"time_{slug(domain)}", "time", domain,
                 f"Mean time to solve over successes ({EXCLUDED_MARK}: below {analysis.min_success:.0%} success, "
                 f"not tested; {NONE_SOLVED_MARK}: none solved): {domain}")


def failures_figure(analysis: Analysis, domain: str, out_dir: Path) -> FigureFile:
    groups = [g for g in analysis.groups if g.domain == domain]
    fig, axes = _domain_figure(groups, analysis)
    for ax, group in zip(axes, groups):
        rows = [analysis.find(analysis.failures, group, p) for p in analysis.planners(group)]
        bars = _bars([r.planner for r in rows])
        bottom = [0.0] * len(rows)
        for outcome in OUTCOMES:
            heights = [r.fractions[outcome] for r in rows]
            ax.bar([b.x for b in bars], heights, bottom=bottom, width=0.8, color=OUTCOME_COLOURS[outcome],
                   linewidth=0)
            bottom = [s + h for s, h in zip(bottom, heights)]
        ax.set_ylim(0, 1.0)
        ax.set_ylabel("fraction of runs", fontsize=8)
        ax.set_title(f"{domain} \u00b7 {group.label}", fontsize=9, loc="left")
        _style_axis(ax, bars)
    fig.legend(handles=[Patch(color=OUTCOME_COLOURS[o], label=OUTCOME_LABELS[o]) for o in OUTCOMES],
               loc="upper center", ncol=len(OUTCOMES), fontsize=7, frameon=False)
    _layout(fig).set(rect=(0, 0, 1, 0.93))
    return save_figure(fig, out_dir, f"failures_{slug(domain)}", "failures", domain, f"Outcome of every run: {domain}")


def line_style(planner: str) -> tuple[str, str]:
    pid = _parse(planner)
    if pid is None:
        return COMPONENT_COLOURS["other"], "-"
    styles = {("adaptive", False): "-", ("adaptive", True): "--", ("bilevel", False): "-.", ("bilevel", True): ":"}
    thinking = pid.uses_llm and pid.mode == "thinking"
    return COMPONENT_COLOURS[pid.llm], styles.get((pid.base, thinking), "-" if not thinking else "--")


def curves_figure(analysis: Analysis, domain: str, out_dir: Path) -> FigureFile:
    groups = [g for g in analysis.groups if g.domain == domain]
    fig = Figure(figsize=(4.2 * len(groups) + 2.2, 3.4), layout="constrained")
    axes = fig.subplots(1, len(groups), squeeze=False)[0]
    for ax, group in zip(axes, groups):
        by_planner = analysis.runs[group]
        horizon = max(max(r.time_limit_s, r.run_time_s) for seeds in by_planner.values() for r in seeds.values())
        for planner, seeds in by_planner.items():
            times = sorted(r.run_time_s for r in seeds.values() if r.outcome == "solved")
            xs = [0.0] + [t for t in times for _ in (0, 1)] + [horizon]
            ys = [0.0] + [v for i in range(len(times)) for v in (i / len(seeds), (i + 1) / len(seeds))]
            ys.append(ys[-1])
            colour, style = line_style(planner)
            ax.plot(xs, ys, color=colour, linestyle=style, linewidth=1.2, label=planner)
        ax.set_xlim(0, horizon or 1.0)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("time (s)", fontsize=8)
        ax.set_ylabel("fraction solved", fontsize=8)
        ax.set_title(f"{domain} \u00b7 {group.label}", fontsize=9, loc="left")
        ax.spines[["top", "right"]].set_visible(False)
    handles, labels = axes[0].get_legend_handles_labels()
    for ax in axes[1:]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="outside right upper", fontsize=6, frameon=False)
    return save_figure(fig, out_dir, f"curves_{slug(domain)}", "curves", domain,
                 f"Time to solve: fraction of runs solved within t seconds: {domain}")


def _compact(value: float) -> str:
    if value == 0:
        return "0"
    if abs(value) >= 1e5 or abs(value) < 1e-2:
        return f"{value:.1e}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")
    return f"{value:.3g}"


def heatmap_figure(analysis: Analysis, metric: str, out_dir: Path) -> FigureFile:
    import numpy as np

    title, log_scale, _ = METRICS[metric]
    domains = analysis.domains()
    panels = []
    for model in analysis.models():
        groups = {g.domain: g for g in analysis.groups if g.model == model}
        planners = sorted({p for g in groups.values() for p in analysis.planners(g)}, key=planner_sort_key)
        grid = np.full((len(planners), len(domains)), np.nan)  # NaN: planner not run on that domain
        for j, domain in enumerate(domains):
            for i, planner in enumerate(planners):
                row = analysis.find(analysis.metrics, groups[domain], planner) if domain in groups else None
                if row is not None and row.values.get(metric) is not None:
                    grid[i, j] = row.values[metric]
        panels.append((model, planners, grid))
    height = sum(0.22 * len(p[1]) + 1.0 for p in panels) + 0.3
    fig = Figure(figsize=(1.0 * len(domains) + 4.2, height), layout="constrained")
    axes = fig.subplots(len(panels), 1, squeeze=False, height_ratios=[len(p[1]) + 3 for p in panels])[:, 0]
    cmap = colormaps["viridis"].with_extremes(bad="#e6e6e6")
    masks = [~np.isfinite(grid) | ((grid <= 0) if log_scale else False) for _, _, grid in panels]
    values = np.concatenate([grid[~mask] for (_, _, grid), mask in zip(panels, masks)])  # one scale for all models
    if log_scale:
        low = float(values.min()) if values.size else 1.0
        high = float(values.max()) if values.size else 10.0
        norm: Normalize = LogNorm(vmin=low, vmax=high if high > low else low * 10)
    else:
        norm = Normalize(vmin=0, vmax=max(float(values.max()) if values.size else 1.0, 1e-9))
    for ax, (model, planners, grid), shown_mask in zip(axes, panels, masks):
        image = ax.imshow(np.ma.masked_where(shown_mask, grid), aspect="auto", cmap=cmap, norm=norm)
        for i, j in zip(*np.nonzero(np.isfinite(grid))):
            light_cell = shown_mask[i, j] or norm(grid[i, j]) > 0.6
            ax.text(j, i, _compact(float(grid[i, j])), ha="center", va="center", fontsize=6,
                    color="black" if light_cell else "white")
        ax.set_xticks(range(len(domains)))
        ax.set_xticklabels(domains, fontsize=7)
        ax.set_yticks(range(len(planners)))
        ax.set_yticklabels(planners, fontsize=6)
        ax.set_title(f"{title} \u00b7 {Group('', model).label}", fontsize=8, loc="left")
        fig.colorbar(image, ax=ax, shrink=0.9).ax.tick_params(which="both", labelsize=6)
    return save_figure(fig, out_dir, f"heatmap_{metric}", "heatmap", metric,
                 f"{title}, mean per run{' (log colour scale)' if log_scale else ''}; the engineered planners "
                 "(no LLM) are the same runs in every model's panel, shown there as that model's baselines")


def write_figures(analysis: Analysis, out_dir: Path) -> list[FigureFile]:
    """Every figure of the report, into out_dir; heatmaps only for metrics whose columns the source has."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for domain in analysis.domains():
        for draw in (success_figure, time_figure, failures_figure, curves_figure):
            files.append(draw(analysis, domain, out_dir))
    for metric in analysis.available_metrics:
        files.append(heatmap_figure(analysis, metric, out_dir))
    return files
