"""A small least-recently-used cache: what its owner computed once, up to a number of entries
(a spacecraft's Earth-cap loads and poses, a sweep's spacecraft)."""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any


class LruCache:
    """Up to `size` values by key; putting one more drops the least recently used.

    Parameters
    ----------
    size : int
        How many entries are kept, >= 1.
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self._entries: dict[Hashable, Any] = {}  # least recently used first

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, key: Hashable) -> Any:
        """The value kept for `key` (now the most recently used), or None."""
        value = self._entries.pop(key, None)
        if value is not None:
            self._entries[key] = value
        return value

    def put(self, key: Hashable, value: Any) -> None:
        """Keep `value` for `key` as the most recently used, dropping the least recently used past `size`."""
        self._entries.pop(key, None)
        self._entries[key] = value
        while len(self._entries) > self.size:
            self._entries.pop(next(iter(self._entries)))

    def clear(self) -> None:
        """Drop every entry."""
        self._entries.clear()
