"""What a person watching a sweep sees: a live progress bar with ETA and running success counts per
planner, and a summary table at the end (rich; silent when disabled or not attached to a terminal).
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
        table.add_column("planner", overflow="fold")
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
        if self.enabled:
            self.live.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled:
            self.live.stop()

    def update(self, record: RunRecord) -> None:
        self.tally.add(record)
        solved = self.progress.tasks[0].fields["solved"] + (record.outcome == "solved")
        self.progress.update(self.task, advance=1, solved=solved)


def summary_table(records: list[RunRecord], title: str = "sweep summary") -> Table:
    """Per (planner, model, domain): runs, success rate, outcome counts and the median time of solved runs."""
    groups: dict[tuple[str, str, str], list[RunRecord]] = defaultdict(list)
    for r in records:
        groups[(r.planner, r.model, r.domain)].append(r)
    table = Table(title=title)
    for name in ("planner", "model", "domain"):
        table.add_column(name, overflow="fold")
    table.add_column("runs", justify="right")
    table.add_column("success", justify="right")
    table.add_column("outcomes", overflow="fold")
    table.add_column("median s (solved)", justify="right")
    for (planner, model, domain), rs in sorted(groups.items()):
        solved = [r.run_time_s for r in rs if r.outcome == "solved"]
        outcomes: defaultdict[str, int] = defaultdict(int)
        for r in rs:
            outcomes[r.outcome] += 1
        table.add_row(
            planner, model, domain, str(len(rs)), f"{len(solved) / len(rs):.0%}",
            " ".join(f"{o}={n}" for o, n in sorted(outcomes.items())),
            f"{statistics.median(solved):.2f}" if solved else "-",
        )
    return table
