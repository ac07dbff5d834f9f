"""Statistics, letters, figures and the report over a results store or CSV (the paper's "Statistical Analysis").

Public API:

- ``write_report(source, out_dir, *, write_json=True) -> Path``: analyse a results store (SQLite file with a
  ``runs`` table of run records) or a CSV (at least planner, domain, model, seed, outcome, run_time_s) and
  write report.md, report.html, figures/ (PDF + PNG) and stats.json; returns the report.md path.
- ``load_runs(source) -> RunTable`` and ``analyze(table) -> Analysis`` for the numbers without files.
- ``compact_letters(items_best_first, different_pairs)``: the compact letter display on its own.
"""

from __future__ import annotations

from llmtamp.analysis.analyze import Analysis, analyze
from llmtamp.analysis.cld import compact_letters
from llmtamp.analysis.load import RunTable, load_runs
from llmtamp.analysis.report import stats_json, write_report

__all__ = ["Analysis", "RunTable", "analyze", "compact_letters", "load_runs", "stats_json", "write_report"]
