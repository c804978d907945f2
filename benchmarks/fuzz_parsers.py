"""Fuzz the mission-file and map parsers through their public loaders.

Targets: QGC ``.plan`` and GeoJSON (``mavsurv.mission.formats.read``), ``QGC WPL 110``
``.waypoints`` (the same), and ``map.yaml`` (``SurveyMap.from_yaml``).  Inputs are
valid files mutated at the byte level (flips, cuts, insertions) and, for the JSON
formats, structurally (a random node replaced by a random JSON value).  A loader
may accept an input or refuse it with an :class:`~mavsurv.errors.InputError`
(exit 2, one line); anything else is a crash.

    python benchmarks/fuzz_parsers.py --count 100000 [--seed 0] [--target plan|waypoints|geojson|map]
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).parent))
from fuzz_common import cli, run

from mavsurv.errors import InputError
from mavsurv.mission import formats
from mavsurv.survey.survey_map import SurveyMap

ROOT = Path(__file__).resolve().parent.parent
_TMP = Path(tempfile.mkdtemp(prefix="mavsurv-fuzz-"))


def _seeds() -> dict[str, bytes]:
    from mavsurv.mission.builder import build_mission
    from mavsurv.planning.planner import plan

    smap = SurveyMap.from_yaml(ROOT / "missions" / "paper-6x6.yaml")
    mission = build_mission(plan(smap, method="improved", seed=0).route)
    out = {}
    for suffix in ("plan", "waypoints", "geojson"):
        p = formats.write(_TMP / f"seed.{suffix}", mission)
        out[suffix] = Path(p).read_bytes()
    out["map"] = (ROOT / "missions" / "paper-6x6.yaml").read_bytes()
    return out


SEEDS = _seeds()
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-2**40, 2**40) | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
    max_leaves=8,
)


def _byte_mutation(data: bytes, edits: list[tuple[int, int, int]]) -> bytes:
    b = bytearray(data)
    for kind, at, v in edits:
        if not b:
            break
        i = at % len(b)
        if kind == 0:
            b[i] = v
        elif kind == 1:
            del b[i:i + 1 + v % 16]
        else:
            b[i:i] = bytes([v]) * (1 + v % 4)
    return bytes(b)


def _json_mutation(data: bytes, path: list[int], value: Any) -> bytes:
    doc = json.loads(data)
    node: Any = doc
    for step in path:
        kids = list(node.keys()) if isinstance(node, dict) else list(range(len(node))) if isinstance(node, list) else []
        if not kids:
            break
        key = kids[step % len(kids)]
        child = node[key]
        if not isinstance(child, (dict, list)) or step % 3 == 0:
            node[key] = value
            break
        node = child
    return json.dumps(doc).encode()


def strategy(target: str) -> st.SearchStrategy[bytes]:
    seed = SEEDS[target]
    edits = st.lists(st.tuples(st.integers(0, 2), st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=6)
    byte_level = edits.map(lambda e: _byte_mutation(seed, e))
    if target in ("plan", "geojson"):
        structural = st.builds(lambda p, v: _json_mutation(seed, p, v),
                               st.lists(st.integers(0, 50), min_size=1, max_size=6), JSON_VALUES)
        return st.one_of(byte_level, structural)
    return byte_level


def loader(target: str) -> Any:
    path = _TMP / f"input.{'yaml' if target == 'map' else target}"

    def load(data: bytes) -> None:
        path.write_bytes(data)
        try:
            if target == "map":
                SurveyMap.from_yaml(path)
            else:
                formats.read(path)
        except InputError:
            pass  # a clean refusal

    return load


def main() -> int:
    import argparse

    a = cli(__doc__.split("\n", 1)[0])
    ap = argparse.ArgumentParser()
    ap.add_argument("--target", default=None)
    extra, _ = ap.parse_known_args()
    bad = 0
    for target in [extra.target] if extra.target else ["plan", "waypoints", "geojson", "map"]:
        res = run(loader(target), strategy(target), a.count, a.seed)
        print(f"fuzz_parsers[{target}]: {res}")
        sys.stdout.flush()
        bad += res["crashes"]
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
