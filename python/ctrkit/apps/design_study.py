"""Running a design study on Dask (``ctrkit design``, docs/design-format.md).

The optimiser (``ctrkit.design.Search``) runs here, in the client; the new designs
of each generation are split into batches, about TASKS_PER_WORKER a worker, each one
Dask task (``evaluate_design`` in turn; retried on another worker when its worker
dies). Each result is appended to ``DIR/designs.csv`` (written, flushed and fsynced
as its batch arrives) before anything else happens to it, so a study killed at any
moment has lost at most the designs in flight. Restarted with the same study and
seed, the search is replayed: pymoo asks for the same designs in the same order
when told the same results, and a design found in the table is told its stored
result instead of being evaluated. ``DIR/study.json`` holds what the table belongs
to (the study file's SHA-256, the seed); another study or seed in the same folder
is refused.

Results: ``DIR/pareto.png`` and ``.pdf``, ``DIR/best.yaml`` (a robot file),
``DIR/best_scene.yaml`` (the scene's beads it reaches), ``DIR/summary.json``.
"""

from __future__ import annotations

import csv
import fcntl
import hashlib
import io
import json
import logging
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from .._version import __version__
from ..design import DesignProblem, Search, design_key, evaluate_design, evaluate_start, objectives
from ..errors import Error, InputError
from ..io.atomic import atomic_savefig, atomic_write_bytes
from ..io.json_text import dumps as json_dumps
from ..io.robot_file import json_safe
from ..io.robot_writer import write_robot_file

__all__ = ["DesignTable", "StudyProgress", "connect", "run_study"]

#: Generations in a row that bring no new design before the search is declared done.
MAX_STALE_GENERATIONS = 50
#: Tasks a generation's new designs are split into, per worker.
TASKS_PER_WORKER = 4
#: How long a scheduler given by --scheduler has to answer, s.
CONNECT_TIMEOUT = 5.0


def _columns(problem: DesignProblem) -> list[str]:
    tubes = [f"tube{i + 1}_{k}" for i in range(problem.num_tubes)
             for k in ("curvature", "curved_length", "straight_length", "size")]
    return (["key", "kind", "generation", "member", "worker"] + tubes + ["x"] +
            ["feasible", "reached", "targets", "poses", "reached_fraction", "min_stability", "max_strain", "cost",
             "violation_strain", "violation_nesting", "violation_length", "violation_stability", "violation_robot",
             "translation_samples", "equilibria", "seeds", "ik_evaluations", "ik_tries", "survey_ms", "reach_ms",
             "evaluation_ms", "seconds", "reached_mask", "error"])


_TEXT = {"key", "kind", "worker", "reached_mask", "error"}
_INT = {"generation", "member", "reached", "targets", "poses", "translation_samples", "equilibria", "seeds",
        "ik_evaluations", "ik_tries"}


def _cell(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)  # round-trip exact: a resumed search is told the same numbers
    if isinstance(value, (list, tuple)):
        return " ".join(repr(float(v)) for v in value)
    return str(value)


def _parse(name: str, cell: str):
    if name in _TEXT or name.endswith("_size"):
        return cell
    if name in _INT:
        return int(cell)
    if name == "feasible":
        if cell not in ("0", "1"):
            raise ValueError(cell)
        return cell == "1"
    if name == "x":
        return [float(v) for v in cell.split()]
    return float(cell)


