"""The least-recently-used cache that spacecraft (Earth-cap loads) and sweeps (built spacecraft) keep."""

from __future__ import annotations

from disturb.lru_cache import LruCache


def test_putting_past_the_size_drops_the_least_recently_used():
    """Size 2: a, b, then get(a) makes b the least recently used, so putting c drops b."""
    cache = LruCache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1
    cache.put("c", 3)
    assert (len(cache), cache.get("b"), cache.get("a"), cache.get("c")) == (2, None, 1, 3)


def test_putting_a_kept_key_replaces_its_value_without_growing():
    cache = LruCache(2)
    cache.put("a", 1)
    cache.put("a", 5)
    assert (len(cache), cache.get("a")) == (1, 5)
    cache.clear()
    assert (len(cache), cache.get("a")) == (0, None)
