"""What a fit aims at and how it is made: accuracy targets, options, the result."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

from ..model import Model

__all__ = ["FitOptions", "FitResult", "MAX_TIP_SOLVES", "STABLE_DET", "Targets", "default_options"]


@dataclass
class Targets:
    """Accuracy targets: the paper's figures by default (mm and degrees)."""

    position_mean_mm: float = 0.025
    position_max_mm: float = 0.1
    angle_mean_deg: float = 0.02
    angle_max_deg: float = 0.06

    def met(self, e: dict, margin: float = 1.0) -> bool:
        """All four figures within the targets (scaled by ``margin``)."""
        return (e["position_mean_mm"] <= margin * self.position_mean_mm
                and e["position_max_mm"] <= margin * self.position_max_mm
                and e["angle_mean_deg"] <= margin * self.angle_mean_deg
                and e["angle_max_deg"] <= margin * self.angle_max_deg)


@dataclass
class FitOptions:
    """How to fit (all keyword arguments, defaults as shown):
    ``FitOptions(grid=40, translation_basis="auto", angle_orders=None, ...)``.

    grid: points per angle, and nodes per translation unless translation_step
    is given (40); translation_basis: "auto" (default: "spline" for one free
    translation, "linear" for several), "spline", "linear" (piecewise-linear
    in each translation: 2^k blocks active for k translations, so it scales) or
    "fourier" (the paper's); translation_step: node spacing of the spline and
    linear bases (m; None: ``grid`` nodes); translation_box: the range [lo, hi]
    (m) of each free translation to fit (None: the joint limits; e.g. the stable
    sub-box): the model's domain; translation_coordinates: "auto" (default: on
    a robot with coupled carriages and no translation_box, the inputs
    u = (l1, l1 - l2, l2 - l3, ...), whose box is the coupled limits and where
    the tip's kinks are coordinate planes, fitting/coordinates.py) or "joints"
    (the free translations' offsets); input_bases: in those aligned coordinates,
    per input None or (basis, node spacing m) overriding translation_basis and
    translation_step for it (None: no override; by default, with translation_basis
    "auto", an input whose linear interpolation with nodes 0.4 x the spline's
    spacing apart stays within a quarter of the targets' maxima on the exact FK
    takes that linear basis: half the blocks an evaluation); angle_orders: the Fourier orders of
    alpha_2..alpha_n (None: searched); translation_orders and wavelengths: the
    fourier basis's orders (2) and wavelengths (twice the range, m); targets:
    :class:`Targets` (the paper's figures); enforce_targets: refuse a model that
    misses them (True); coefficient_budget: fitted coefficients per output, for
    the search (4 000 000); memory_limit_bytes: the model's coefficients may take a
    third of it (2 GB); search_margin: the search aims at this fraction of the targets (0.8);
    random_samples: random joints of the validation (1000); seed: their seed
    (2010); threads: for the data (0: all cores); integration:
    ``ctrkit.IntegrationSettings`` of the tip solves (None: defaults);
    stable_domain: when the grid folds somewhere (the robot can snap there) and no
    translation_box is given, fit the largest box of the translation inputs whose
    nodes are all snap-free by a margin (det(d alpha/d psi) >= STABLE_DET), the
    model's domain, instead of refusing (True); input_box: per translation input
    (the aligned coordinates when chosen) a [lo, hi] range (m) narrowing the fitted
    box (None: the whole box; the stable domain sets it).
    """

    grid: int = 40  #: points per angle and nodes per translation
    translation_basis: str = "auto"  #: "auto", "spline", "linear" or "fourier"
    translation_step: Optional[float] = None  #: node spacing (m) of the spline/linear bases; None: grid nodes
    translation_box: Optional[Sequence[Sequence[float]]] = None  #: per free translation [lo, hi] m; None: limits
    #: "auto": on a robot whose coupled limits bound neighbouring carriages' differences, fit in
    #: u = (l1, l1 - l2, ...) over the coupled limits (fitting/coordinates.py); "joints": the offsets
    translation_coordinates: str = "auto"
    #: In the aligned coordinates: per translation input, (basis, node spacing m) to use instead of
    #: translation_basis / translation_step, e.g. [None, ("linear", 0.002), None] (None: those; a rigid
    #: input takes none). A linear input reads 2 blocks an evaluation, a spline 4.
    input_bases: Optional[Sequence] = None
    angle_orders: Optional[Sequence[int]] = None  #: None: searched
    translation_orders: Optional[Sequence[int]] = None  #: fourier basis only (default 2)
    wavelengths: Optional[Sequence[float]] = None  #: fourier basis only, m (default 2 x range)
    targets: Targets = field(default_factory=Targets)
    enforce_targets: bool = True  #: refuse a model that misses them
    coefficient_budget: int = 4_000_000  #: fitted coefficients per output, for the order search
    memory_limit_bytes: float = 2e9  #: the coefficients may take a third of it
    search_margin: float = 0.8  #: the search aims at this fraction of the targets (headroom for unseen points)
    random_samples: int = 1000
    seed: int = 2010
    threads: int = 0  #: 0: all cores
    integration: Optional[object] = None  #: ctrkit.IntegrationSettings
    stable_domain: bool = True  #: fit the snap-free box where the whole one folds
    input_box: Optional[Sequence[Sequence[float]]] = None  #: per translation input [lo, hi] m

#: Smallest det(d alpha/d psi) at a node of a stable domain (1 where the tubes do not
#: interact): the margin to the fold, between nodes and grid angles, where the tip's
#: dependence on the angles also grows too steep for a Fourier series of useful order.
STABLE_DET = 0.5


def default_options(robot) -> "FitOptions":
    """The default fit of a robot: the paper's grid (40 points a dimension) for up to two
    input angles and one free translation; with more, a grid that keeps the data and
    the least squares tractable (12 points per angle for three angles or more, translation
    nodes every 5 mm for two free translations or more: linear, or cubic splines in the
    coordinates of coupled carriages, fitting/coordinates.py)."""
    na = robot.num_tubes - 1
    nt = robot.core.num_free_translations
    opts = FitOptions()
    if na >= 3:
        opts.grid = 12
    if nt >= 2:
        opts.translation_step = 0.005
    return opts


#: Most tip solves a fit may make (data, search and validation sets together).
MAX_TIP_SOLVES = 60_000_000


@dataclass
class FitResult:
    """What :func:`~ctrkit.fitting.fit_model` returns: the model and its validation."""

    model: Model
    midpoint: dict
    random: dict
    seconds: float
    search: list  #: (angle orders, coefficients, midpoint errors) of every trial
    peak_memory_mb: float = 0.0  #: the process's peak resident memory when the fit ended (MB)
    #: of random feasible joint vectors with a unique stable equilibrium, the fraction in the domain
    domain_fraction: float = 1.0