class DesignTable:
    """``DIR/designs.csv``: one row per evaluated design, appended and fsynced as each
    arrives; read back on resume (a torn last line, from a kill mid-write, is dropped)."""

    def __init__(self, path: Path, columns: list[str]):
        self.path, self.columns = path, columns
        self.rows: dict[str, dict] = {}
        if path.exists():
            self._load()
        else:
            atomic_write_bytes(path, (",".join(columns) + "\n").encode())
        self._file = open(path, "a", encoding="utf-8", newline="")

    def _load(self) -> None:
        text = self.path.read_text(encoding="utf-8")
        if not text.endswith("\n"):  # a row cut short by a kill: drop it
            text = text[:text.rfind("\n") + 1]
            with open(self.path, "r+", encoding="utf-8") as f:
                f.truncate(len(text.encode("utf-8")))
        lines = list(csv.reader(io.StringIO(text)))
        if not lines or lines[0] != self.columns:
            raise InputError(f"{self.path}: not the results table of this study (its columns differ); "
                             "use another output folder")
        for number, cells in enumerate(lines[1:], start=2):
            if len(cells) != len(self.columns):
                raise InputError(f"{self.path}: line {number} has {len(cells)} cells, expected {len(self.columns)}")
            row = {}
            for name, cell in zip(self.columns, cells):
                try:
                    row[name] = _parse(name, cell)
                except ValueError:
                    raise InputError(f"{self.path}: line {number}, column {name}: {cell!r} is not what that "
                                     "column holds (a damaged table); use another output folder") from None
            self.rows[row["key"]] = row

    def append(self, row: dict) -> None:
        """Writes one row and makes it durable before returning."""
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow([_cell(row.get(c, "")) for c in self.columns])
        self._file.write(buf.getvalue())
        self._file.flush()
        os.fsync(self._file.fileno())
        self.rows[row["key"]] = row

    def close(self) -> None:
        """Closes the file."""
        self._file.close()

    def search_rows(self) -> list[dict]:
        """The search's designs (not the start)."""
        return [r for r in self.rows.values() if r["kind"] == "search"]


@dataclass
class StudyProgress:
    """What the progress callback is told after every design."""
    done: int  #: search designs in the table
    total: int  #: the budget
    new: int  #: evaluated in this run
    seconds: float  #: since this run started
    best: Optional[dict] = None  #: the best feasible row so far
    workers: int = 0
    generation: int = 0
    extra: dict = field(default_factory=dict)


