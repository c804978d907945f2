"""The paper's adaptive error-convergence detection (Sec. III-C), in numpy.

The kernel (:mod:`mavsurv.planning.learners.kernel`) evaluates criteria (4) and (5)
incrementally; this module is the plain reference used to check it, to
recompute a history, and by anyone who wants the criteria on their own ΔV
sequence.  :class:`LearnHistory` is what a learning run records for the
Fig. 3 / Fig. 4 plots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt


def criteria_pct(
    dv: npt.ArrayLike, n_c: int, *, std_square: bool = True, max_over: str = "phase"
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Criteria (4) and (5), in percent, after each ΔV value of ONE phase.

    ``avg[j] = mean(ΔV[j-N_c+1 .. j]) / max ΔV * 100`` and
    ``std[j] = sqrt(Σ (ΔV_k − μ)^2 / (N_c − 1)) / max ΔV * 100``, where ``max`` runs
    over the phase so far (``max_over="phase"``) or over the window ("window").
    Entries before N_c values exist are NaN.  With ``std_square=False`` the
    deviations are summed unsquared, as eq. 5 is printed (that sum is 0).
    A maximum of 0 (nothing changed) gives 0 %.
    """
    x = np.asarray(dv, dtype=np.float64)
    if n_c < 2:
        raise ValueError(f"n_c={n_c} not understood.")
    if max_over not in ("phase", "window"):
        raise ValueError(f"max_over={max_over!r} not understood.")
    avg = np.full(x.shape, np.nan)
    std = np.full(x.shape, np.nan)
    running_max = np.maximum.accumulate(x) if x.size else x
    for j in range(n_c - 1, x.size):
        w = x[j - n_c + 1 : j + 1]
        mu = float(w.mean())
        dev = (w - mu) ** 2 if std_square else (w - mu)
        var = max(float(dev.sum()) / (n_c - 1), 0.0)
        m = float(running_max[j]) if max_over == "phase" else float(w.max())
        if m > 0.0:
            avg[j] = mu / m * 100.0
            std[j] = math.sqrt(var) / m * 100.0
        else:
            avg[j] = std[j] = 0.0
    return avg, std


def converged(avg_pct: float, std_pct: float, c_avg: float, c_std: float) -> bool:
    """Whether criteria (4) and (5) both hold (NaN, i.e. too few values, never does)."""
    return bool(avg_pct <= c_avg and std_pct <= c_std)


@dataclass
class LearnHistory:
    """What one learning run records (for the Fig. 3 / Fig. 4 plots).

    Attributes:
        dv_iterations: environment step at which each ΔV value was taken.
        dv: ΔV per N_u batch.
        avg_pct: criterion (4) value in % at each ΔV (NaN before N_c values exist
            in the phase, and in the random-exploration steps).
        std_pct: criterion (5) value in %.
        phase_starts: (step, ε) at the start of each ε phase.
        c_avg: threshold of criterion (4), NaN where the method has none.
        c_std: threshold of criterion (5), NaN where the method has none.
        n_random: steps of random exploration before the first phase.
    """

    dv_iterations: npt.NDArray[np.int64]
    dv: npt.NDArray[np.float64]
    avg_pct: npt.NDArray[np.float64]
    std_pct: npt.NDArray[np.float64]
    phase_starts: list[tuple[int, float]] = field(default_factory=list)
    c_avg: float = math.nan
    c_std: float = math.nan
    n_random: int = 0

    def to_csv(self) -> str:
        """``iteration,dv,avg_pct,std_pct`` lines with a header."""
        lines = ["iteration,dv,avg_pct,std_pct"]
        for it, dv, a, s in zip(self.dv_iterations, self.dv, self.avg_pct, self.std_pct, strict=True):
            lines.append(f"{int(it)},{dv!r},{a!r},{s!r}")
        return "\n".join(lines) + "\n"
