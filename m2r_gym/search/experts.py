"""``m2r experts``: the expert library, a per-module gait searched for each of many training assemblies.

Each expert is one training-split assembly of Locomotion-v0 (3–8 modules, stratified: the module counts
take turns) with the best per-module gait (:class:`~m2r_gym.control.cpg.ModuleGait`) that
:func:`~m2r_gym.search.gait.search_module_gait` found for it on the library's own search episodes
(:data:`LIBRARY_SEED` + k). The library never holds a test-split assembly, nor one of the dynamics classes
of the locomotion protocol's validation and tuning sets: those stay unseen by anything learned from it.

The file is JSON Lines, one expert per line (:meth:`Expert.to_line`): the assembly's JSON, its dynamics
class, the gait, the speeds, and the search's settings. It is written as the searches finish, so a crash
loses at most the assemblies in progress and a rerun skips the finished ones; a line that is not JSON, or
belongs to another library (another format, budget, episode count or draw), is an error naming the line.
docs/experts.md is the shipped library's card.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from m2r_gym.control.cpg import ModuleGait
from m2r_gym.dynamics.classes import dynamics_signature
from m2r_gym.evaluation.protocol import default_protocol, held_out_assemblies
from m2r_gym.evaluation.tasks import LOCOMOTION
from m2r_gym.robot import schema
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ConfigError
from m2r_gym.util.resources import DATA

ENV = LOCOMOTION  #: the env of the library's searches
FORMAT = "m2r_gym.experts/1"  # the library file format (named before the module moved to search/)
LIBRARY_SEED = 800_000  #: the search episodes' seeds: LIBRARY_SEED + k, those of no evaluation nor other search
DRAW_SEED = 4242  #: the default seed of the library's assembly draw
EXPERTS = DATA / "experts.jsonl"  #: the shipped library
SETTINGS = ("format", "draw_seed", "budget", "episodes", "episode_seconds", "search_seed")  # one library's identity


@dataclass(frozen=True)
class Expert:
    """One assembly of the library and the gait searched for it."""

    assembly: Assembly
    gait: ModuleGait
    speed: float  #: [m/s] the gait's mean forward speed on the search episodes
    cpg_speed: float  #: [m/s] the one-for-all gait's (``configs/gait.yaml``) on the same episodes
    seconds: float  #: the search's wall time
    settings: dict[str, Any]  #: the library's :data:`SETTINGS`
    #: every evaluation of the search, ``(the gait's point in the per-module unit box, its speed)``: the data of a
    #: speed predictor (lines written before the library kept them have none)
    evaluations: tuple[tuple[tuple[float, ...], float], ...] = ()

    @property
    def dynamics_class(self) -> str:
        return dynamics_signature(self.assembly)

    def to_line(self) -> str:
        """The expert as one line of JSON."""
        doc = {**self.settings, "hash": self.assembly.canonical_hash(), "n_modules": self.assembly.n_modules,
               "dynamics_class": self.dynamics_class, "assembly": self.assembly.to_dict(),
               "gait": self.gait.to_dict(), "speed": self.speed, "cpg_speed": self.cpg_speed,
               "seconds": self.seconds}  # fmt: skip
        if self.evaluations:
            doc["evaluations"] = [[list(x), v] for x, v in self.evaluations]
        return json.dumps(doc, sort_keys=False)

    @classmethod
    def from_line(cls, line: str, where: str) -> Expert:
        """Strict: a malformed line, a missing or unknown key is a :class:`ConfigError` naming ``where``."""
        required = {*SETTINGS, "hash", "n_modules", "dynamics_class", "assembly", "gait", "speed", "cpg_speed",
                    "seconds"}  # fmt: skip
        try:
            doc = schema.load_document(line, "json", ConfigError) if line.strip() else None
            doc = schema.check_keys(doc, required, {"evaluations"}, where, ConfigError)
            if doc["format"] != FORMAT:
                raise ConfigError(f"{where}: format {doc['format']!r}, expected {FORMAT!r}: not an expert library")
            asm = Assembly.from_dict(doc["assembly"])
            if asm.canonical_hash() != doc["hash"]:
                raise ConfigError(f"{where}: the assembly's hash is not the line's {doc['hash']!r}")
            gait = ModuleGait.from_dict(doc["gait"], f"{where}.gait")
            speeds = [schema.as_float(doc[k], f"{where}.{k}", ConfigError) for k in ("speed", "cpg_speed", "seconds")]
            width = 2 * asm.n_modules + 1
            evaluations = tuple((tuple(float(v) for v in x), float(s)) for x, s in doc.get("evaluations", []))
            if any(len(x) != width for x, _ in evaluations):
                raise ConfigError(f"{where}.evaluations: expected points of {width} values (2n + 1)")
        except (ValueError, TypeError) as exc:  # AssemblyError, ConfigError, a malformed evaluation
            message = str(exc)
            raise ConfigError(message if message.startswith(where) else f"{where}: {message}") from None
        return cls(asm, gait, *speeds, {k: doc[k] for k in SETTINGS}, evaluations)


def excluded_classes() -> set[str]:
    """The dynamics classes of the locomotion protocol's validation and tuning sets: never in the library."""
    protocol = default_protocol(ENV)
    return {dynamics_signature(a) for name in ("validation", "tuning") for a in protocol.assemblies(name)}


