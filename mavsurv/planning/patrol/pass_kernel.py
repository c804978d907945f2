"""Numba kernels of the pass-count patrol planner: weighted lags of a visit sequence and its pass polish.

:func:`weighted_lags` is :func:`.loop.sequence_lags` times the weights, compiled
(the pass-count learner evaluates thousands of sequences per map).
:func:`polish_passes` is the classical local search that ends every pass-count
plan: the best single move among "insert a pass of any target anywhere" and
"drop a pass of a target passed more than once", repeated while the worst
weighted lag falls (ties broken by the sum of weighted lags raised to the 16th
power, which sees the targets just below the worst one).  ``O(K · m²)`` per move for
``m`` passes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_P = 16.0


@njit(cache=True, nogil=True)
def _lags(seq, m, cost, w, out, first, last):  # type: ignore[no-untyped-def]
    k = w.shape[0]
    for i in range(k):
        out[i] = 0.0
        first[i] = -1.0
        last[i] = -1.0
    t = 0.0
    for q in range(m):
        i = seq[q]
        if first[i] < 0:
            first[i] = t
        else:
            d = t - last[i]
            out[i] = max(out[i], d)
        last[i] = t
        t += cost[i, seq[q + 1 if q + 1 < m else 0]]
    worst = 0.0
    for i in range(k):
        if first[i] < 0:
            out[i] = np.inf
        else:
            out[i] = max(out[i], t - last[i] + first[i]) * w[i]
        worst = max(worst, out[i])
    return worst


@njit(cache=True, nogil=True)
def weighted_lags(seq, cost, w):  # type: ignore[no-untyped-def]
    """``w_i ×`` the model time lag of every target of the cyclic sequence ``seq`` (inf: never passed)."""
    k = w.shape[0]
    out = np.empty(k)
    _lags(seq, seq.shape[0], cost, w, out, np.empty(k), np.empty(k))
    return out


@njit(cache=True, nogil=True)
def _key(out, ref):  # type: ignore[no-untyped-def]
    s = 0.0
    for i in range(out.shape[0]):
        s += (out[i] / ref) ** _P
    return s


@njit(cache=True, nogil=True)
def polish_passes(seq, cost, w, max_moves):  # type: ignore[no-untyped-def]
    """Best-move descent by pass insertions and removals (module text); returns the new sequence."""
    k = w.shape[0]
    cur = seq.copy()
    out = np.empty(k)
    first = np.empty(k)
    last = np.empty(k)
    buf = np.empty(cur.shape[0] + max_moves + 1, dtype=np.int64)
    for _move in range(max_moves):
        m = cur.shape[0]
        ref = _lags(cur, m, cost, w, out, first, last)
        b0 = ref
        b1 = _key(out, ref)
        kind = 0
        ba = -1
        bb = -1
        cnt = np.zeros(k, dtype=np.int64)
        for q in range(m):
            cnt[cur[q]] += 1
        for t in range(k):
            for pos in range(m):
                if cur[pos - 1] == t or cur[pos] == t:
                    continue
                buf[:pos] = cur[:pos]
                buf[pos] = t
                buf[pos + 1:m + 1] = cur[pos:]
                v0 = _lags(buf, m + 1, cost, w, out, first, last)
                if v0 > b0 * (1 + 1e-9):
                    continue
                v1 = _key(out, ref)
                if v0 < b0 * (1 - 1e-9) or v1 < b1 * (1 - 1e-9):
                    kind, ba, bb, b0, b1 = 1, t, pos, v0, v1
        for pos in range(m):
            nxt = cur[pos + 1] if pos + 1 < m else cur[0]
            if cnt[cur[pos]] < 2 or cur[pos - 1] == nxt or m < 3:
                continue
            buf[:pos] = cur[:pos]
            buf[pos:m - 1] = cur[pos + 1:]
            v0 = _lags(buf, m - 1, cost, w, out, first, last)
            if v0 > b0 * (1 + 1e-9):
                continue
            v1 = _key(out, ref)
            if v0 < b0 * (1 - 1e-9) or v1 < b1 * (1 - 1e-9):
                kind, ba, bb, b0, b1 = 2, pos, -1, v0, v1
        if kind == 0:
            break
        nxt_seq = np.empty(m + 1 if kind == 1 else m - 1, dtype=np.int64)
        if kind == 1:
            nxt_seq[:bb] = cur[:bb]
            nxt_seq[bb] = ba
            nxt_seq[bb + 1:] = cur[bb:]
        else:
            nxt_seq[:ba] = cur[:ba]
            nxt_seq[ba:] = cur[ba + 1:]
        cur = nxt_seq
    return cur
