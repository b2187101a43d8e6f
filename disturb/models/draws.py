"""Random draws for the compiled loops (`molecules`, `bounce_kernels`): a xoshiro256+ generator, ziggurat normals
and exponentials, and Walker's alias tables.

The generator's state is a tuple of four uint64 that each draw returns with its value
(`x, s = normal(s)`); `load_state` and `store_state` move it from and to the (4,) uint64 array
`generator_state` makes. Numbers are numpy's: the same ziggurat constants, the same 53-bit
uniforms, so a draw can be checked against numpy's distributions.

numba caches `molecules`' and `bounce_kernels`' functions with these inlined, and its cache tracks their own files
only: after a change here, touch them (or clear `disturb/models/__pycache__`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_U1, _U3, _U8, _U11, _U17 = np.uint64(1), np.uint64(3), np.uint64(8), np.uint64(11), np.uint64(17)
_U19, _U45, _U255, _U52 = np.uint64(19), np.uint64(45), np.uint64(255), np.uint64((1 << 52) - 1)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2^-53


def _ziggurat(density, inverse, layers: int, r: float, area: float, bits: int):
    """Marsaglia and Tsang's (2000) ziggurat of a decreasing density on `bits`-bit integers, as numpy builds
    it: per layer the integer bound `k` under which a draw is accepted at once, the width `w` and the density
    `f` (`density(x)`, and `inverse(y)` its inverse; `r` the base layer's edge, `area` each layer's area)."""
    scale = 2.0**bits
    k, w, f = np.zeros(layers, np.uint64), np.zeros(layers), np.zeros(layers)
    d = t = r
    q = area / density(d)
    k[0], k[1] = np.uint64((d / q) * scale), 0
    w[0], w[-1] = q / scale, d / scale
    f[0], f[-1] = 1.0, density(d)
    for i in range(layers - 2, 0, -1):
        d = inverse(area / d + density(d))
        k[i + 1] = np.uint64((d / t) * scale)
        t = d
        f[i], w[i] = density(d), d / scale
    return k, w, f, r


# Normals and exponentials by the ziggurat (numpy's constants): a tenth of Box-Muller's cost (two
# logarithms and a sine per pair), a third of a logarithm's.
_ZIG_K, _ZIG_W, _ZIG_F, _ZIG_R = _ziggurat(lambda x: np.exp(-0.5 * x * x), lambda y: np.sqrt(-2.0 * np.log(y)), 256,
                                           3.6541528853610088, 4.92867323399e-3, 52)
_EXP_K, _EXP_W, _EXP_F, _EXP_R = _ziggurat(lambda x: np.exp(-x), lambda y: -np.log(y), 256, 7.69711747013104972,
                                           0.0039496598225815571993, 53)


# The generator's state travels as a tuple of four uint64, returned with each draw: an array passed to
# every draw cost numba a reference count (atomic) per call, 20 ns of a normal's 25.
@njit(cache=True, nogil=True, inline="always")
def next_bits(s):
    """Next 64 bits of the xoshiro256+ state `s` (a tuple of 4 uint64), and the state after."""
    s0, s1, s2, s3 = s
    result = s0 + s3
    t = s1 << _U17
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = (s3 << _U45) | (s3 >> _U19)
    return result, (s0, s1, s2, s3)


@njit(cache=True, nogil=True, inline="always")
def uniform(s):
    """Uniform in [0, 1) (53 high bits: xoshiro256+'s low bits are its weak ones), and the state after."""
    bits, s = next_bits(s)
    return (bits >> _U11) * _TO_UNIT, s


@njit(cache=True, nogil=True, inline="always")
def load_state(state):
    """The tuple state of the generator stored in `state` (4,) uint64 (`generator_state`)."""
    return state[0], state[1], state[2], state[3]


@njit(cache=True, nogil=True, inline="always")
def store_state(state, s):
    """Store the tuple state `s` back in `state` (4,), so that the caller's generator goes on from it."""
    state[0], state[1], state[2], state[3] = s


def generator_state(entropy: int | list[int]) -> np.ndarray:
    """(4,) uint64 state of the generator from `entropy`, an integer or a list of them.

    The words are absorbed one by one by SplitMix64's mixer (Steele, Lea & Flood 2014), whose outputs then fill the
    state, as xoshiro's authors advise seeding it; numpy's SeedSequence did the same job in 60-140 us an attitude.
    """
    words = [entropy] if isinstance(entropy, (int, np.integer)) else entropy
    return _seeded(np.array([int(word) & _MASK64 for word in words], np.uint64))


def direction_state(seed: int, direction: np.ndarray) -> np.ndarray:
    """`generator_state(raytrace.direction_seed(seed, direction))` of a keyed direction (3,) (`raytrace.keyed`: keying
    it again changes nothing), in one compiled call: the words' list and its conversions cost 20-30 us an attitude."""
    return _direction_seeded(np.uint64(int(seed) & _MASK64), np.ascontiguousarray(direction, float))


@njit(cache=True, nogil=True)
def _direction_seeded(seed, direction):
    x = _absorb(np.uint64(0), seed)
    for word in direction.view(np.uint32):  # `direction_seed`'s words: the float64 bytes as uint32, in order
        x = _absorb(x, np.uint64(word))
    out = np.empty(4, np.uint64)
    out[0], out[1], out[2], out[3] = _fill(x)
    return out


@njit(cache=True, nogil=True)
def _seeded(words):
    x = np.uint64(0)
    for word in words:
        x = _absorb(x, word)
    out = np.empty(4, np.uint64)
    out[0], out[1], out[2], out[3] = _fill(x)
    return out


@njit(cache=True, nogil=True, inline="always")
def keyed_state(s0, s1, s2, s3, key):
    """The state of a generator of its own for `key` (an integer), from the state (s0, s1, s2, s3): as
    `generator_state` of the five words, so that no two keys' streams are related, nor to the state's own."""
    x = _absorb(_absorb(_absorb(_absorb(_absorb(np.uint64(0), s0), s1), s2), s3), np.uint64(key))
    return _fill(x)


_MASK64 = (1 << 64) - 1
_GOLDEN64 = np.uint64(0x9E3779B97F4A7C15)
_MIX1, _MIX2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_U27, _U30, _U31 = np.uint64(27), np.uint64(30), np.uint64(31)


@njit(cache=True, nogil=True, inline="always")
def _mix64(z):
    """SplitMix64's output function: a bijection of 64-bit words whose every output bit depends on every input bit."""
    z = (z ^ (z >> _U30)) * _MIX1
    z = (z ^ (z >> _U27)) * _MIX2
    return z ^ (z >> _U31)


@njit(cache=True, nogil=True, inline="always")
def _absorb(x, word):
    """The mixer's state `x` after absorbing `word`."""
    return _mix64((x ^ word) + _GOLDEN64)


@njit(cache=True, nogil=True, inline="always")
def _fill(x):
    """The four state words SplitMix64 gives from `x`."""
    a = x + _GOLDEN64
    b = a + _GOLDEN64
    c = b + _GOLDEN64
    return _mix64(a), _mix64(b), _mix64(c), _mix64(c + _GOLDEN64)


# Each ziggurat draw has a fast path, inlined (no loop: inlining loops made compiling take minutes), and a
# slow one for the draws outside the boxes (1-1.5 % of them), a call; both draw a box by the same inlined helper.
@njit(cache=True, nogil=True, inline="always")
def _exponential_box(s):
    """A ziggurat layer, the draw in its box, whether it lies inside the box (then it is the draw), the state."""
    bits, s = next_bits(s)
    bits >>= _U3
    layer = bits & _U255
    bits >>= _U8
    return layer, bits * _EXP_W[layer], bits < _EXP_K[layer], s


@njit(cache=True, nogil=True, inline="always")
def exponential(s):
    """A standard exponential (ziggurat, as numpy's), and the state after."""
    layer, x, inside, s = _exponential_box(s)
    if inside:
        return x, s
    return _exponential_rest(s, layer, x)


@njit(cache=True, nogil=True)
def _exponential_rest(s, layer, x):
    """`exponential` outside the boxes: the tail, the wedge test, and draws again."""
    while True:
        u, s = uniform(s)
        if layer == 0:  # the tail: memoryless
            return _EXP_R - np.log(1.0 - u), s
        if (_EXP_F[layer - 1] - _EXP_F[layer]) * u + _EXP_F[layer] < np.exp(-x):
            return x, s
        layer, x, inside, s = _exponential_box(s)
        if inside:
            return x, s


@njit(cache=True, nogil=True, inline="always")
def _normal_box(s):
    """A ziggurat layer, the signed draw in its box and its sign, whether it lies inside the box, the state."""
    bits, s = next_bits(s)
    layer = bits & _U255
    bits >>= _U8
    # The sign as a factor, not a select: LLVM made `-x if negative else x` a branch on a random bit, mispredicted
    # half the time (3-4 ns of a normal's 6 in a loop of draws; the molecules 4-6 % faster). The same numbers.
    sign = 1.0 - 2.0 * np.float64(np.int64(bits & _U1))
    size = (bits >> _U1) & _U52
    return layer, sign * (size * _ZIG_W[layer]), sign < 0.0, size < _ZIG_K[layer], s


@njit(cache=True, nogil=True, inline="always")
def normal(s):
    """A standard normal (ziggurat, as numpy's), and the state after."""
    layer, x, negative, inside, s = _normal_box(s)
    if inside:
        return x, s
    return _normal_rest(s, layer, x, negative)


@njit(cache=True, nogil=True)
def _normal_rest(s, layer, x, negative):
    """`normal` outside the boxes: the tail beyond r (Marsaglia 1964), the wedge test, and draws again."""
    while True:
        if layer == 0:
            while True:
                u, s = uniform(s)
                xx = -np.log(1.0 - u) / _ZIG_R
                u, s = uniform(s)
                if -2.0 * np.log(1.0 - u) > xx * xx:
                    return (-(_ZIG_R + xx) if negative else _ZIG_R + xx), s
        u, s = uniform(s)
        if (_ZIG_F[layer - 1] - _ZIG_F[layer]) * u + _ZIG_F[layer] < np.exp(-0.5 * x * x):
            return x, s
        layer, x, negative, inside, s = _normal_box(s)
        if inside:
            return x, s


@njit(cache=True, nogil=True)
def alias_table(q, prob, alias):
    """Walker's alias table (Vose's construction) of the probabilities `q` (k,) (normalised here): a draw is
    cell `c = floor(k U)`, kept if the fraction `k U - c < prob[c]`, else `alias[c]`; one uniform, no search."""
    k = len(q)
    scaled = q * (k / q.sum())
    small, large = np.empty(k, np.int64), np.empty(k, np.int64)
    ns = nl = 0
    for i in range(k):
        if scaled[i] < 1.0:
            small[ns] = i
            ns += 1
        else:
            large[nl] = i
            nl += 1
    while ns > 0 and nl > 0:
        ns -= 1
        a, b = small[ns], large[nl - 1]
        prob[a], alias[a] = scaled[a], b
        scaled[b] += scaled[a] - 1.0
        if scaled[b] < 1.0:
            nl -= 1
            small[ns] = b
            ns += 1
    for i in range(nl):  # what is left is 1 up to rounding
        prob[large[i]], alias[large[i]] = 1.0, large[i]
    for i in range(ns):
        prob[small[i]], alias[small[i]] = 1.0, small[i]