def library_assemblies(count: int, seed: int = DRAW_SEED) -> list[Assembly]:
    """``count`` training-split assemblies of distinct dynamics classes, the module counts of the locomotion
    protocol (3–8) taking turns (a count whose classes run out drops out of the turns). The first ``k`` of a
    draw are the draw of ``k``: a library can grow."""
    if count < 1:
        raise ValueError(f"assemblies: expected at least 1, got {count}")
    protocol = default_protocol(ENV)
    excluded = excluded_classes()
    strata = [held_out_assemblies("train", seed, (n,), count, protocol.locked_terminal, repeat=False,
                                  accept=lambda a: dynamics_signature(a) not in excluded)
              for n in protocol.module_counts]  # fmt: skip
    out = [s[rank] for rank in range(count) for s in strata if rank < len(s)][:count]
    if len(out) < count:
        raise ValueError(f"assemblies: the train split has only {len(out)} classes of {protocol.module_counts} modules")
    return out


def read_library(path: str | Path, settings: dict[str, Any] | None = None) -> list[Expert]:
    """The experts of the library at ``path`` (none if it does not exist). With ``settings``, a line of a
    library with other :data:`SETTINGS` is an error naming the line."""
    path = Path(path)
    if not path.exists():
        return []
    experts = []
    for k, line in enumerate(schema.read_text(path, ConfigError).splitlines(), start=1):
        expert = Expert.from_line(line, f"{path} line {k}")
        if settings is not None and expert.settings != settings:
            other = {key: expert.settings[key] for key in SETTINGS if expert.settings[key] != settings[key]}
            raise ConfigError(f"{path} line {k}: a library of other settings ({other}; this run's: "
                              f"{ {key: settings[key] for key in other} }): use another --out")  # fmt: skip
        experts.append(expert)
    return experts


def _drop_unfinished_line(path: Path) -> None:
    """Cut a last line without its newline: the write a crash interrupted (every finished line ends in one)."""
    if not path.exists():
        return
    text = path.read_bytes()
    if text and not text.endswith(b"\n"):
        kept = text[: text.rfind(b"\n") + 1]
        line = kept.count(b"\n") + 1
        print(f"{path}: dropped an unfinished last line (line {line}): its assembly is searched again")
        path.write_bytes(kept)


def _search(job: tuple[str, dict[str, Any]]) -> str:
    """One assembly's search (a Ray task's body): its library line."""
    from m2r_gym.search.gait import module_x0, search_module_gait

    asm_json, settings = job
    asm = Assembly.from_json(asm_json)
    start = time.perf_counter()
    record: list[tuple[ModuleGait, float]] = []
    gait, summary = search_module_gait(asm, settings["budget"], settings["episodes"], seed=0,
                                       episode_seconds=settings["episode_seconds"],
                                       n_modules=default_protocol(ENV).n_modules,
                                       seed_base=settings["search_seed"], record=record)  # fmt: skip
    evaluations = tuple((tuple(round(float(v), 6) for v in module_x0(g)), s) for g, s in record)
    expert = Expert(asm, gait, summary["forward_speed"], summary["start_forward_speed"],
                    time.perf_counter() - start, settings, evaluations)  # fmt: skip
    return expert.to_line()


