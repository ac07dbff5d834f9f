"""`llmtamp compare-studies A B`: two studies of the same grid side by side, cell by cell (planner x domain).

Made to set a replica (a study run here) against the reference's own runs (`llmtamp import-reference`), but any
two stores or CSVs will do. Per cell: each study's success rate with its Wilson 95 % interval, the difference
in points, Fisher's exact test on the two 2x2 counts (the studies' seeds are not paired: they are different
runs) with Holm's adjustment over every cell, median time of the solved runs, the shares of gave-up and timeout
runs, LLM calls and tokens per run (as the report counts them: runs ended by a token limit are left out of the
tokens). The headline counts the cells whose rates agree within `agree` (15 points by default) and those that
differ significantly. Written to OUT: comparison.md, comparison.html and the scatter plot (A's success against
B's, one point per cell with both intervals, the diagonal and the agreement band) as PNG and PDF.

A study holding several models for one planner needs `model_a` / `model_b` to say which one is compared; the
baselines (model "none") are always in.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass
from pathlib import Path

from matplotlib.figure import Figure
from scipy.stats import fisher_exact

from llmtamp.analysis.analyze import ALPHA, NO_MODEL, domain_sort_key, metric_value, planner_sort_key
from llmtamp.analysis.document import Block, Heading, Image, Paragraph, Table, to_html, to_markdown
from llmtamp.analysis.figures import COMPONENT_COLOURS, FigureFile, save_figure
from llmtamp.analysis.load import RunTable, load_runs
from llmtamp.analysis.report import fmt_p, fmt_seconds
from llmtamp.analysis.stats import holm, wilson_interval
from llmtamp.errors import ConfigError
from llmtamp.identity import PlannerId
from llmtamp.records import RunRecord

AGREE = 0.15


@dataclass(frozen=True)
class StudyCell:
    """One study's runs of one planner x domain, summarised."""

    runs: int
    solved: int
    ci: tuple[float, float]
    median_success_s: float | None
    gave_up: float
    timeout: float
    llm_calls: float
    tokens: float | None

    @property
    def rate(self) -> float:
        return self.solved / self.runs

    @classmethod
    def of(cls, runs: list[RunRecord]) -> "StudyCell":
        n = len(runs)
        solved = [r for r in runs if r.outcome == "solved"]
        tokens = [t for t in (metric_value(r, "tokens") for r in runs) if t is not None]
        return cls(n, len(solved), wilson_interval(len(solved), n),
                   statistics.median(r.run_time_s for r in solved) if solved else None,
                   sum(r.outcome == "gave_up" for r in runs) / n, sum(r.outcome == "timeout" for r in runs) / n,
                   sum(r.llm_calls for r in runs) / n, sum(tokens) / len(tokens) if tokens else None)


@dataclass
class CellComparison:
    planner: str
    domain: str
    a: StudyCell
    b: StudyCell
    p_value: float
    p_holm: float = 1.0

    @property
    def difference(self) -> float:
        """A's success rate minus B's."""
        return self.a.rate - self.b.rate

    def agrees(self, within: float = AGREE) -> bool:
        return abs(self.difference) <= within + 1e-12

    @property
    def significant(self) -> bool:
        return self.p_holm < ALPHA


@dataclass
class StudyComparison:
    cells: list[CellComparison]
    only_a: list[tuple[str, str]]  # cells one study has and the other lacks
    only_b: list[tuple[str, str]]
    agree: float = AGREE

    def headline(self) -> str:
        n = len(self.cells)
        agree = sum(c.agrees(self.agree) for c in self.cells)
        significant = sum(c.significant for c in self.cells)
        return (f"{agree} of {n} cells ({agree / n:.0%}) agree within {self.agree * 100:.0f} points; {significant} "
                f"differ significantly (Fisher exact, Holm-adjusted p < {ALPHA})")


def _cells(table: RunTable, model: str | None, which: str) -> dict[tuple[str, str], list[RunRecord]]:
    chosen = [r for r in table.records if r.model == NO_MODEL or model is None or r.model == model]
    out: dict[tuple[str, str], list[RunRecord]] = {}
    models: dict[tuple[str, str], set[str]] = {}
    for r in chosen:
        out.setdefault((r.planner, r.domain), []).append(r)
        models.setdefault((r.planner, r.domain), set()).add(r.model)
    for (planner, domain), names in models.items():
        if len(names) > 1:
            raise ConfigError(f"study {which} ({table.source}) has {planner} on {domain} with several models "
                              f"({', '.join(sorted(names))}): choose one with --model-{which.lower()}")
    if model is not None and not any(r.model == model for r in chosen):
        raise ConfigError(f"study {which} ({table.source}) has no runs of model {model!r}")
    return out


def compare_studies(a: RunTable, b: RunTable, *, model_a: str | None = None, model_b: str | None = None,
                    agree: float = AGREE) -> StudyComparison:
    """Every planner x domain both studies ran, compared; ConfigError when they share none."""
    cells_a, cells_b = _cells(a, model_a, "A"), _cells(b, model_b, "B")
    common = sorted(set(cells_a) & set(cells_b), key=lambda k: (planner_sort_key(k[0]), domain_sort_key(k[1])))
    if not common:
        raise ConfigError(f"{a.source} and {b.source} share no planner x domain cell")
    out = []
    for planner, domain in common:
        sa, sb = StudyCell.of(cells_a[(planner, domain)]), StudyCell.of(cells_b[(planner, domain)])
        _, p = fisher_exact([[sa.solved, sa.runs - sa.solved], [sb.solved, sb.runs - sb.solved]])
        out.append(CellComparison(planner, domain, sa, sb, float(p)))
    for c, adjusted in zip(out, holm([c.p_value for c in out])):
        c.p_holm = adjusted
    return StudyComparison(out, sorted(set(cells_a) - set(cells_b)), sorted(set(cells_b) - set(cells_a)), agree)


