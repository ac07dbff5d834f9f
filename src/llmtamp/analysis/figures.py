"""The paper's figures (plus time-to-solve curves), each written as PDF and PNG.

Figures are built on `matplotlib.figure.Figure` directly, never through pyplot, so no GUI backend is
touched and nothing global changes in the calling process (PNG is drawn by Agg).

Every planner has one colour and line style in every figure (`line_style`): the hue is its LLM component (the
paper's bar colours), the shade its base (ADAPTIVE dark, BILEVEL light), and THINKING is hatched or dashed.
Before a figure is saved, `save_figure` wraps titles that would run past their axes and `layout_problems`
checks that every text and legend lies inside the canvas and no legend covers a title (a figure that still
fails is written, with a warning naming what does not fit).
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from matplotlib import colormaps
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from llmtamp.analysis.analyze import FLOPS_SHORT, METRICS, Analysis, Group, planner_sort_key
from llmtamp.errors import ConfigError
from llmtamp.identity import LLM_COMPONENTS, PlannerId
from llmtamp.records import OUTCOMES

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.backend_bases import RendererBase
    from matplotlib.text import Text
    from matplotlib.transforms import Bbox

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
# (ADAPTIVE, BILEVEL) shades of each component's hue; other bases (FOCUSED, INCREMENTAL) take BILEVEL's
PLANNER_SHADES = {
    "none": ("#262626", "#8c8c8c"),
    "pddl": ("#1f77b4", "#74b3e0"),
    "poses": ("#e6720b", "#fdb56b"),
    "pddl+poses": ("#2ca02c", "#8fd17f"),
    "integrated": ("#d62728", "#f59090"),
    "model": ("#9467bd", "#c4aee0"),
}
ENGINEERED_STYLES = {"adaptive": ("#262626", "-"), "bilevel": ("#8c8c8c", "-."), "focused": ("#555555", "--"),
                     "incremental": ("#b5b5b5", ":")}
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
    problems: tuple[str, ...] = ()  # what layout_problems found (empty: everything fits)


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


def _style_axis(ax: Axes, bars: list[_Bar]) -> None:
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


def _draw_bars(ax: Axes, bars: list[_Bar], heights: list[float], alphas: list[float] | None = None) -> None:
    for i, (b, h) in enumerate(zip(bars, heights)):
        colour = line_style(b.planner)[0]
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
    if any(_cluster(b.planner)[0] not in ("ADAPTIVE", "OTHER") for bars in bars_by_axis for b in bars):
        handles.append(Patch(color=PLANNER_SHADES["none"][1], label="lighter shade = BILEVEL"))
    top_legend(fig, handles)


def top_legend(fig: Figure, handles: list) -> None:
    """A legend above the axes, as many columns as fit the figure's width (constrained layout makes room)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    width = fig.bbox.width
    for ncol in range(len(handles), 0, -1):
        rows = -(-len(handles) // ncol)  # matplotlib fills columns: order them so that the rows read in order
        ordered = [handles[j + k * ncol] for j in range(ncol) for k in range(rows) if j + k * ncol < len(handles)]
        legend = fig.legend(handles=ordered, loc="outside upper center", ncol=ncol, fontsize=7, frameon=False)
        if ncol == 1 or legend.get_window_extent(renderer).width <= 0.98 * width:
            return
        legend.remove()


def _wrap(text: str, chars: int) -> str:
    """`text` on lines of at most about `chars` characters, broken after spaces and commas (model names)."""
    lines, line = [], ""
    for token in re.split(r"(?<=[ ,])", text):
        if line and len(line) + len(token) > chars:
            lines.append(line.rstrip())
            line = ""
        line += token
    return "\n".join(lines + [line.rstrip()])


def _axes_titles(ax: Axes) -> list[Text]:
    """The title artists of an axes that hold text (left, centre or right)."""
    from matplotlib.text import Text

    texts = {ax.get_title(loc) for loc in ("left", "center", "right")} - {""}
    return [c for c in ax.get_children() if isinstance(c, Text) and c.get_text() in texts]


def _suptitle(fig: Figure) -> Text | None:
    """The artist of the figure's suptitle, or None (suptitles are among the figure's texts)."""
    return next((t for t in fig.texts if fig.get_suptitle() and t.get_text() == fig.get_suptitle()), None)


def _fit_titles(fig: Figure, renderer: RendererBase) -> bool:
    """Wrap every axes title that runs past its axes (or the canvas) and a suptitle wider than the canvas;
    True if one changed (the layout must then be drawn again)."""
    changed = False
    for ax in fig.axes:
        for title in _axes_titles(ax):
            text = title.get_text()
            box = title.get_window_extent(renderer)
            room = min(ax.get_window_extent(renderer).x1, fig.bbox.x1) - box.x0
            if box.width > room + 1 and room > 0:
                flat = text.replace("\n", "")
                title.set_text(_wrap(flat, max(8, int(len(flat) * room / box.width) - 1)))
                changed = True
    suptitle = _suptitle(fig)
    if suptitle is not None and suptitle.get_window_extent(renderer).width > fig.bbox.width:
        flat = suptitle.get_text().replace("\n", "")
        suptitle.set_text(_wrap(flat, int(len(flat) * fig.bbox.width / suptitle.get_window_extent(renderer).width) - 2))
        changed = True
    return changed


def layout_problems(fig: Figure, drawn: bool = False) -> list[str]:
    """What does not fit: a text or legend outside the canvas, or a legend over a title or an axes (`drawn`:
    the figure's Agg canvas holds its current layout, no need to draw it again)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    canvas = fig.canvas
    if not drawn or not isinstance(canvas, FigureCanvasAgg):
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
    renderer = canvas.get_renderer()
    frame = fig.bbox.padded(1.0)
    problems = []

    def outside(box: Bbox | None) -> bool:  # None: an axes that draws nothing
        return box is not None and (box.x0 < frame.x0 or box.x1 > frame.x1 or box.y0 < frame.y0 or box.y1 > frame.y1)

    for ax in fig.axes:  # its tight box holds what it draws: ticks and their labels, titles, texts, annotations
        if ax.get_visible() and outside(ax.get_tightbbox(renderer)):
            problems.append(f"the axes {ax.get_title(loc='left') or ax.get_title()!r} (its labels) runs past the canvas")
        low, high = sorted(ax.get_xlim())
        ticks = [t.get_window_extent(renderer) for t in ax.xaxis.get_ticklabels(which="both")
                 if ax.get_visible() and t.get_visible() and t.get_text() and low <= t.get_position()[0] <= high]
        ticks.sort(key=lambda b: b.x0)
        if any(a.x1 > b.x0 for a, b in zip(ticks, ticks[1:])):
            problems.append(f"tick labels of the axes {ax.get_title(loc='left')!r} overlap")
    for text in [*fig.texts, *(t for lg in fig.legends for t in lg.get_texts())]:  # suptitle, supxlabel too
        if isinstance(text, Text) and text.get_text().strip() and outside(text.get_window_extent(renderer)):
            problems.append(f"text {text.get_text()!r} outside the canvas")
    titles = [t for ax in fig.axes for t in _axes_titles(ax)]
    titles += [t for t in (_suptitle(fig),) if t is not None]
    for legend in fig.legends:
        box = legend.get_window_extent(renderer)
        if outside(box):
            problems.append("a legend runs past the canvas")
        for t in titles:
            if box.overlaps(t.get_window_extent(renderer)):
                problems.append(f"a legend covers the title {t.get_text()!r}")
        for ax in fig.axes:
            if box.overlaps(ax.get_window_extent(renderer)):
                problems.append("a legend covers an axes")
    return problems


def save_figure(fig: Figure, out_dir: Path, name: str, kind: str, key: str, title: str) -> FigureFile:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    drawn = False
    for _ in range(3):  # wrapping a title changes the layout: draw again
        canvas.draw()
        drawn = not _fit_titles(fig, canvas.get_renderer())
        if drawn:
            break
    problems = layout_problems(fig, drawn)
    if problems:
        log.warning("figure %s: %s", name, "; ".join(problems))
    png, pdf = out_dir / f"{name}.png", out_dir / f"{name}.pdf"
    fig.savefig(png, dpi=130)
    fig.set_layout_engine("none")  # keep the layout just computed: the PDF needs no second pass
    fig.savefig(pdf)
    log.debug("wrote %s and %s", png, pdf)
    return FigureFile(kind, key, title, png, pdf, tuple(problems))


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
        rows = [analysis.row(analysis.success, group, p) for p in analysis.planners(group)]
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
    return save_figure(fig, out_dir, f"success_{slug(domain)}", "success", domain,
                 f"Success rate with Wilson 95% intervals and compact letter display: {domain}")


def time_figure(analysis: Analysis, domain: str, out_dir: Path) -> FigureFile:
    groups = [g for g in analysis.groups if g.domain == domain]
    fig, axes = _domain_figure(groups, analysis)
    all_bars = []
    for ax, group in zip(axes, groups):
        rows = [analysis.row(analysis.time, group, p) for p in analysis.planners(group)]
        bars = _bars([r.planner for r in rows])
        top = max([r.mean_s for r in rows if r.mean_s is not None] or [1.0])
        _draw_bars(ax, bars, [r.mean_s or 0.0 for r in rows], [1.0 if r.in_test else 0.45 for r in rows])
        for b, r in zip(bars, rows):
            if r.mean_s is None:  # no run solved (n_solved == 0)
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
    return save_figure(fig, out_dir, f"time_{slug(domain)}", "time", domain,
                 f"Mean time to solve over successes ({EXCLUDED_MARK}: below {analysis.min_success:.0%} success, "
                 f"not tested; {NONE_SOLVED_MARK}: none solved): {domain}")


def failures_figure(analysis: Analysis, domain: str, out_dir: Path) -> FigureFile:
    groups = [g for g in analysis.groups if g.domain == domain]
    fig, axes = _domain_figure(groups, analysis)
    for ax, group in zip(axes, groups):
        rows = [analysis.row(analysis.failures, group, p) for p in analysis.planners(group)]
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
    top_legend(fig, [Patch(color=OUTCOME_COLOURS[o], label=OUTCOME_LABELS[o]) for o in OUTCOMES])
    return save_figure(fig, out_dir, f"failures_{slug(domain)}", "failures", domain, f"Outcome of every run: {domain}")


def line_style(planner: str) -> tuple[str, str]:
    """(colour, line style) of a planner, the same in every figure: hue = component, shade = base, dashes =
    THINKING (and BILEVEL dash-dots, so the two bases differ without colour too)."""
    pid = _parse(planner)
    if pid is None:
        return COMPONENT_COLOURS["other"], "-"
    styles = {("adaptive", False): "-", ("adaptive", True): "--", ("bilevel", False): "-.", ("bilevel", True): ":"}
    thinking = pid.uses_llm and pid.mode == "thinking"
    if not pid.uses_llm:
        return ENGINEERED_STYLES.get(pid.base, (COMPONENT_COLOURS["other"], "-"))
    colour = PLANNER_SHADES[pid.llm][0 if pid.base == "adaptive" else 1]
    return colour, styles.get((pid.base, thinking), "-" if not thinking else "--")


CURVE_COLUMNS = 3  # panels per row of the time-to-solve figure
LOG_TIME_SPAN = 20.0  # a time axis spanning more than this ratio (horizon / fastest solve) is drawn log-scaled


def curves_figure(analysis: Analysis, domain: str, out_dir: Path) -> FigureFile:
    groups = [g for g in analysis.groups if g.domain == domain]
    cols = min(len(groups), CURVE_COLUMNS)
    rows = -(-len(groups) // cols)
    n_planners = len({p for g in groups for p in analysis.runs[g]})
    fig = Figure(figsize=(3.9 * cols + 2.4, max(3.0 * rows + 0.3, 0.17 * n_planners + 0.5)), layout="constrained")
    axes = list(fig.subplots(rows, cols, squeeze=False).flat)
    for ax in axes[len(groups):]:
        ax.set_visible(False)
    log_axes = False
    for ax, group in zip(axes, groups):
        by_planner = analysis.runs[group]
        horizon = max(max(r.time_limit_s, r.run_time_s) for seeds in by_planner.values() for r in seeds.values())
        solved = [r.run_time_s for seeds in by_planner.values() for r in seeds.values()
                  if r.outcome == "solved" and r.run_time_s > 0]
        start = 0.0
        if solved and horizon / min(solved) > LOG_TIME_SPAN:  # times span decades: a linear axis crowds them
            start, log_axes = min(solved) / 1.5, True
            ax.set_xscale("log")
            ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))  # 1 2 5 10 20 50 ... seconds
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
        for planner, seeds in by_planner.items():
            times = sorted(max(r.run_time_s, start) for r in seeds.values() if r.outcome == "solved")
            xs = [start] + [t for t in times for _ in (0, 1)] + [horizon]
            ys = [0.0] + [v for i in range(len(times)) for v in (i / len(seeds), (i + 1) / len(seeds))]
            ys.append(ys[-1])
            colour, style = line_style(planner)
            ax.plot(xs, ys, color=colour, linestyle=style, linewidth=1.3, label=planner)
        ax.set_xlim(start, horizon or 1.0)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("time (s, log scale)" if ax.get_xscale() == "log" else "time (s)", fontsize=8)
        ax.set_ylabel("fraction solved", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(f"{domain} \u00b7 {group.label}", fontsize=8, loc="left")
        ax.spines[["top", "right"]].set_visible(False)
    handles, labels = [], []
    for ax in axes[:len(groups)]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    order = sorted(range(len(labels)), key=lambda i: planner_sort_key(labels[i]))
    fig.legend([handles[i] for i in order], [labels[i] for i in order], loc="outside right upper", fontsize=7,
               frameon=False)
    return save_figure(fig, out_dir, f"curves_{slug(domain)}", "curves", domain,
                       f"Time to solve: fraction of runs solved within t seconds"
                       f"{' (log time axis where times span decades)' if log_axes else ''}: {domain}")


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
    if metric == "flops":  # what the number counts, on the figure itself
        fig.supxlabel(FLOPS_SHORT, fontsize=6, color="#444444")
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
