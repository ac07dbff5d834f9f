"""`llmtamp report`: tables, tests, letters and figures of a store or CSV as report.md, report.html, stats.json."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

from llmtamp.analysis.analyze import FLOPS_NOTE, INTEGRATION_CHECK_MODELS, METRICS, Analysis, Group, PairTest, analyze
from llmtamp.analysis.document import Block, Bullets, Details, Heading, Image, Paragraph, Table, to_html, to_markdown
from llmtamp.analysis.load import load_runs
from llmtamp.metrics import total_tokens
from llmtamp.records import OUTCOMES, RunRecord

if TYPE_CHECKING:  # figures imports matplotlib: only load it when drawing
    from llmtamp.analysis.figures import FigureFile

log = logging.getLogger(__name__)

FIGURES_DIR = "figures"


def write_report(source: str | Path, out_dir: str | Path, *, write_json: bool = True) -> Path:
    """Analyse a results store (SQLite) or CSV and write the report into out_dir.

    Writes ``report.md``, ``report.html``, the figures (PDF and PNG) under ``figures/`` and, when
    `write_json`, ``stats.json`` (schema in `stats_json`). Returns the path of ``report.md``.
    Raises ConfigError / ParseError / ValidationError (all LlmTampError) on bad input.
    """
    from llmtamp.analysis.figures import write_figures

    out = Path(out_dir)
    table = load_runs(source)
    analysis = analyze(table)
    figures = write_figures(analysis, out / FIGURES_DIR)
    from llmtamp.analysis.provenance import what_ran
    from llmtamp.analysis.sensitivity import sensitivity_blocks

    sensitivity = sensitivity_blocks(table.records, out / FIGURES_DIR, FIGURES_DIR)
    blocks = report_blocks(analysis, figures, what_ran(table, out)) + sensitivity
    _remove_stale_figures(out / FIGURES_DIR, blocks)
    md = out / "report.md"
    md.write_text(to_markdown(blocks), encoding="utf-8")
    (out / "report.html").write_text(to_html(blocks, "llmtamp report"), encoding="utf-8")
    if write_json:
        (out / "stats.json").write_text(json.dumps(stats_json(analysis), indent=1) + "\n", encoding="utf-8")
    log.info("report of %d runs written to %s", len(table.records), out)
    return md


def _remove_stale_figures(figures_dir: Path, blocks: list[Block]) -> None:
    """Delete figures an earlier report left in the folder that this one does not show (another domain, a
    metric no longer there), so the folder and `N figures` hold only this report's."""
    shown: set[str] = set()

    def walk(items: list[Block]) -> None:
        for b in items:
            if isinstance(b, Image):
                shown.update(Path(p).name for p in (b.src, b.link) if p)
            elif isinstance(b, Details):
                walk(b.blocks)

    walk(blocks)
    for path in list(figures_dir.glob("*.png")) + list(figures_dir.glob("*.pdf")):
        if path.name not in shown:
            path.unlink(missing_ok=True)


def stats_json(analysis: Analysis) -> dict[str, list[dict[str, Any]]]:
    """The stable stats.json contract: success rows, time rows, and every pairwise test (raw and Holm p).

    `model` is the comparison group's model, so a no-LLM baseline appears once per LLM model of its domain.
    success: `ci` is the Wilson 95% interval. time: `mean_s`/`median_s` over successes (null if none);
    `letters` is "" for planners left out of the test (`in_test` false). pairs: `statistic` is
    min(n10, n01) for the exact McNemar test ("success") and the Wilcoxon W = min(W+, W-) ("time");
    `p_holm` is Holm-adjusted over all pairs of that (domain, model, metric); `significant` is p_holm <= 0.05.
    """
    return {
        "success": [
            {"domain": r.domain, "model": r.model, "planner": r.planner, "n": r.n, "solved": r.solved,
             "rate": r.rate, "ci": [r.ci[0], r.ci[1]], "letters": r.letters}
            for r in analysis.success
        ],
        "time": [
            {"domain": r.domain, "model": r.model, "planner": r.planner, "n_solved": r.n_solved,
             "mean_s": r.mean_s, "median_s": r.median_s, "in_test": r.in_test, "letters": r.letters}
            for r in analysis.time
        ],
        "pairs": [
            {"metric": p.metric, "domain": p.domain, "model": p.model, "a": p.a, "b": p.b,
             "statistic": p.statistic, "p_raw": p.p_raw, "p_holm": p.p_holm, "significant": p.significant}
            for p in analysis.pairs
        ],
    }


