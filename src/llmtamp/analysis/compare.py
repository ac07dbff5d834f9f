"""`llmtamp compare`: two planners side by side in every (domain, model) both ran, with their tests.

The p-values are the report's: Holm-adjusted over all pairs of the group, not just this one pair.
"""

from __future__ import annotations

from llmtamp.analysis.analyze import Analysis, Group, PairTest
from llmtamp.analysis.report import fmt_p, fmt_rate, fmt_seconds
from llmtamp.errors import ConfigError


def _pair(analysis: Analysis, group: Group, metric: str, a: str, b: str) -> tuple[PairTest | None, bool]:
    """The test of a and b in this group, and whether it is stored the other way round."""
    for t in analysis.group_pairs(group, metric):
        if (t.a, t.b) == (a, b):
            return t, False
        if (t.a, t.b) == (b, a):
            return t, True
    return None, False


def _verdict(t: PairTest) -> str:
    return "significant" if t.significant else "not significant"


def compare_text(analysis: Analysis, a: str, b: str, domains: list[str] | None = None) -> str:
    """Side-by-side text for planners a and b; ConfigError if they never ran in the same (domain, model)."""
    if a == b:
        raise ConfigError("compare needs two different planners")
    known = sorted({p for g in analysis.groups for p in analysis.planners(g)})
    for name in (a, b):
        if name not in known:
            raise ConfigError(f"planner {name!r} is not in {analysis.table.source} (planners: {', '.join(known)})")
    groups = [g for g in analysis.groups if a in analysis.runs[g] and b in analysis.runs[g]
              and (not domains or g.domain in domains)]
    if not groups:
        where = f" in domain(s) {', '.join(domains)}" if domains else ""
        raise ConfigError(f"{a} and {b} never ran in the same (domain, model){where}")
    width = max(len(a), len(b), 22)
    lines: list[str] = []
    for group in groups:
        sa, sb = (analysis.row(analysis.success, group, p) for p in (a, b))
        ta, tb = (analysis.row(analysis.time, group, p) for p in (a, b))

        def row(label: str, x: str, y: str) -> str:
            return f"  {label:<18}{x:<{width + 2}}{y}"

        lines += [f"== {group.domain} · {group.label} ==", row("", a, b),
                  row("solved / runs", f"{sa.solved}/{sa.n}", f"{sb.solved}/{sb.n}"),
                  row("success rate", fmt_rate(sa.rate), fmt_rate(sb.rate)),
                  row("95% CI (Wilson)", f"[{fmt_rate(sa.ci[0])}, {fmt_rate(sa.ci[1])}]",
                      f"[{fmt_rate(sb.ci[0])}, {fmt_rate(sb.ci[1])}]"),
                  row("success letters", sa.letters, sb.letters),
                  row("mean time (s)", fmt_seconds(ta.mean_s) or "-", fmt_seconds(tb.mean_s) or "-"),
                  row("median time (s)", fmt_seconds(ta.median_s) or "-", fmt_seconds(tb.median_s) or "-"),
                  row("time letters", ta.letters or "(not tested)", tb.letters or "(not tested)")]
        test, flipped = _pair(analysis, group, "success", a, b)
        if test is None:
            lines.append("  McNemar: not tested (no paired seeds)")
        else:
            a_only, b_only = (test.b_better, test.a_better) if flipped else (test.a_better, test.b_better)
            lines.append(f"  McNemar exact on {test.n_paired} paired seeds: only {a} solved {a_only}, only {b} solved "
                         f"{b_only}; p = {fmt_p(test.p_raw)}, Holm p = {fmt_p(test.p_holm)} ({_verdict(test)})")
        test, flipped = _pair(analysis, group, "time", a, b)
        if test is None:
            lines.append(f"  Wilcoxon: not tested (each planner needs >= {analysis.min_success:.0%} success)")
        else:
            a_fast, b_fast = (test.b_better, test.a_better) if flipped else (test.a_better, test.b_better)
            lines.append(f"  Wilcoxon signed-rank on {test.n_paired} joint successes: {a} faster {a_fast}, "
                         f"{b} faster {b_fast}; W = {test.statistic:g}, p = {fmt_p(test.p_raw)}, "
                         f"Holm p = {fmt_p(test.p_holm)} ({_verdict(test)})")
        lines.append("")
    return "\n".join(lines)
