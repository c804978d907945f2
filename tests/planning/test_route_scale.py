"""The route planner beyond dense tables: computed transitions, 10 M-state maps, early refusal."""

from __future__ import annotations

import subprocess
import sys
from collections import deque
from pathlib import Path

import numpy as np
import pytest
import yaml

from mavsurv.errors import MapError
from mavsurv.planning.learners import learn
from mavsurv.planning.learners.kernel import successor
from mavsurv.planning.limits import MAX_STATES, check_size
from mavsurv.planning.mdp import PatrolMDP, RewardParams, optimum
from mavsurv.planning.planner import default_params
from mavsurv.survey.grid import KING_MOVES, king_distance_grid, move_allowed
from mavsurv.survey.random_maps import random_map
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("invalid_move", ["end", "stay"])
def test_computed_transitions_equal_the_dense_tables(invalid_move: str) -> None:
    m = random_map(3, rows=7, cols=6, n_targets=4, max_no_fly=8, horizon=20)
    mdp = PatrolMDP.from_map(m, RewardParams(invalid_move=invalid_move))  # type: ignore[arg-type]
    ns_tab, r_tab, d_tab = mdp.next_state, mdp.reward, mdp.done
    ints, floats = mdp.kernel_model
    rng = np.random.default_rng(0)
    for s in rng.choice(mdp.n_states, 300, replace=False):
        cell, mask, t = mdp.decode(int(s))
        for a in range(8):
            nxt, r, done = mdp.step(int(s), a)
            assert (nxt, r, done) == (int(ns_tab[s, a]), float(r_tab[s, a]), bool(d_tab[s, a]))
            k_ns, k_r, _pos, _mask = successor(mdp.move, mdp.target_bit, mdp.popcount, ints, floats,
                                               m.grid.index(cell), mask, t, a)
            assert k_ns == (mdp.n_states if done else nxt) and k_r == r  # bit for bit


@pytest.mark.parametrize("method", ["paper", "scheduled", "improved"])
def test_computed_and_dense_kernels_learn_bit_identical_tables(method: str) -> None:
    m = random_map(11, rows=8, cols=8, n_targets=3, max_no_fly=6, horizon=24)
    mdp = PatrolMDP.from_map(m)
    from dataclasses import replace

    # improved: the kernel's variant F (init "bound"); the default RTDP learner has its own kernel
    over = {"init": "bound"} if method == "improved" else {}
    params = replace(default_params(method, **over), max_steps=150_000)
    a = learn(mdp, params, 5, dense=True)
    b = learn(mdp, params, 5, dense=False)
    assert a.steps == b.steps and a.actions == b.actions and a.reward == b.reward
    assert np.array_equal(a.values, b.values)


def test_two_million_state_map_learns_the_exact_optimum() -> None:
    # 12x12 cells x 2^8 masks x horizon 60 = 2.2 M states: beyond the dense tables.
    m = random_map(2, rows=12, cols=12, n_targets=8, max_no_fly=12, horizon=60)
    mdp = PatrolMDP.from_map(m)
    assert mdp.n_states == 144 * 256 * 60
    best = optimum(mdp).reward
    out = learn(mdp, default_params("improved"), 0)
    assert not out.capped
    assert out.reward == best
    assert mdp.evaluate_actions(list(out.actions)) == best


def _write_map(tmp_path: Path, **over: object) -> Path:
    data = {
        "name": "big", "origin": {"lat_deg": 47.4, "lon_deg": 8.5, "alt_m": 400.0}, "cell_size_m": 10,
        "rows": 20, "cols": 20, "altitude_m": 30, "start": [0, 0], "end": [19, 19],
        "targets": [{"name": f"T{i}", "cell": [i + 1, 2 * i + 1]} for i in range(8)], "horizon": 100,
    }
    data.update(over)
    p = tmp_path / "big.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize(
    ("over", "field"),
    [
        ({"rows": 3000, "cols": 3000, "end": [2, 5], "horizon": 30}, "rows"),
        ({"targets": [{"name": f"T{i}", "cell": [i % 19 + 1, i // 19 + 1]} for i in range(16)]}, "targets"),
        ({"horizon": 1_000_000}, "horizon"),
    ],
)
def test_a_too_large_route_map_is_refused_first_naming_file_field_and_memory(
    tmp_path: Path, over: dict[str, object], field: str
) -> None:
    p = _write_map(tmp_path, **over)
    proc = subprocess.run([sys.executable, "-m", "mavsurv", "plan", "--grid", str(p)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(p) in lines[0] and f"field '{field}'" in lines[0] and " GB" in lines[0], lines[0]
    assert "would fit" in lines[0] and "Traceback" not in proc.stderr


def test_the_size_check_names_the_largest_offender() -> None:
    m = SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml")
    check_size(m)  # 8,640 states: fine
    assert m.grid.n_cells * 2**m.n_targets * m.horizon <= MAX_STATES
    with pytest.raises(MapError) as err:
        check_size(random_map(0, rows=6, cols=6, n_targets=3, horizon=30_000_000 // 288 * 100))
    assert err.value.field == "horizon"


def _reference_bfs(m: SurveyMap) -> dict[tuple[int, int], int]:
    dist = {m.start: 0}
    queue = deque([m.start])
    while queue:
        cur = queue.popleft()
        for mv in KING_MOVES:
            nxt = (cur[0] + mv[0], cur[1] + mv[1])
            if nxt not in dist and move_allowed(m.grid, m.no_fly, cur, mv):
                dist[nxt] = dist[cur] + 1
                queue.append(nxt)
    return dist


def test_vectorised_king_distances_equal_a_plain_breadth_first_search() -> None:
    for seed in range(20):
        m = random_map(seed, rows=9, cols=11, n_targets=2, max_no_fly=30, horizon=200)
        grid = king_distance_grid(m.grid, m.start, m.no_fly)
        want = _reference_bfs(m)
        got = {(int(r), int(c)): int(grid[r, c]) for r, c in zip(*np.nonzero(grid >= 0), strict=True)}
        assert got == want, seed


@pytest.mark.parametrize("invalid_move", ["end", "stay"])
def test_numba_backward_induction_equals_the_numpy_reference(invalid_move: str) -> None:
    # solve_exact itself sweeps in numpy on maps this small, so the numba kernel is called directly
    from mavsurv.planning.dp_kernel import backward_values
    from mavsurv.planning.mdp import solve_exact_blocks

    for seed in range(4):
        m = random_map(seed, rows=7, cols=8, n_targets=4, max_no_fly=10, horizon=25)
        mdp = PatrolMDP.from_map(m, RewardParams(invalid_move=invalid_move))  # type: ignore[arg-type]
        for gamma in (1.0, 0.97):
            numba_values = backward_values(mdp.move, mdp.target_bit, mdp.popcount, mdp.kernel_model, gamma)
            assert np.array_equal(numba_values, solve_exact_blocks(mdp, gamma))
