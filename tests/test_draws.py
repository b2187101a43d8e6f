"""The compiled generator's seeding (`draws`): SplitMix64's absorption of the entropy, the keyed states of TPMC's
streams and of the bounces' lit elements, and an attitude's state from its seed and direction."""

from __future__ import annotations

import numpy as np

from disturb.models import draws


def test_generator_state_is_splitmix64_and_every_word_counts():
    """With no entropy the state is SplitMix64's first four outputs from 0 (its reference sequence); a change of any
    word, or of the words' order, changes every word of the state."""
    assert [f"{int(x):016x}" for x in draws.generator_state([])] == [
        "e220a8397b1dcdaf", "6e789e6aa1b965f4", "06c45d188009454f", "f88bb8a8724c81ec"]
    base = draws.generator_state([0, 1, 2, 3])
    np.testing.assert_array_equal(base, draws.generator_state([0, 1, 2, 3]))
    for other in ([0, 1, 2, 4], [1, 0, 2, 3], [0, 1, 2, 3, 0], [2**64 + 0, 1, 2, 3 + 2**32]):
        assert np.all(draws.generator_state(other) != base)
    np.testing.assert_array_equal(draws.generator_state(7), draws.generator_state([7]))


def test_keyed_state_is_the_generator_state_of_the_state_and_the_key():
    """A lit element's generator (`bounce_kernels`) is `generator_state` of its source's four words and its index:
    the compiled version gives the same words, and two keys give unrelated states."""
    root = draws.generator_state([5, 123])
    for key in (0, 1, 86_000):
        assert list(draws.keyed_state(*root, key)) == draws.generator_state([*root.tolist(), key]).tolist()
    assert np.all(np.array(draws.keyed_state(*root, 0)) != np.array(draws.keyed_state(*root, 1)))


def test_direction_state_is_the_generator_state_of_the_seed_and_the_keyed_direction():
    """`direction_state` (an attitude's molecules' generator, compiled) against `generator_state` of
    `raytrace.direction_seed`'s words, for negative and 64-bit seeds; keying the direction again changes nothing."""
    from disturb.raytrace import direction_seed, keyed

    rng = np.random.default_rng(9)
    for seed in (0, 7, -1, 2**63 + 5, -(2**62)):
        u = keyed(rng.normal(size=3) / 1.7)
        expected = draws.generator_state(direction_seed(seed, u))
        np.testing.assert_array_equal(draws.direction_state(seed, u), expected)
        np.testing.assert_array_equal(draws.direction_state(seed, keyed(u)), expected)
    assert np.all(draws.direction_state(1, u) != draws.direction_state(2, u))


def test_normals_are_standard_both_signs_and_the_tails_too():
    """The ziggurat's normals (`draws.normal`, its sign a factor): mean 0, variance 1, each sign half of them, and the
    draws beyond the base layer's edge r (drawn by the tail's own path, the sign carried there) as many as the normal
    law gives, on each side: each within 4 standard errors of its estimate over 400,000 draws."""
    from math import erfc, sqrt

    from numba import njit

    @njit
    def normals(state, count):
        s = draws.load_state(state)
        out = np.empty(count)
        for i in range(count):
            out[i], s = draws.normal(s)
        return out

    n = 400_000
    x = normals(draws.generator_state(11), n)
    assert abs(x.mean()) < 4.0 / sqrt(n)
    assert abs(x.var() - 1.0) < 4.0 * sqrt(2.0 / n)
    assert abs(np.mean(x < 0.0) - 0.5) < 4.0 * 0.5 / sqrt(n)
    r = draws._ZIG_R
    tail = 0.5 * erfc(r / sqrt(2.0))  # P(x > r), 1.3e-4
    for side in (x > r, x < -r):
        assert abs(side.sum() - n * tail) < 4.0 * sqrt(n * tail)