def connect(scheduler: Optional[str], workers: Optional[int]):
    """A Dask client: on the scheduler at ``scheduler`` (an InputError naming it when none
    answers), else on a new LocalCluster of ``workers`` worker processes (default: one a
    core), one thread each. Returns (client, cluster or None)."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"--scheduler {scheduler}: no Dask scheduler answered within "
                             f"{CONNECT_TIMEOUT:g} s ({' '.join(str(exc).split()) or type(exc).__name__})") from None
        return client, None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.CRITICAL)
    return Client(cluster, set_as_default=False), cluster


def _evaluate_batch(problem: DesignProblem, xs: list) -> list:
    """One Dask task: designs xs evaluated in turn (None: the study's base robot), each
    row with the worker's address."""
    from distributed import get_worker

    try:
        where = get_worker().address
    except ValueError:  # run outside a worker (tests)
        where = ""
    rows = []
    for x in xs:
        row = evaluate_start(problem) if x is None else evaluate_design(problem, x)
        row["worker"] = where
        rows.append(row)
    return rows


def _workers(client, scheduler: Optional[str], workers: Optional[int]) -> int:
    if scheduler is None:
        return workers or os.cpu_count() or 1
    return max(1, len(client.scheduler_info(n_workers=-1)["workers"]))


def _best(rows: list) -> Optional[dict]:
    """The best feasible row: most targets reached, then the largest stability margin, then the lowest cost."""
    feasible = [r for r in rows if r["feasible"]]
    if not feasible:
        return None
    return max(feasible, key=lambda r: (r["reached_fraction"], r["min_stability"], -r["cost"]))


def _meta(out: Path, problem: DesignProblem, seed: int, write: bool = True) -> None:
    """Refuses a folder holding another study's or seed's results; writes study.json when new."""
    path = out / "study.json"
    meta = {"study": problem.name, "study_sha256": problem.sha256, "seed": int(seed), "robot_hash": problem.base_hash}
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            raise InputError(f"{path}: damaged; use another output folder") from None
        for key in ("study_sha256", "seed", "robot_hash"):
            if old.get(key) != meta[key]:
                what = {"study_sha256": "another study file (or this one changed)", "seed": f"seed {old.get('seed')}",
                        "robot_hash": "another base robot"}[key]
                raise InputError(f"{out}: holds the results of {what}; resume with the same study and --seed, "
                                 "or use another output folder")
        return
    if write:
        atomic_write_bytes(path, (json.dumps(meta, indent=2) + "\n").encode())


def _lock(out: Path):
    f = open(out / ".lock", "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise InputError(f"{out}: another ctrkit design is writing this folder") from None
    return f


def run_study(problem: DesignProblem, out: Path, *, budget: int, seed: int, workers: Optional[int] = None,
              scheduler: Optional[str] = None, on_progress: Optional[Callable[[StudyProgress], None]] = None,
              on_connected: Optional[Callable[[int], None]] = None) -> dict:
    """Runs (or resumes) a study into folder ``out``; returns the summary (also written)."""
    from distributed import as_completed

    t0 = time.perf_counter()
    _meta(out, problem, seed, write=False)  # refuse another study's folder before starting anything
    client, cluster = connect(scheduler, workers)  # an unreachable scheduler leaves no folder behind
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = _lock(out)
    except BaseException:
        client.close()
        if cluster is not None:
            cluster.close()
        raise
    try:
        _meta(out, problem, seed)
        table = DesignTable(out / "designs.csv", _columns(problem))
        try:
            nworkers = _workers(client, scheduler, workers)
            if on_connected is not None:
                on_connected(nworkers)
            new = 0
            t_search = time.perf_counter()  # reset when the search starts: designs/s are the search's
            state = StudyProgress(len(table.search_rows()), budget, 0, 0.0, _best(table.search_rows()), nworkers)

            def record(row: dict) -> None:
                nonlocal new
                table.append(row)
                if row["kind"] == "search":
                    new += 1
                    state.done += 1
                    if row["feasible"] and (state.best is None or _best([state.best, row]) is row):
                        state.best = row
                state.new, state.seconds = new, time.perf_counter() - t_search
                if on_progress is not None:
                    on_progress(state)

            if "start" not in table.rows:
                row = client.submit(_evaluate_batch, problem, [None], key=f"ctrkit-design-start-{problem.sha256[:16]}",
                                    retries=3, pure=False).result()[0]
                row.update(key="start", kind="start", generation=-1, member=-1)
                record(row)
            if on_progress is not None:
                on_progress(state)
            search = Search(problem, seed)
            stale = 0
            t_search = time.perf_counter()
            while state.done < budget and stale < MAX_STALE_GENERATIONS:
                xs = search.ask()
                keys = [design_key(problem.decode(x)) for x in xs]
                fresh, seen = [], set()
                for k, (x, key) in enumerate(zip(xs, keys)):
                    if key not in table.rows and key not in seen:
                        seen.add(key)
                        fresh.append((k, x, key))
                room = budget - state.done
                cut = len(fresh) > room
                fresh = fresh[:room]
                stale = 0 if fresh else stale + 1
                # Batches of designs, about TASKS_PER_WORKER a worker: Dask's cost per task (a few ms,
                # tens under load) shared by the batch, and still every worker busy to the end.
                size = max(1, math.ceil(len(fresh) / (TASKS_PER_WORKER * _workers(client, scheduler, workers))))
                futures = {}
                for b in range(0, len(fresh), size):
                    batch = fresh[b:b + size]
                    digest = hashlib.sha1("/".join(key for _, _, key in batch).encode()).hexdigest()[:16]
                    fut = client.submit(_evaluate_batch, problem, [x for _, x, _ in batch], retries=3, pure=False,
                                        key=f"ctrkit-design-{problem.sha256[:12]}-{digest}")
                    futures[fut] = batch
                for fut in as_completed(list(futures), loop=client.loop):
                    batch = futures[fut]
                    try:
                        found = fut.result()
                    except Exception as exc:  # a task that failed on every retry (workers died, or a bug)
                        raise Error(f"designs {search.generation}.{batch[0][0]}-{batch[-1][0]} failed on the Dask "
                                    f"workers: {type(exc).__name__}: {' '.join(str(exc).split())}") from exc
                    for (k, _, key), row in zip(batch, found):
                        row.update(key=key, kind="search", generation=search.generation, member=k)
                        record(row)
                state.generation = search.generation
                if cut:
                    break
                search.tell([table.rows[key] for key in keys])
            seconds = time.perf_counter() - t0
            search_seconds = time.perf_counter() - t_search
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        table.close()
        return _results(problem, out, table, seconds=seconds, search_seconds=search_seconds, workers=nworkers, new=new,
                        seed=seed, budget=budget, scheduler=scheduler, stale=stale >= MAX_STALE_GENERATIONS)
    finally:
        lock.close()


def _design_json(problem: DesignProblem, row: dict) -> dict:
    tubes = []
    for i in range(problem.num_tubes):
        size = row[f"tube{i + 1}_size"]
        c = problem.catalogue.get(size)
        tubes.append({"curvature": row[f"tube{i + 1}_curvature"], "curved_length": row[f"tube{i + 1}_curved_length"],
                      "straight_length": row[f"tube{i + 1}_straight_length"], "size": size,
                      "outer_diameter": c.outer_diameter if c else None,
                      "inner_diameter": c.inner_diameter if c else None, "E": c.E if c else None})
    return {"key": row["key"], "targets_reached_fraction": row["reached_fraction"], "targets_reached": row["reached"],
            "targets": row["targets"], "reached": [problem.target_names[k] for k, c in enumerate(row["reached_mask"])
                                                   if c == "1"],
            "min_stability": row["min_stability"], "max_strain": row["max_strain"], "cost": row["cost"],
            "feasible": row["feasible"], "tubes": tubes}


def pareto_mask(rows: list) -> np.ndarray:
    """Which feasible rows no other feasible row dominates in (reached, stability, cost)."""
    f = np.array([objectives(r)[0] for r in rows]) if rows else np.zeros((0, 3))
    feasible = np.array([r["feasible"] for r in rows], dtype=bool)
    keep = feasible.copy()
    for i in np.flatnonzero(feasible):
        others = f[feasible]
        if np.any(np.all(others <= f[i], axis=1) & np.any(others < f[i], axis=1)):
            keep[i] = False
    return keep


def _plot(problem: DesignProblem, out: Path, rows: list, start: Optional[dict], best: Optional[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    feasible = [r for r in rows if r["feasible"]]
    front = [r for r, k in zip(rows, pareto_mask(rows)) if k]
    infeasible = [r for r in rows if not r["feasible"] and math.isfinite(r["min_stability"])]
    targets = problem.num_targets
    margin = problem.study.stability_margin
    left = min([margin - 0.2] + [r["min_stability"] for r in feasible])  # snapping designs go far below: clipped
    for ax, (xkey, xlabel) in zip(axes, (("min_stability", "worst stability margin (survey minimum)"),
                                         ("cost", "cost (catalogue price x length)"))):
        if infeasible:
            xs = [max(r[xkey], left) if xkey == "min_stability" else r[xkey] for r in infeasible]
            ax.scatter(xs, [r["reached"] for r in infeasible], s=8, c="0.8",
                       label="violates a constraint" + (" (clipped at the left)" if xkey == "min_stability" else ""))
        if feasible:
            sc = ax.scatter([r[xkey] for r in feasible], [r["reached"] for r in feasible], s=12,
                            c=[r["cost"] if xkey == "min_stability" else r["min_stability"] for r in feasible],
                            cmap="viridis", label="feasible")
            fig.colorbar(sc, ax=ax, label="cost" if xkey == "min_stability" else "worst stability margin")
        if front:
            ax.scatter([r[xkey] for r in front], [r["reached"] for r in front], s=70, facecolors="none",
                       edgecolors="tab:red", linewidths=1.5, label="Pareto set", zorder=4)
        if xkey == "min_stability":
            ax.axvline(margin, color="tab:red", lw=0.8, ls="--", label=f"margin {margin:g}")
            ax.set_xlim(left - 0.02, 1.02)
        for r, marker, name in ((start, "*", f"start ({problem.base_name})"), (best, "D", "best")):
            if r is not None and math.isfinite(r[xkey]):
                ax.scatter([r[xkey]], [r["reached"]], s=90, marker=marker, facecolors="none", edgecolors="black",
                           linewidths=1.5, label=name, zorder=5)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"targets reached (of {targets})")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="lower left")
    fig.suptitle(f"design study {problem.name}: {len(rows)} designs")
    fig.tight_layout()
    atomic_savefig(fig, out / "pareto.png", dpi=120)
    atomic_savefig(fig, out / "pareto.pdf")
    plt.close(fig)


def _scene_of(problem: DesignProblem, keep: list):
    """The study's bead scene with only the beads whose (0-based) numbers are in `keep`; None when none."""
    from ..io.scene_file import Die, Scene, load_scene

    scene = load_scene(problem.study.scene)
    dice, k = [], 0
    for d in scene.dice:
        faces = tuple(f for j, f in enumerate(d.faces) if k + j in keep)
        k += len(d.faces)
        if faces:
            dice.append(Die(d.center, d.inradius, d.rotation, d.post_top, faces))
    return Scene(scene.name, f"{problem.name}-best", scene.bead_diameter, tuple(dice)) if dice else None


def _demo_scene(problem: DesignProblem, robot, row: dict):
    """The beads of the study's scene a design reaches that ``ctrkit demo`` can visit: the
    reached ones, planned as the demo plans them (``bead_task.plan_visits``: the loop's IK
    simulated over every move), a bead the planner would lose dropped and the rest planned
    again. Returns (scene or None, kept bead numbers, dropped bead numbers)."""
    from ..ik import ExactKinematics
    from .bead_task import PlanError, plan_visits

    if problem.study.scene is None:
        return None, [], []
    beads = [k for k, name in enumerate(problem.target_names) if name.startswith("bead ")]
    keep = [k for k in beads if row["reached_mask"][k] == "1"]  # the scene's beads are the first targets
    dropped = []
    while keep:
        scene = _scene_of(problem, keep)
        try:
            plan_visits(scene, ExactKinematics(robot), robot.home())
            return scene, keep, dropped
        except PlanError as exc:
            dropped.append(keep.pop(exc.bead))
    return None, keep, dropped


def _old_summary(out: Path) -> dict:
    try:
        return json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return {}


def _results(problem: DesignProblem, out: Path, table: DesignTable, *, seconds: float, search_seconds: float,
             workers: int, new: int,
             seed: int, budget: int, scheduler: Optional[str], stale: bool) -> dict:
    rows = table.search_rows()
    start = table.rows.get("start")
    best = _best(rows)
    _plot(problem, out, rows, start, best)
    if best is not None:
        design = problem.decode(best["x"])
        data = problem.robot_data(design, name=f"{problem.name}-best")
        write_robot_file(out / "best.yaml", json_safe(data),
                         comment=f"The best design of study {problem.name} (ctrkit design, seed {seed}, {len(rows)} "
                                 f"designs):\n{best['reached']} of {best['targets']} targets reached, worst stability "
                                 f"margin {best['min_stability']:.3f}, max strain {100 * best['max_strain']:.2f} %.")
        old = _old_summary(out)
        if (old.get("best") or {}).get("key") == best["key"] and old.get("best_scene") and \
                (out / old["best_scene"]).exists():  # the same best as last time: planned already
            names = list(problem.target_names)
            kept = [names.index(n) for n in old["best_scene_beads"]]
            dropped = [names.index(n) for n in old["best_scene_dropped"]]
            scene = _scene_of(problem, kept)
        else:
            scene, kept, dropped = _demo_scene(problem, problem.robot(design, name=f"{problem.name}-best"), best)
        if scene is not None:
            atomic_write_bytes(out / "best_scene.yaml", (
                f"# The beads of {problem.study.scene} that the best design of study {problem.name} reaches "
                "and ctrkit demo's planner visits (ctrkit design). Format: docs/scene-format.md.\n"
                + scene.to_yaml()).encode())
    else:
        (out / "best.yaml").unlink(missing_ok=True)
        scene, kept, dropped = None, [], []
    if scene is None:
        (out / "best_scene.yaml").unlink(missing_ok=True)
    summary = {
        "study": problem.name,
        "designs_evaluated": len(rows),
        "evaluated_this_run": new,
        "budget": budget,
        "seed": seed,
        "best": _design_json(problem, best) if best is not None else None,
        "best_scene": "best_scene.yaml" if scene is not None else None,
        "best_scene_beads": [problem.target_names[k] for k in kept],
        "best_scene_dropped": [problem.target_names[k] for k in dropped],
        "start": _design_json(problem, start) if start is not None else None,
        "pareto_designs": int(pareto_mask(rows).sum()),
        "feasible_designs": sum(1 for r in rows if r["feasible"]),
        "seconds": seconds,
        "workers": workers,
        "scheduler": scheduler,
        "search_seconds": search_seconds,
        "designs_per_second": new / search_seconds if search_seconds > 0 and new else None,
        "evaluation_ms_median": float(np.median([r["evaluation_ms"] for r in rows if r["equilibria"] > 0]))
        if any(r["equilibria"] > 0 for r in rows) else None,
        "search_exhausted": stale,
        "ctrkit": __version__,
    }
    atomic_write_bytes(out / "summary.json", (json_dumps(summary, indent=2) + "\n").encode())
    return summary
