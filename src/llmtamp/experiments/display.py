"""What a person watching a sweep sees: a live progress bar with ETA and running success counts per
planner, and a summary table at the end (rich, on a terminal).

Not on a terminal (a log file, a pipe, CI) nothing is drawn for a width: each finished run is one plain line
and the summary is tab-separated values, so no planner name is ever wrapped at 80 columns.
"""

from __future__ import annotations

import statistics
from collections import defaultdict
from typing import Iterable

from rich.console import Console, Group
from rich.live import Live
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from llmtamp.records import OUTCOMES, RunRecord


class _Tally:
    """Outcome counts per planner; rendered as a table."""

    def __init__(self, records: Iterable[RunRecord]):
        self.counts: dict[str, dict[str, int]] = defaultdict(lambda: dict.fromkeys(OUTCOMES, 0))
        for r in records:
            self.add(r)

    def add(self, record: RunRecord) -> None:
        self.counts[record.planner][record.outcome] += 1

    def __rich__(self) -> Table:
        table = Table(box=None, pad_edge=False)
        table.add_column("planner", no_wrap=True)
        table.add_column("done", justify="right")
        table.add_column("solved", justify="right", style="green")
        for outcome in OUTCOMES[1:]:
            table.add_column(outcome, justify="right")
        for planner in sorted(self.counts):
            c = self.counts[planner]
            table.add_row(planner, str(sum(c.values())), str(c["solved"]), *(str(c[o]) for o in OUTCOMES[1:]))
        return table


class SweepProgress:
    """Context manager: `with SweepProgress(total, already_done) as p: p.update(record)`."""

    def __init__(self, total: int, done: list[RunRecord], console: Console | None = None, enabled: bool = True):
        self.console = console or Console(stderr=True)
        self.enabled = enabled
        self.tally = _Tally(done)
        self.progress = Progress(
            TextColumn("[bold]runs"), BarColumn(), MofNCompleteColumn(), TextColumn("solved {task.fields[solved]}"),
            TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(), console=self.console,
        )
        self.task = self.progress.add_task("runs", total=total, completed=len(done),
                                           solved=sum(r.outcome == "solved" for r in done))
        self.live = Live(Group(self.progress, self.tally), console=self.console, refresh_per_second=4,
                         transient=False)

    def __enter__(self) -> "SweepProgress":
        if self.enabled and self.console.is_terminal:
            self.live.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.live.is_started:
            self.live.stop()

    def update(self, record: RunRecord) -> None:
        self.tally.add(record)
        solved = self.progress.tasks[0].fields["solved"] + (record.outcome == "solved")
        self.progress.update(self.task, advance=1, solved=solved)
        if self.enabled and not self.console.is_terminal:
            task = self.progress.tasks[0]
            self.console.file.write(
                f"run {task.completed:g}/{task.total:g}: {record.planner} {record.domain} {record.model} "
                f"seed {record.seed}: {record.outcome} in {record.run_time_s:.2f} s\n")
            self.console.file.flush()


SUMMARY_HEADER = ("planner", "model", "domain", "runs", "success", "outcomes", "median s (solved)")


def summary_rows(records: list[RunRecord]) -> list[list[str]]:
    """Per (planner, model, domain): runs, success rate, outcome counts and the median time of solved runs."""
    groups: dict[tuple[str, str, str], list[RunRecord]] = defaultdict(list)
    for r in records:
        groups[(r.planner, r.model, r.domain)].append(r)
    rows = []
    for (planner, model, domain), rs in sorted(groups.items()):
        solved = [r.run_time_s for r in rs if r.outcome == "solved"]
        outcomes: defaultdict[str, int] = defaultdict(int)
        for r in rs:
            outcomes[r.outcome] += 1
        rows.append([
            planner, model, domain, str(len(rs)), f"{len(solved) / len(rs):.0%}",
            " ".join(f"{o}={n}" for o, n in sorted(outcomes.items())),
            f"{statistics.median(solved):.2f}" if solved else "-",
        ])
    return rows


def summary_table(records: list[RunRecord], title: str = "sweep summary") -> Table:
    """The summary as a rich table (for a terminal; `print_summary` chooses)."""
    table = Table(title=title)
    for name in SUMMARY_HEADER:
        table.add_column(name, justify="right" if name in ("runs", "success", "median s (solved)") else "left",
                         no_wrap=name in ("planner", "model", "domain"))
    for row in summary_rows(records):
        table.add_row(*row)
    return table


def print_summary(console: Console, records: list[RunRecord], title: str) -> None:
    """The summary on `console`: a table on a terminal, else `# title` and tab-separated values (never wrapped)."""
    if console.is_terminal:
        console.print(summary_table(records, title))
        return
    lines = [f"# {title}", "\t".join(SUMMARY_HEADER), *("\t".join(row) for row in summary_rows(records))]
    console.file.write("\n".join(lines) + "\n")
    console.file.flush()
