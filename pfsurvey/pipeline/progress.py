"""Progress display per stage: done / cached / skipped / failed of total.

On a terminal a `rich` live table; otherwise plain lines, one per finished task that
was not served from the cache, and a summary line per stage at the end.
"""

from __future__ import annotations

import sys
import time
from collections import defaultdict
from typing import Any, TextIO

__all__ = ["Progress", "make_progress"]


class Progress:
    """Plain-line progress (also the base of the rich one)."""

    def __init__(self, stream: TextIO | None = None, quiet: bool = False):
        self.stream = stream or sys.stderr
        self.quiet = quiet
        self.total: dict[str, int] = defaultdict(int)
        self.counts: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
        self.order: list[str] = []
        self.t0 = time.perf_counter()

    def start(self, tasks) -> None:
        for t in tasks:
            if t.stage not in self.total:
                self.order.append(t.stage)
            self.total[t.stage] += 1

    def update(self, rec: dict[str, Any]) -> None:
        self.counts[rec["stage"]][rec["status"]] += 1
        if self.quiet or rec["status"] == "cached":
            return
        where = "/".join(x for x in (rec["building"], rec.get("floor"), rec.get("walk")) if x)
        line = (
            f"[{time.perf_counter() - self.t0:7.1f}s] {rec['stage']:<14} {rec['status']:<7} {where}"
        )
        if rec["status"] == "ok":
            line += f" ({rec['elapsed_s']:.2f}s)"
        elif rec.get("error") or rec.get("reason"):
            line += f": {rec.get('error') or rec.get('reason')}"
        print(line, file=self.stream, flush=True)

    def summary_lines(self) -> list[str]:
        lines = []
        for st in self.order:
            c = self.counts[st]
            lines.append(
                f"{st:<14} {sum(c.values())}/{self.total[st]}  ok {c['ok']}  "
                f"cached {c['cached']}  skipped {c['skipped']}  failed {c['failed']}"
            )
        return lines

    def finish(self) -> None:
        if self.quiet:
            return
        for line in self.summary_lines():
            print(line, file=self.stream, flush=True)


class RichProgress(Progress):
    """A live per-stage table on a terminal."""

    def __init__(self, stream=None, quiet=False):
        super().__init__(stream, quiet)
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, TextColumn
        from rich.progress import Progress as RP

        self.console = Console(file=self.stream)
        self.rp = RP(
            TextColumn("{task.description:<14}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[detail]}"),
            console=self.console,
            transient=False,
        )
        self.ids: dict[str, Any] = {}  # rich TaskID per stage

    def start(self, tasks) -> None:
        super().start(tasks)
        for st in self.order:
            self.ids[st] = self.rp.add_task(st, total=self.total[st], detail="")
        self.rp.start()

    def update(self, rec) -> None:
        self.counts[rec["stage"]][rec["status"]] += 1
        c = self.counts[rec["stage"]]
        self.rp.update(
            self.ids[rec["stage"]],
            advance=1,
            detail=f"ok {c['ok']} cached {c['cached']} skipped {c['skipped']} failed {c['failed']}",
        )
        if rec["status"] == "failed":
            where = "/".join(x for x in (rec["building"], rec.get("floor"), rec.get("walk")) if x)
            self.console.print(f"[red]failed[/red] {rec['stage']} {where}: {rec.get('error')}")

    def finish(self) -> None:
        self.rp.stop()


def make_progress(quiet: bool = False, stream: TextIO | None = None) -> Progress:
    stream = stream or sys.stderr
    if not quiet and stream.isatty():
        return RichProgress(stream)
    return Progress(stream, quiet=quiet)
