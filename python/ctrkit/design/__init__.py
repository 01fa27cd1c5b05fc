"""Tube design studies (docs/design-format.md): a study's problem (``problem``), one
design's evaluation (``evaluate``: batched C++ calls) and the search (``search``:
pymoo's NSGA-II, ask and tell). Running a study on Dask workers, with its results
table and resume, is ``ctrkit.apps.design_study`` (``ctrkit design``)."""

from .evaluate import evaluate_design, evaluate_robot, evaluate_start
from .problem import DesignProblem, TubeDesign, design_key, design_robot_data, setup_problem
from .search import Search, objectives

__all__ = ["DesignProblem", "Search", "TubeDesign", "design_key", "design_robot_data", "evaluate_design", "evaluate_robot",
           "evaluate_start", "objectives", "setup_problem"]
