"""The search of a design study: NSGA-II (pymoo) asked for a generation of designs
and told their results (docs/design-format.md, "Search").

Why pymoo's NSGA-II: the study has three objectives (targets reached, worst
stability margin, cost) and inequality constraints, and a study's answer is the
trade-off between them, a Pareto set; NSGA-II is the standard multi-objective
method for that and handles constraints by constraint domination. pymoo is
maintained, has an ask-and-tell interface (the evaluations run elsewhere, on
Dask workers), and its random state belongs to the algorithm
(``numpy.random.Generator`` seeded in ``setup``): the same seed and the same
results told give the same designs asked, which is what resuming relies on. (CMA-ES,
the ``cma`` package, optimises one objective of continuous variables: it would
need the objectives weighted into one and the catalogue choice relaxed.)

Objectives, all minimised: ``-reached_fraction``, ``-min_stability``, ``cost``.
Constraints (``<= 0`` holds): strain, nesting, length, stability margin, and a
robot whose limits are consistent (``violation_*`` of the evaluation).
"""

from __future__ import annotations

import math

import numpy as np

from .problem import DesignProblem

__all__ = ["CONSTRAINTS", "Search", "objectives"]

#: The constraint columns of an evaluation, in the order told to the optimiser.
CONSTRAINTS = ("violation_strain", "violation_nesting", "violation_length", "violation_stability",
               "violation_robot")


def objectives(row: dict) -> tuple[np.ndarray, np.ndarray]:
    """(F, G) of an evaluated design: objectives to minimise and constraint values (<= 0 met);
    a design that was not surveyed has the worst stability objective (1 below none)."""
    stability = row["min_stability"]
    f = np.array([-row["reached_fraction"], -stability if math.isfinite(stability) else 1.0, row["cost"]])
    g = np.array([row[c] if math.isfinite(row[c]) else (-1.0 if row[c] < 0 else 1.0) for c in CONSTRAINTS])
    return f, g


class Search:
    """NSGA-II over a problem's variables: ``ask()`` a generation, ``tell()`` its rows."""

    def __init__(self, problem: DesignProblem, seed: int):
        from pymoo.algorithms.moo.nsga2 import NSGA2
        from pymoo.core.problem import Problem

        lo, hi = problem.bounds()
        self._problem = Problem(n_var=len(lo), n_obj=3, n_ieq_constr=len(CONSTRAINTS), xl=lo, xu=hi)
        self._algorithm = NSGA2(pop_size=problem.study.population, eliminate_duplicates=True)
        self._algorithm.setup(self._problem, seed=int(seed), termination=("n_gen", 2 ** 31 - 1))
        self._pending = None
        self.generation = 0

    def ask(self) -> np.ndarray:
        """The next generation's designs, (population, num_variables)."""
        self._pending = self._algorithm.ask()
        return np.array(self._pending.get("X"), dtype=float)

    def tell(self, rows: list) -> None:
        """The results of the asked generation, a row per design in the order asked."""
        from pymoo.core.evaluator import Evaluator
        from pymoo.problems.static import StaticProblem

        pairs = [objectives(r) for r in rows]
        f = np.array([p[0] for p in pairs])
        g = np.array([p[1] for p in pairs])
        Evaluator().eval(StaticProblem(self._problem, F=f, G=g), self._pending)
        self._algorithm.tell(infills=self._pending)
        self._pending = None
        self.generation += 1
