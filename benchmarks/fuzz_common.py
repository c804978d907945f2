"""Shared driver of the ``benchmarks/fuzz_*.py`` targets: run a hypothesis-driven target N times, seeded.

Each target is a function of one hypothesis-drawn input that returns normally
for an accepted or cleanly refused input and raises for a crash; hangs are
caught by a per-input wall-clock limit.  An input over the limit is run once more at
once: if it is slow again it is a hang (a crash); if not, the first run lost the CPU
to other processes and it counts as a *stall*, reported with both times.  Every slow
input is saved whole under the run's temporary folder, so it can be run again.
``run(target, strategy, count, seed)`` returns a summary (inputs, crashes with their
first messages, stalls, slowest input).
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

#: An input taking longer than this (wall seconds) counts as a hang.
HANG_S = 2.0


def run(target: Callable[[Any], None], strategy: st.SearchStrategy[Any], count: int, rng_seed: int) -> dict[str, Any]:
    """Feed ``count`` inputs drawn from ``strategy`` (hypothesis, seeded) to ``target``."""
    crashes: list[str] = []
    stalls: list[str] = []
    n = 0
    slowest = 0.0
    slow_dir = Path(tempfile.mkdtemp(prefix="mavsurv-fuzz-slow-"))

    @seed(rng_seed)
    @settings(max_examples=count, deadline=None, database=None, derandomize=False,
              suppress_health_check=list(HealthCheck), phases=("generate",))
    @given(strategy)
    def one(x: Any) -> None:
        nonlocal n, slowest
        n += 1
        t0 = time.perf_counter()
        try:
            target(x)
        except Exception as exc:  # a crash is what we are counting
            if len(crashes) < 20:
                where = traceback.extract_tb(exc.__traceback__)[-1]
                crashes.append(f"{type(exc).__name__}: {exc} at {Path(where.filename).name}:{where.lineno} "
                               f"<- {x!r:.120}")
            else:
                crashes.append("")
        dt = time.perf_counter() - t0
        if dt > HANG_S:
            saved = slow_dir / f"input-{n}.repr"
            saved.write_text(repr(x))
            t1 = time.perf_counter()
            with contextlib.suppress(Exception):  # a crash was counted above
                target(x)
            again = time.perf_counter() - t1
            if again > HANG_S:
                crashes.append(f"hang: {dt:.1f} s, then {again:.1f} s again, on {saved}")
            else:
                stalls.append(f"{dt:.2f} s, then {again:.4f} s ({saved})")
                dt = again
        slowest = max(slowest, dt)

    t0 = time.perf_counter()
    one()
    return {"inputs": n, "crashes": len(crashes), "first_crashes": [c for c in crashes if c][:5],
            "stalls": len(stalls), "first_stalls": stalls[:5], "slowest_input_s": round(slowest, 4),
            "wall_s": round(time.perf_counter() - t0, 1)}


def mutate_frame(frame: bytes, edits: list[tuple[int, int]], cut: int) -> bytes:
    """``frame`` with bytes replaced (``edits``: position modulo the length, new value), then
    ``cut`` bytes cut off its end (at least one byte is kept)."""
    b = bytearray(frame)
    for i, v in edits:
        b[i % len(b)] = v
    return bytes(b[: max(1, len(b) - cut)])


def cli(description: str) -> argparse.Namespace:
    """``--count N --seed S`` for a fuzz script."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--count", type=int, default=100_000, help="Inputs per target.")
    ap.add_argument("--seed", type=int, default=0)
    return ap.parse_known_args()[0]
