"""The compiled generator's streams (`draws.streams`): each batch's generator is the one before 2^128 draws on."""

from __future__ import annotations

import numpy as np

from disturb.models import draws

BITS = 256


def to_bits(state: np.ndarray) -> np.ndarray:
    """(256,) 0/1 of a (4,) uint64 state, word by word, least significant bit first."""
    return np.unpackbits(state.astype("<u8").view(np.uint8), bitorder="little").astype(float)


def from_bits(bits: np.ndarray) -> np.ndarray:
    return np.packbits(bits.astype(np.uint8), bitorder="little").view("<u8").astype(np.uint64)


def step(state: np.ndarray) -> np.ndarray:
    """The state after one draw (xoshiro256's linear engine, the reference code's `next`)."""
    s0, s1, s2, s3 = (int(x) for x in state)
    mask = (1 << 64) - 1
    t = (s1 << 17) & mask
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = ((s3 << 45) | (s3 >> 19)) & mask
    return np.array([s0, s1, s2, s3], np.uint64)


def test_streams_are_the_generator_2_to_the_128_draws_on():
    """The jump against an independent computation: the engine is linear over GF(2), so 2^128 draws are its
    256 x 256 transition matrix squared 128 times (mod 2), applied to the state's bits; exact, for several states."""
    basis = np.eye(BITS)
    transition = np.column_stack([to_bits(step(from_bits(e))) for e in basis])
    power = transition
    for _ in range(128):
        power = (power @ power) % 2.0  # entries below 2^53: float products are exact
    rng = np.random.default_rng(4)
    for state in [np.array([0, 0, 0, 1], np.uint64), *rng.integers(0, 2**63, (3, 4), dtype=np.uint64)]:
        expected = from_bits((power @ to_bits(state)) % 2.0)
        out = draws.streams(state.copy(), 2)
        np.testing.assert_array_equal(out[0], state)
        np.testing.assert_array_equal(out[1], expected)


def test_streams_match_the_reference_jump_and_go_on_from_where_they_stop():
    """From state (0, 0, 0, 1) the reference C `jump()` gives the words below; three streams at once are three
    calls of one, and the state is left at the next stream."""
    state = np.array([0, 0, 0, 1], np.uint64)
    jumped = draws.streams(state.copy(), 2)[1]
    assert [f"{int(x):016X}" for x in jumped] == ["934D05E8B2076310", "EABDD0BF76A1BE51", "75DD6A992ACCB1E8", "C660C602A7330187"]
    together, one = state.copy(), state.copy()
    three = draws.streams(together, 3)
    singles = np.vstack([draws.streams(one, 1) for _ in range(3)])
    np.testing.assert_array_equal(three, singles)
    np.testing.assert_array_equal(together, one)
    np.testing.assert_array_equal(draws.streams(together, 1)[0], draws.streams(state.copy(), 4)[3])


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
