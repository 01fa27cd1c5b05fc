"""Fitting the real-time model (paper III.A): data sets, least squares, validation.

Protocol (the paper's): a uniform grid over the distal-end angles psi_2..psi_n
(N points per angle over a full turn) and the free translations (N nodes per
translation), solved by the tip initial-value solve in C++ on all cores; a
second set at the grid midpoints validates the fit, and so does a set of random
joint vectors against the exact forward kinematics.

Two bases for the translations:

* ``spline`` (default): a cubic spline through the translation nodes, in pieces
  between *knots*, the translations where a section boundary or distal end of a
  moving tube crosses one of a tube that does not move with it (the tip is only
  piecewise smooth there). Knots are grid nodes, and the nodes are uniform in
  each piece. Because the spline interpolates its nodes, the least-squares
  problem splits exactly into one problem per translation node (slice): each is
  solved by QR of the angle design matrix. Only one slice's data is needed at a
  time, so large grids stream.
* ``fourier``: the paper's truncated Fourier series in 2 pi (d - origin) /
  wavelength; the full problem is solved by QR, accumulated slice by slice
  (a tall-skinny QR), again one slice in memory.

On a robot with coupled carriages (niti6) the translation inputs are
u = (l1, l1 - l2, l2 - l3, ...) instead (``coordinates.py``): the coupled limits
are then a box, the tip's kinks coordinate planes that get knots, and an input
that moves the tip rigidly is added, not fitted (the model file's
``translation_map``).

The angle orders are chosen by a search (``search_orders``): all angle orders
rise together in steps of 2 from 4 until the midpoint validation errors are
within ``search_margin`` (0.8) of the targets, or the data stop supporting
higher orders (the grid, the budget, a rank-deficient slice, or a step that
no longer improves the errors: then a refusal, before the whole fit); then each
order is lowered while that still holds. Least squares never fail on rank
(``solve.py``: QR, else the SVD's minimum-norm solution).

A robot that can snap somewhere in its box gets the largest box of snap-free
nodes as its domain (``stable_domain``; docs/design.md, "Stable domain"). The margin leaves
headroom for points the midpoint set does not sample. The search fits a subset
of the slices (every k-th, and the grid's corners); when the fitted model then
misses the targets on the whole midpoint set, all orders rise by 2 again.
"""

from ..errors import FitError
from .cache import cached_model
from .fit import fit_model
from .grid import translation_knots, translation_nodes
from .options import FitOptions, FitResult, Targets

__all__ = ["FitError", "FitOptions", "FitResult", "Targets", "cached_model", "fit_model", "translation_knots",
           "translation_nodes"]
