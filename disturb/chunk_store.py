"""The finished chunks of a sweep, kept in `OUT.partial/` so that an interrupted sweep resumes."""

from __future__ import annotations

import fcntl
import os
import zipfile
from pathlib import Path

import numpy as np

from .errors import DisturbError
from .files import atomic_path

# In OUT.partial/: held locked (and naming its process) while a sweep writes OUT.
LOCK_FILE = "lock"


class ChunkStore:
    """Finished chunks of a sweep in a folder, valid for one configuration and sweep (`key`).

    The store holds an exclusive lock on the folder while it is open: a second sweep onto
    the same output (another configuration, say) would otherwise mix its chunks into this one's.
    """

    def __init__(self, folder: Path, key: str) -> None:
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        self._lock = open(folder / LOCK_FILE, "a+")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.seek(0)
            holder = self._lock.read().strip() or "unknown"
            self._lock.close()
            out = folder.with_name(folder.name.removesuffix(".partial"))
            raise DisturbError(f"{out}: another sweep (process {holder}) is writing this table; wait for it to finish "
                               "or choose another --out") from None
        self._lock.seek(0)
        self._lock.truncate()
        self._lock.write(str(os.getpid()))
        self._lock.flush()
        stamp = folder / "key"
        if not stamp.is_file() or stamp.read_text() != key:
            _remove_chunks(folder)
        stamp.write_text(key)

    def close(self) -> None:
        self._lock.close()

    def _path(self, task: tuple[int, int]) -> Path:
        return self.folder / f"chunk-{task[0]:05d}-{task[1]:09d}.npz"

    def has(self, task: tuple[int, int]) -> bool:
        return self._path(task).is_file()

    def load(self, task: tuple[int, int], rows: int) -> dict[str, np.ndarray] | None:
        """The chunk's arrays, or None (and the file removed) if it is damaged or not `rows` long."""
        try:
            with np.load(self._path(task)) as f:
                out = {k: f[k] for k in f.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError):
            out = None
        if out is None or not out or any(len(v) != rows for v in out.values()):
            self._path(task).unlink(missing_ok=True)
            return None
        return out

    def save(self, task: tuple[int, int], out: dict[str, np.ndarray]) -> None:
        with atomic_path(self._path(task)) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **out)

    def discard(self) -> None:
        """Remove the chunks and the folder (only the files a store writes), then unlock."""
        _remove_chunks(self.folder)
        (self.folder / "key").unlink(missing_ok=True)
        (self.folder / LOCK_FILE).unlink(missing_ok=True)
        self.close()
        try:
            self.folder.rmdir()
        except OSError:
            pass


def _remove_chunks(folder: Path) -> None:
    """Chunk files and the temporary files of chunks whose writing was cut off."""
    for old in [*folder.glob("chunk-*.npz"), *folder.glob(".chunk-*.npz")]:
        old.unlink(missing_ok=True)