# ---- output -------------------------------------------------------------------------------------------------
def _rate(cell: StudyCell) -> str:
    return f"{cell.rate:.2f} [{cell.ci[0]:.2f}, {cell.ci[1]:.2f}] ({cell.solved}/{cell.runs})"


def _pair(x: float | None, y: float | None, fmt: str) -> str:
    show = lambda v: "—" if v is None else format(v, fmt)  # noqa: E731 - a local shorthand
    return f"{show(x)} / {show(y)}"


def table_blocks(comparison: StudyComparison, label_a: str, label_b: str) -> Table:
    rows = []
    for c in comparison.cells:
        rows.append([
            c.planner, c.domain, _rate(c.a), _rate(c.b), f"{c.difference * 100:+.0f}", fmt_p(c.p_holm),
            "yes" if c.significant else "", "yes" if c.agrees(comparison.agree) else "",
            f"{fmt_seconds(c.a.median_success_s)} / {fmt_seconds(c.b.median_success_s)}",
            _pair(c.a.gave_up, c.b.gave_up, ".2f"), _pair(c.a.timeout, c.b.timeout, ".2f"),
            _pair(c.a.llm_calls, c.b.llm_calls, ".1f"), _pair(c.a.tokens, c.b.tokens, ".0f"),
        ])
    header = ["planner", "domain", f"success {label_a} [95% CI]", f"success {label_b} [95% CI]", "diff (points)",
              "Holm p", "significant", f"within {comparison.agree * 100:.0f}", "median success time (s) A / B",
              "gave up A / B", "timeout A / B", "LLM calls per run A / B", "tokens per run A / B"]
    return Table(header, rows, [False, False, False, False, True, True, False, False, True, True, True, True, True])


def scatter_figure(comparison: StudyComparison, label_a: str, label_b: str, out_dir: Path) -> FigureFile:
    fig = Figure(figsize=(6.4, 6.0), layout="constrained")
    ax = fig.subplots()
    band = comparison.agree
    ax.fill_between([0, 1], [-band, 1 - band], [band, 1 + band], color="#dddddd", alpha=0.6, lw=0,
                    label=f"within {band * 100:.0f} points")
    ax.plot([0, 1], [0, 1], color="#555555", lw=0.8, ls="--", label="same success")
    seen: set[str] = set()
    for c in comparison.cells:
        pid = PlannerId.parse(c.planner.split("@", 1)[0])
        colour = COMPONENT_COLOURS.get(pid.llm, COMPONENT_COLOURS["other"])
        x, y = c.b.rate, c.a.rate
        ax.errorbar(x, y, xerr=[[x - c.b.ci[0]], [c.b.ci[1] - x]], yerr=[[y - c.a.ci[0]], [c.a.ci[1] - y]],
                    fmt="o" if pid.base == "adaptive" else "s", ms=4, color=colour, ecolor=colour, elinewidth=0.6,
                    alpha=0.85, mfc=colour if not c.significant else "white",
                    label=(pid.llm if pid.llm != "none" else "no LLM") if pid.llm not in seen else None)
        seen.add(pid.llm)
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.03, 1.03)
    ax.set_aspect("equal")
    ax.set_xlabel(f"success rate, {label_b}")
    ax.set_ylabel(f"success rate, {label_a}")
    ax.set_title("one point per planner x domain (circles ADAPTIVE, squares BILEVEL;\nhollow: significant difference)",
                 fontsize=8)
    ax.legend(fontsize=7, loc="upper left", frameon=False)
    return save_figure(fig, out_dir, "studies_scatter", "scatter", "studies", "Success per cell, A against B")


def write_comparison(source_a: str | Path, source_b: str | Path, out_dir: str | Path, *, label_a: str | None = None,
                     label_b: str | None = None, model_a: str | None = None, model_b: str | None = None,
                     agree: float = AGREE) -> StudyComparison:
    """Compare two stores (or CSVs) and write comparison.md / .html and the scatter plot into `out_dir`."""
    if not 0 < agree < 1:
        raise ConfigError(f"the agreement band must lie in (0, 1), not {agree}")
    comparison = compare_studies(load_runs(source_a), load_runs(source_b), model_a=model_a, model_b=model_b,
                                 agree=agree)
    la, lb = label_a or Path(source_a).stem, label_b or Path(source_b).stem
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figure = scatter_figure(comparison, la, lb, out)
    blocks: list[Block] = [
        Heading(1, f"{la} (A) against {lb} (B)"),
        Paragraph(comparison.headline()),
        Paragraph(f"A: {source_a}. B: {source_b}. Success with Wilson 95 % intervals; the difference is A minus B "
                  "in points; Fisher's exact test per cell, Holm-adjusted over the cells. Median time over solved runs; "
                  "tokens per run leave out runs ended by a token limit."),
        Image(figure.png.name, "success per cell, A against B", figure.pdf.name),
        table_blocks(comparison, la, lb),
    ]
    for label, missing in ((la, comparison.only_b), (lb, comparison.only_a)):
        if missing:
            blocks.append(Paragraph(f"Not in {label}: " + ", ".join(f"{p} on {d}" for p, d in missing)))
    (out / "comparison.md").write_text(to_markdown(blocks), encoding="utf-8")
    (out / "comparison.html").write_text(to_html(blocks, f"{la} against {lb}"), encoding="utf-8")
    return comparison
