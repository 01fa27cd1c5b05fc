"""``ctrkit design``: a tube design study on Dask workers (docs/design-format.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..io import json_text
from .common import UsageError

MAX_BUDGET = 1_000_000
MAX_WORKERS = 1024


def add_parser(sub) -> None:
    """Adds ``ctrkit design`` to the command parsers ``sub``."""
    p = sub.add_parser("design", help="tube design study: search curvatures, lengths and catalogue sizes for a "
                                      "task, on Dask workers (docs/design-format.md)")
    p.add_argument("study", metavar="STUDY.yaml")
    p.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="results folder: designs.csv, pareto.png/.pdf, best.yaml, summary.json; a folder "
                        "holding a killed run of the same study and seed is resumed")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="worker processes of the local Dask cluster (default: one a core)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing Dask cluster's scheduler, e.g. tcp://10.0.0.5:8786 (its workers need "
                            "ctrkit installed)")
    p.add_argument("--budget", type=int, default=200, metavar="N",
                   help="designs to evaluate in all (default 200; a resumed study counts those in the table)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the search (default 0)")
    p.add_argument("--json", action="store_true", help="print summary.json instead of the table")
    p.set_defaults(func=run)


def _fmt(d: dict) -> tuple:
    return (f"{d['targets_reached']} of {d['targets']}", f"{d['min_stability']:.3f}",
            f"{100 * d['max_strain']:.2f}", f"{d['cost']:.2f}", "yes" if d["feasible"] else "no")


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit design``; returns its exit status (docs/cli.md)."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from ..apps.design_study import run_study
    from ..design import setup_problem
    from ..io.study_file import read_study

    if not 1 <= args.budget <= MAX_BUDGET:
        raise UsageError(f"--budget must be in [1, {MAX_BUDGET}], got {args.budget}")
    if args.workers is not None and not 1 <= args.workers <= MAX_WORKERS:
        raise UsageError(f"--workers must be in [1, {MAX_WORKERS}], got {args.workers}")
    if args.scheduler is not None and "://" not in args.scheduler:
        raise UsageError(f"--scheduler {args.scheduler}: give an address such as tcp://HOST:PORT")
    problem = setup_problem(read_study(args.study))
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise UsageError(f"-o {out}: exists and is not a folder")
    err = Console(stderr=True)
    from ..apps.progress import ProgressReport

    # The bar on a terminal; elsewhere (a log, CI) a line every few seconds.
    bar = Progress(TextColumn("designs"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[rate]}"),
                   TextColumn("{task.fields[best]}"), TimeElapsedColumn(), console=err, transient=False,
                   disable=not err.is_terminal)
    with ProgressReport(f"design {problem.name}", bar=False, enabled=not err.is_terminal) as lines, bar as progress:
        task = progress.add_task("designs", total=args.budget, rate="", best="")

        def report(state):
            rate = f"{state.new / state.seconds:.1f} designs/s" if state.seconds > 0 and state.new else ""
            best = ""
            if state.best is not None:
                b = state.best
                best = f"best: {b['reached']}/{b['targets']} targets, stability {b['min_stability']:.2f}"
            progress.update(task, completed=state.done, rate=rate, best=best)
            lines(f"designs {state.done}/{args.budget}" + "".join(f", {x}" for x in (rate, best) if x),
                  state.done / max(args.budget, 1))

        def connected(n):
            where = args.scheduler or "a local cluster"
            err.print(f"ctrkit design: {problem.name} on {where} ({n} worker{'s' if n != 1 else ''}), {problem.num_targets} targets ({len(problem.poses)} poses), "
                      f"{len(problem.variables)} variables, budget {args.budget}, seed {args.seed}")

        summary = run_study(problem, out, budget=args.budget, seed=args.seed, workers=args.workers,
                            scheduler=args.scheduler, on_progress=report, on_connected=connected)
    if args.json:
        print(json_text.dumps(summary))
    else:
        con = Console()
        table = Table(title=f"design study {problem.name}: {summary['designs_evaluated']} designs "
                            f"({summary['evaluated_this_run']} this run, {summary['seconds']:.1f} s, "
                            f"{summary['workers']} worker{'s' if summary['workers'] != 1 else ''})")
        for col in ("", "targets reached", "worst stability", "max strain %", "cost", "feasible"):
            table.add_column(col, justify="right")
        if summary["start"] is not None:
            table.add_row(f"start ({problem.base_name})", *_fmt(summary["start"]))
        if summary["best"] is not None:
            table.add_row("best", *_fmt(summary["best"]))
        con.print(table)
        if summary["best"] is None:
            con.print("[red]no design met every constraint[/red]")
        else:
            con.print(f"wrote {out}/best.yaml (a robot file), pareto.png, pareto.pdf, summary.json, designs.csv")
    return 0 if summary["best"] is not None else 1