def fmt_rate(x: float) -> str:
    return f"{x:.3f}"


def fmt_seconds(x: float | None) -> str:
    return "" if x is None else f"{x:.2f}"


def fmt_p(p: float) -> str:
    return f"{p:.4g}"


def fmt_metric(x: float | None) -> str:
    if x is None:
        return ""
    return f"{x:.3e}" if abs(x) >= 1e6 else f"{x:.2f}"


def _pairs_table(tests: list[PairTest], metric: str) -> Table:
    better = ("only a solved", "only b solved") if metric == "success" else ("a faster", "b faster")
    paired = "seeds paired" if metric == "success" else "joint successes"
    stat = "min(n10, n01)" if metric == "success" else "W"
    return Table(
        ["a", "b", paired, *better, stat, "p", "Holm p", "significant"],
        [[t.a, t.b, str(t.n_paired), str(t.a_better), str(t.b_better), f"{t.statistic:g}", fmt_p(t.p_raw),
          fmt_p(t.p_holm), "yes" if t.significant else "no"] for t in tests],
        [False, False, True, True, True, True, True, True, False],
    )


def _tests_blocks(analysis: Analysis, tests: list[PairTest], metric: str, name: str) -> list[Block]:
    if not tests:
        return [Paragraph(f"No {name} comparisons (fewer than two planners in the test).")]
    significant = [t for t in tests if t.significant]
    blocks: list[Block] = [Paragraph(f"{name}: {len(significant)} of {len(tests)} pairs significantly different "
                                     f"(Holm-adjusted p <= {analysis.alpha:g}).")]
    if significant:
        blocks.append(_pairs_table(significant, metric))
    blocks.append(Details(f"All {len(tests)} {name} pairs", [_pairs_table(tests, metric)]))
    return blocks


def _group_blocks(analysis: Analysis, group: Group) -> list[Block]:
    planners = analysis.planners(group)
    success = [analysis.row(analysis.success, group, p) for p in planners]
    time = [analysis.row(analysis.time, group, p) for p in planners]
    failures = [analysis.row(analysis.failures, group, p) for p in planners]
    metrics = [analysis.row(analysis.metrics, group, p) for p in planners]
    blocks: list[Block] = [
        Heading(3, f"{group.domain} · {group.label}"),
        Heading(4, "Success rate"),
        Table(["planner", "runs", "solved", "rate", "95% CI (Wilson)", "letters"],
              [[r.planner, str(r.n), str(r.solved), fmt_rate(r.rate), f"[{fmt_rate(r.ci[0])}, {fmt_rate(r.ci[1])}]",
                r.letters] for r in success],
              [False, True, True, True, True, False]),
        *_tests_blocks(analysis, analysis.group_pairs(group, "success"), "success", "Exact McNemar"),
        Heading(4, "Time to solve (successful runs)"),
        Table(["planner", "solved", "mean (s)", "median (s)", "in test", "letters"],
              [[r.planner, str(r.n_solved), fmt_seconds(r.mean_s), fmt_seconds(r.median_s),
                "yes" if r.in_test else ("no (none solved)" if r.n_solved == 0 else "no (below threshold)"),
                r.letters] for r in time],
              [False, True, True, True, False, False]),
        *_tests_blocks(analysis, analysis.group_pairs(group, "time"), "time", "Wilcoxon signed-rank"),
        Heading(4, "Outcomes (fraction of runs)"),
        Table(["planner", "runs", *[o.replace("_", " ") for o in OUTCOMES]],
              [[r.planner, str(r.n), *[fmt_rate(r.fractions[o]) for o in OUTCOMES]] for r in failures],
              [False] + [True] * (len(OUTCOMES) + 1)),
    ]
    if analysis.available_metrics:
        blocks += [
            Heading(4, "Usage (mean per run)"),
            *([Paragraph(FLOPS_NOTE)] if "flops" in analysis.available_metrics else []),
            Table(["planner", *[METRICS[m][0] for m in analysis.available_metrics]],
                  [[r.planner, *[fmt_metric(r.values[m]) for m in analysis.available_metrics]] for r in metrics],
                  [False] + [True] * len(analysis.available_metrics)),
        ]
    return blocks


