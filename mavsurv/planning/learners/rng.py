"""A small seeded PRNG for the numba kernels: xoshiro256** (Blackman & Vigna).

The kernels never touch numba's global ``np.random`` state: each learning run
owns a 4-word ``uint64`` state array seeded from :class:`numpy.random.SeedSequence`,
so the same seed gives bit-identical value tables in any thread or process.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import int64, njit, uint64


def seed_state(seed: int) -> npt.NDArray[np.uint64]:
    """The 4-word xoshiro256** state of ``seed`` (never all zero)."""
    state = np.asarray(np.random.SeedSequence(int(seed)).generate_state(4, dtype=np.uint64), dtype=np.uint64)
    if not state.any():  # the one forbidden state of xoshiro; SeedSequence practically never gives it
        state[0] = np.uint64(0x9E3779B97F4A7C15)
    return state


@njit(cache=True, nogil=True, inline="always")
def _rotl(x: np.uint64, k: int) -> np.uint64:
    return (x << uint64(k)) | (x >> uint64(64 - k))


@njit(cache=True, nogil=True, inline="always")
def next_u64(s: npt.NDArray[np.uint64]) -> np.uint64:
    """Advance the state and return 64 random bits."""
    result = _rotl(s[1] * uint64(5), 7) * uint64(9)
    t = s[1] << uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@njit(cache=True, nogil=True)
def uniform(s: npt.NDArray[np.uint64]) -> float:
    """A float in [0, 1) from the top 53 bits."""
    return float(next_u64(s) >> uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, nogil=True)
def below(s: npt.NDArray[np.uint64], n: int) -> int:
    """An integer in [0, n) by Lemire's multiply-shift on the top 32 bits (n < 2**32)."""
    hi = next_u64(s) >> uint64(32)
    return int(int64((hi * uint64(n)) >> uint64(32)))