def build_library(
    path: str | Path,
    count: int,
    budget: int,
    episodes: int = 1,
    seed: int = DRAW_SEED,
    use_ray: bool = False,
    address: str | None = None,
    progress: Callable[[int, int], Callable[[], None]] | None = None,
) -> list[Expert]:
    """Search the ``count`` assemblies of :func:`library_assemblies` not yet in ``path``'s library, appending
    each line as its search finishes (as Ray tasks with ``use_ray``, on the cluster at ``address`` if given);
    the whole library. ``progress(done, total)`` gives the callback run after each search."""
    from m2r_gym.util.distributed import map_jobs, workers_session

    if budget < 2 or episodes < 1:
        raise ValueError(f"budget, episodes: expected at least 2 and 1, got {budget} and {episodes}")
    protocol = default_protocol(ENV)
    settings = {"format": FORMAT, "draw_seed": seed, "budget": budget, "episodes": episodes,
                "episode_seconds": protocol.episode_seconds, "search_seed": LIBRARY_SEED}  # fmt: skip
    path = Path(path)
    _drop_unfinished_line(path)
    done = {e.assembly.canonical_hash() for e in read_library(path, settings)}
    planned = library_assemblies(count, seed)
    todo = [a for a in planned if a.canonical_hash() not in done]
    tick = progress(len(planned) - len(todo), len(planned)) if progress is not None else None
    path.parent.mkdir(parents=True, exist_ok=True)
    with workers_session(use_ray, address), path.open("a") as out:

        def append(_job, line: str) -> None:
            out.write(line + "\n")
            out.flush()
            if tick is not None:
                tick()

        map_jobs(_search, [(a.to_json(), settings) for a in todo], use_ray, on_result=append)
    return read_library(path, settings)


def speed_table(experts: Sequence[Expert]) -> str:
    """The library's card as a markdown table: per module count, the assemblies, the searched gaits' speeds
    (median and quartiles) against the one-for-all gait's on the same episodes, the share that moves (faster
    than the protocol's success speed) and the searches' wall time."""
    threshold = default_protocol(ENV).success_speed

    def quartiles(x: np.ndarray) -> str:
        return f"{np.median(x):.3f} ({np.percentile(x, 25):.3f}–{np.percentile(x, 75):.3f})"

    lines = ["| modules | assemblies | searched gait [m/s]: median (IQR) | one-for-all gait [m/s] | moving, searched "
             "| moving, one-for-all | search wall time [s] |", "|---:|---:|---|---|---:|---:|---:|"]  # fmt: skip
    for n in [*sorted({e.assembly.n_modules for e in experts}), None]:
        part = [e for e in experts if n is None or e.assembly.n_modules == n]
        speed, cpg = np.array([e.speed for e in part]), np.array([e.cpg_speed for e in part])
        lines.append(f"| {n if n is not None else 'all'} | {len(part)} | {quartiles(speed)} | {quartiles(cpg)} | "
                     f"{np.mean(speed > threshold):.0%} | {np.mean(cpg > threshold):.0%} | "
                     f"{sum(e.seconds for e in part):.0f} |")  # fmt: skip
    return "\n".join(lines)


def module_descriptors(asm: Assembly) -> np.ndarray:
    """Each module's place in the tree, in breadth-first order from the base: its parent edge's way (−1 at
    the base), whether the edge starts at the module, its depth and its number of children."""
    depth = asm.depth()
    rows = []
    for m in asm.traversal("bfs"):
        e = asm.parent_edge(m)
        children = sum(1 for c in range(asm.n_modules) if c != asm.base and asm.parent(c) == m)
        rows.append((-1 if e is None else e.way, int(e is not None and e.src == m), depth[m], children))
    return np.array(rows)


def nearest_expert(asm: Assembly, library: Sequence[Expert]) -> Expert:
    """The expert of ``asm``'s module count whose modules, paired in breadth-first order, differ from
    ``asm``'s in the fewest :func:`module_descriptors` (ties: the first in the library)."""
    same = [e for e in library if e.assembly.n_modules == asm.n_modules]
    if not same:
        raise ValueError(f"library: no expert of {asm.n_modules} modules")
    mine = module_descriptors(asm)
    return min(same, key=lambda e: int(np.sum(module_descriptors(e.assembly) != mine)))


def transferred_gait(expert: Expert, asm: Assembly) -> ModuleGait:
    """``expert``'s gait on ``asm`` (of the same module count): module values paired in breadth-first order."""
    theirs, mine = list(expert.assembly.traversal("bfs")), list(asm.traversal("bfs"))
    order = np.empty(asm.n_modules, dtype=int)
    order[mine] = theirs  # asm's module mine[k] takes the expert's module theirs[k]
    g = expert.gait
    amplitudes, phases = (tuple(np.asarray(v)[order]) for v in (g.amplitudes, g.phases))
    offsets = tuple(np.asarray(g.offsets)[order]) if g.offsets else ()
    return ModuleGait(g.frequency, amplitudes, phases, offsets, g.ramp_seconds)
