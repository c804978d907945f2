"""The job grid of a sweep: every (map, objective, method, seed), and the maps it reads.

A job names its map by the SHA-256 of the map file's bytes, so its result is a
function of (map file hash, objective, method, seed, params) alone: the map text
travels with the job (workers need no shared file system) and two files with the
same bytes are the same map.
"""

from __future__ import annotations

import glob
import hashlib
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from mavsurv.errors import InputError
from mavsurv.survey.survey_map import SurveyMap


@dataclass(frozen=True, slots=True, kw_only=True)
class MapSource:
    """A map file read once by the client.

    Attributes:
        path: the file as given (after glob expansion).
        name: the map's ``name`` field.
        sha256: hex SHA-256 of the file's bytes.
        text: the file's text (sent to the workers with each batch).
        objective: the map's own ``objective`` (route unless the file names tour or patrol).
    """

    path: str
    name: str
    sha256: str
    text: str
    objective: str = "route"
    fleet: bool = False
    """The map has a ``fleet:`` block, which a sweep does not plan (each job plans one drone's loop)."""

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> MapSource:
        """Read and validate a map file (a malformed map raises :class:`~mavsurv.errors.MapError`)."""
        p = os.fspath(path)
        try:
            data = Path(p).read_bytes()
        except OSError as exc:
            raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from None
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"{p}: not a UTF-8 text file") from None
        smap = SurveyMap.from_yaml_text(text, path=p)
        return cls(path=p, name=smap.name, sha256=hashlib.sha256(data).hexdigest(), text=text,
                   objective=smap.objective, fleet=smap.fleet is not None)


@dataclass(frozen=True, slots=True, kw_only=True)
class Job:
    """One run: a map, an objective, a method and a seed.

    ``seed`` is the planner's seed, as in ``mavsurv plan --seed``: the row of a
    route job is what ``mavsurv plan --grid MAP --method METHOD --seed SEED`` prints.
    """

    map_path: str
    map_name: str
    map_sha256: str
    objective: str
    method: str
    seed: int

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise ValueError(f"seed={self.seed} not understood (non-negative).")

    @property
    def key(self) -> tuple[str, str, str, int]:
        """What identifies the job's result: (map hash, objective, method, seed)."""
        return (self.map_sha256, self.objective, self.method, self.seed)

    @property
    def group(self) -> tuple[str, str, str]:
        """Jobs of one group cost about the same: (map hash, objective, method)."""
        return (self.map_sha256, self.objective, self.method)


def expand_maps(patterns: Sequence[str]) -> list[str]:
    """Map files named by ``patterns`` (paths or globs, ``**`` included), in order, without repeats.

    Raises:
        InputError: a path that is not a file, or a glob that matches none.
    """
    if not patterns:
        raise InputError("no map given (MAPS_OR_GLOBS...)")
    out: list[str] = []
    seen: set[str] = set()
    for pat in patterns:
        if not glob.has_magic(pat):
            if not os.path.isfile(pat):
                raise InputError(f"{pat}: no such map file")
            hits = [pat]
        else:
            hits = [h for h in sorted(glob.glob(pat, recursive=True)) if os.path.isfile(h)]
        if not hits:
            raise InputError(f"{pat}: matches no map file")
        for h in hits:
            real = os.path.realpath(h)
            if real not in seen:
                seen.add(real)
                out.append(h)
    return out


def parse_seeds(n: int | None, seed_list: str | None) -> list[int]:
    """Seeds from ``--seeds N`` (0..N-1) or ``--seed-list 1,5,9`` (one of them; default 10 seeds).

    Raises:
        InputError: both given, N < 1, or a list entry that is not a non-negative integer.
    """
    if n is not None and seed_list is not None:
        raise InputError("give --seeds N or --seed-list, not both")
    if seed_list is None:
        count = 10 if n is None else n
        if count < 1:
            raise InputError(f"--seeds {count}: need at least 1 seed")
        return list(range(count))
    seeds: list[int] = []
    for part in seed_list.split(","):
        s = part.strip()
        if not s.isdigit():
            raise InputError(f"--seed-list: {part.strip()!r} is not a non-negative integer")
        if int(s) not in seeds:
            seeds.append(int(s))
    if not seeds:
        raise InputError("--seed-list: no seed given")
    return seeds


def build_grid(maps: Iterable[MapSource], objectives: Sequence[str] | None, methods: Sequence[str] | None,
               seeds: Sequence[int]) -> list[Job]:
    """Every (map, objective, method, seed) job, grouped by map, objective and method.

    ``objectives=None`` runs each map's own objective (its ``objective:`` field); a list
    runs those objectives on every map.  ``methods=None`` runs every method of each objective.

    A method runs under every objective that offers it (see
    :data:`mavsurv.sweep.objectives.OBJECTIVES`); a map listed twice (same bytes) runs once.
    Every (map, objective) is checked here, before any cluster starts: the map under that
    objective (a route needs an end apart from its start, a loop two targets) and the
    objective's own limits (the route planner's table size).

    Raises:
        InputError: an unknown objective or method, a map that cannot be planned under an
            objective, or a map for which no requested method applies.
    """
    from mavsurv.sweep.objectives import OBJECTIVES, check_methods

    unique: list[MapSource] = []
    seen: set[str] = set()
    for src in maps:
        if src.sha256 not in seen:
            seen.add(src.sha256)
            unique.append(src)
    wanted = {src.sha256: list(objectives) if objectives is not None else [src.objective] for src in unique}
    check_methods(list(dict.fromkeys(o for objs in wanted.values() for o in objs)), methods)
    jobs: list[Job] = []
    for src in unique:
        pairs = [(o, m) for o in wanted[src.sha256] for m in OBJECTIVES[o].methods if methods is None or m in methods]
        if not pairs:
            offered = ", ".join(dict.fromkeys(m for o in wanted[src.sha256] for m in OBJECTIVES[o].methods))
            raise InputError(f"{src.path}: --methods {', '.join(methods or ())} not offered by its objective "
                             f"{', '.join(wanted[src.sha256])} (which takes {offered})")
        for obj in wanted[src.sha256]:
            check_map(src, obj)
        jobs += [Job(map_path=src.path, map_name=src.name, map_sha256=src.sha256, objective=obj,
                     method=meth, seed=s) for obj, meth in pairs for s in seeds]
    return jobs


def check_map(src: MapSource, objective: str) -> None:
    """Refuse a map that ``objective`` cannot plan: its rules for the map and its size limits.

    Raises:
        InputError: e.g. a route over estate-50x50 (its tables would not fit), naming the file.
    """
    from mavsurv.survey.map_fields import OBJECTIVES as MAP_OBJECTIVES
    from mavsurv.sweep.objectives import OBJECTIVES

    # a registered objective that is not a map's (route, tour, patrol) reads the map as it is
    smap = SurveyMap.from_yaml_text(src.text, path=src.path,
                                    objective=objective if objective in MAP_OBJECTIVES else None)
    check = OBJECTIVES[objective].check
    if check is not None:
        check(smap)
