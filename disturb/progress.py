"""Progress bars on stderr for the commands that take more than a second.

A bar shows only when stderr is a terminal (a log file or a pipe gets no control codes)
and the command was not given `--quiet`; it is removed when the work is done, so what
stays on the screen is the command's own output and its "wrote PATH" lines.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def bar(label: str, total: int, unit: str = "steps", quiet: bool = False) -> Iterator[Callable[[int], None]]:
    """A transient bar of `total` `unit` on stderr; yields `advance(n)`.

    Parameters
    ----------
    label : what is being done, e.g. "loads".
    total : the number of units of work.
    unit : what a unit is, shown after the count.
    quiet : no bar at all (the `--quiet` flag).
    """
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    console = Console(stderr=True)
    columns = (TextColumn(label), BarColumn(), MofNCompleteColumn(), TextColumn(unit), TimeElapsedColumn(),
               TextColumn("left"), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=True, disable=quiet or not console.is_terminal) as progress:
        task = progress.add_task(label, total=total)
        yield lambda n: progress.advance(task, n)
