"""Writing output files atomically: an interrupted run leaves no half-written file."""

from __future__ import annotations

import os
import re
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import DisturbError


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A fresh temporary path beside `path`, renamed onto it when the block succeeds.

    The temporary file is in the same folder, so `os.replace` is an atomic rename, and has
    the same suffix, for writers that go by it. The writer creates it itself, so it gets the
    usual permissions (mkstemp's files are private, and that mode would stick). On any
    error, or Ctrl-C, the temporary file is removed and `path` is untouched. Temporary files
    of `path` left by a process that was killed (its id is in their name) are removed first.
    A file that cannot be written is a `DisturbError` naming it.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise DisturbError(f"{path}: folder {path.parent} does not exist")
    if path.is_dir():
        raise DisturbError(f"{path}: is a folder; expected a file name")
    remove_stale_temporaries(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}-{uuid.uuid4().hex[:12]}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        _unlink(tmp)
        raise DisturbError(f"{path}: cannot write ({exc.strerror or exc})") from None
    except BaseException:
        _unlink(tmp)
        raise


def remove_stale_temporaries(path: Path) -> None:
    """Remove `atomic_path`'s temporary files of `path` whose writing process no longer runs."""
    pattern = re.compile(rf"\.{re.escape(path.stem)}\.(\d+)-[0-9a-f]{{12}}{re.escape(path.suffix)}")
    try:
        names = os.listdir(path.parent)
    except OSError:
        return
    for name in names:
        match = pattern.fullmatch(name)
        if match and not _running(int(match.group(1))):
            _unlink(path.parent / name)


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _unlink(path: Path) -> None:
    try:
        path.unlink(missing_ok=True)
    except OSError:
        pass


def check_writable(path: str | Path, flag: str = "") -> Path:
    """`path` if a file can be written there, else a `DisturbError` naming it (and `flag`).

    Commands check every output before their work, so a mistyped folder costs nothing.
    """
    path = Path(path)
    name = f"{flag} {path}" if flag else str(path)
    if not path.parent.is_dir():
        raise DisturbError(f"{name}: folder {path.parent} does not exist")
    if path.is_dir():
        raise DisturbError(f"{name}: is a folder; expected a file name")
    probe = path.with_name(f".{path.stem}.{os.getpid()}-{uuid.uuid4().hex[:12]}{path.suffix}")
    try:
        probe.open("xb").close()
    except OSError as exc:
        raise DisturbError(f"{name}: cannot write there ({exc.strerror or exc})") from None
    _unlink(probe)
    return path
