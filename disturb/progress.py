"""Progress bars on stderr for the commands that take more than a second.

A bar shows only when stderr is a terminal (a log file or a pipe gets no control codes)
and the command was not given `--quiet`; it is removed when the work is done, so what
stays on the screen is the command's own output and its "wrote PATH" lines.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path


def bar(label: str, total: int, unit: str = "steps", quiet: bool = False) -> AbstractContextManager[Callable[[int], None]]:
    """A transient bar of `total` `unit` on stderr, a context that gives `advance(n)`.

    Parameters
    ----------
    label : what is being done, e.g. "loads".
    total : the number of units of work.
    unit : what a unit is, shown after the count.
    quiet : no bar at all (the `--quiet` flag).
    """
    # Quiet, not even rich's objects (a millisecond) nor a generator's context (3 us): a TPMC attitude's serial
    # work is 0.15-0.2 ms.
    return nullcontext(_ignore) if quiet else _bar(label, total, unit)


def _ignore(n: int) -> None:
    """`advance` of no bar."""


@contextmanager
def _bar(label: str, total: int, unit: str) -> Iterator[Callable[[int], None]]:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    console = Console(stderr=True)
    columns = (TextColumn(label), BarColumn(), MofNCompleteColumn(), TextColumn(unit), TimeElapsedColumn(),
               TextColumn("left"), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=True, disable=not console.is_terminal) as progress:
        task = progress.add_task(label, total=total)
        yield lambda n: progress.advance(task, n)


class SweepBar:
    """What a sweep reports through: chunks done (`advance`) and notes (`note`); silent without a bar."""

    def __init__(self, progress, task) -> None:
        self.progress, self.task = progress, task

    def advance(self, n: int) -> None:
        if self.progress is not None:
            self.progress.advance(self.task, n)

    def note(self, text: str) -> None:
        if self.progress is not None:
            self.progress.console.print(text)


@contextmanager
def sweep_bar(show: bool, total: int, completed: int) -> Iterator[SweepBar]:
    """The sweep's bar of `total` attitudes, `completed` of them already done (a resumed sweep), with its rate."""
    if not show:
        yield SweepBar(None, None)
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
    from rich.text import Text

    class Rate(ProgressColumn):
        def render(self, task) -> Text:
            return Text(f"{task.speed:,.1f} att/s" if task.speed else "- att/s")

    columns = (TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("attitudes"), Rate(),
               TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn())
    console = Console(stderr=True)
    # A log file or pipe gets no bar (only its last frame would land there).
    with Progress(*columns, console=console, disable=not console.is_terminal) as progress:
        yield SweepBar(progress, progress.add_task("sweep", total=total, completed=completed))


def note_first_compile(module_file: str, what: str) -> None:
    """Say on stderr (a terminal only) that `what`'s compiled kernels are being built, when numba's
    disk cache of `module_file` holds none of them yet: the first use after an install takes
    tens of seconds with no other sign of life."""
    import sys
    from pathlib import Path

    if module_file in _NOTED:  # once a process, whichever thread asks first
        return
    _NOTED.add(module_file)
    if sys.stderr.isatty() and not any(numba_cache(module_file).glob(f"{Path(module_file).stem}.*.nbi")):
        print(f"disturb: compiling the {what} kernels (first use after installing, about a minute; cached for later runs)",
              file=sys.stderr, flush=True)


_NOTED: set[str] = set()


def numba_cache(module_file: str) -> Path:
    """The folder where numba caches the compiled functions of `module_file`: the first of numba's places that takes
    the file (`NUMBA_CACHE_DIR`, the file's own `__pycache__` where it can write, the user's cache folder, ...).
    Looking beside the file only, a read-only install or `NUMBA_CACHE_DIR` announced a compile at every run."""
    from pathlib import Path

    try:
        from numba.core.caching import CacheImpl

        for locator in CacheImpl._locator_classes:  # any function of ours will do: the place follows the file alone
            found = locator.from_function(numba_cache, module_file)
            if found is not None:
                return Path(found.get_cache_path())
    except (ImportError, AttributeError, TypeError, OSError):  # numba's internals changed: its default place
        pass
    return Path(module_file).parent / "__pycache__"