def _check_blocks(checks: list[RunRecord]) -> list[Block]:
    """The integration-check runs, one row each: did the model load, answer, and how did the run end."""
    models = sorted({r.model for r in checks})
    return [
        Heading(2, "Integration check (not compared)"),
        Paragraph(f"Runs on {', '.join(f'{m} ({INTEGRATION_CHECK_MODELS[m]})' for m in models)} check that the LLM "
                  "components run end to end on a model in this process: it loads, reads the prompts and answers. "
                  "This model writes coherent text, not plans, so these runs are no result and are left out of "
                  "every comparison, note and figure below."),
        Table(["planner", "domain", "model", "seed", "outcome", "LLM calls", "tokens", "run time (s)", "error"],
              [[r.planner, r.domain, r.model, str(r.seed), r.outcome, str(r.llm_calls), str(total_tokens(r)),
                fmt_seconds(r.run_time_s), r.error[:120]] for r in sorted(checks, key=lambda r: r.run_id)],
              [False, False, False, True, False, True, True, True, False]),
    ]


def _image(figure: FigureFile) -> Image:
    return Image(f"{FIGURES_DIR}/{figure.png.name}", figure.title, f"{FIGURES_DIR}/{figure.pdf.name}")


def report_blocks(analysis: Analysis, figures: list[FigureFile], header: list[Block] | None = None) -> list[Block]:
    """The report as a document; figures are linked from the figures/ folder next to it. `header`: the "What
    was run" section (provenance.what_ran), placed after the one-line summary."""
    table = analysis.table
    planners = sorted({r.planner for r in table.records})
    blocks: list[Block] = [
        Heading(1, "llmtamp report"),
        Paragraph(f"{len(table.records)} runs, {len(analysis.domains())} domain(s), {len(planners)} planner(s), "
                  f"models: {', '.join(analysis.models())}."),
        *(header or []),
        Heading(2, "Method"),
        Paragraph(
            "Every recorded run counts, a run that ended in an error as a failure; "
            "success rates with Wilson 95% intervals; for every pair of planners within a (domain, model), "
            "the exact two-sided McNemar test on the runs paired by seed (p = 1 without discordant pairs); "
            f"times are over successful runs, compared by the paired Wilcoxon signed-rank test on the seeds both "
            f"planners solved, only among planners with success rate >= {analysis.min_success:.0%}. "
            f"p-values are Holm-adjusted over all pairs of a (domain, model) and metric; alpha = {analysis.alpha:g}. "
            "Planners that share a letter are not significantly different; 'a' marks the best performer's group. "
            "No-LLM baselines (model 'none') appear in every model's comparison of their domain."),
    ]
    if any(m.startswith("sim:") for m in analysis.models()):
        blocks.append(Paragraph(
            "Models named sim:... are the SIMULATED LLM (llmtamp.sim): a local server that plans with Fast Downward "
            "and proposes values from the prompt text, with the error rates in its name. Their rows show what the "
            "planners do with such answers; they are not results of any real language model."))
    if analysis.notes:
        blocks += [Heading(2, "Notes"), Bullets(list(analysis.notes))]
    if analysis.checks:
        blocks += _check_blocks(analysis.checks)
    for domain in analysis.domains():
        blocks.append(Heading(2, f"Domain {domain}"))
        for group in (g for g in analysis.groups if g.domain == domain):
            blocks += _group_blocks(analysis, group)
        blocks.append(Heading(3, f"Figures: {domain}"))
        blocks += [_image(f) for f in figures if f.key == domain and f.kind != "heatmap"]
    heatmaps = [f for f in figures if f.kind == "heatmap"]
    if heatmaps:
        blocks.append(Heading(2, "Heatmaps"))
        blocks += [_image(f) for f in heatmaps]
        if any(f.key == "flops" for f in heatmaps):
            blocks.append(Paragraph(FLOPS_NOTE))
    return blocks
