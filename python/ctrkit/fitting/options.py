"""What a fit aims at and how it is made: accuracy targets, options, the result."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

from ..model import Model

__all__ = ["FitOptions", "FitResult", "Targets"]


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
    ``FitOptions(grid=40, translation_basis="spline", angle_orders=None, ...)``.

    grid: points per angle and nodes per translation (40); translation_basis:
    "spline" (default) or "fourier" (the paper's); angle_orders: the Fourier
    orders of alpha_2..alpha_n (None: searched); translation_orders and
    wavelengths: the fourier basis's orders (2) and wavelengths (twice the range,
    m); targets: :class:`Targets` (the paper's figures); enforce_targets: refuse a
    model that misses them (True); coefficient_budget: per output, for the search
    (60000); search_margin: the search aims at this fraction of the targets (0.8);
    random_samples: random joints of the validation (1000); seed: their seed
    (2010); threads: for the data (0: all cores); integration:
    ``ctrkit.IntegrationSettings`` of the tip solves (None: defaults).
    """

    grid: int = 40  #: points per angle and nodes per translation
    translation_basis: str = "spline"  #: "spline" or "fourier"
    angle_orders: Optional[Sequence[int]] = None  #: None: searched
    translation_orders: Optional[Sequence[int]] = None  #: fourier basis only (default 2)
    wavelengths: Optional[Sequence[float]] = None  #: fourier basis only, m (default 2 x range)
    targets: Targets = field(default_factory=Targets)
    enforce_targets: bool = True  #: refuse a model that misses them
    coefficient_budget: int = 60000  #: per output, for the order search
    search_margin: float = 0.8  #: the search aims at this fraction of the targets (headroom for unseen points)
    random_samples: int = 1000
    seed: int = 2010
    threads: int = 0  #: 0: all cores
    integration: Optional[object] = None  #: ctrkit.IntegrationSettings


@dataclass
class FitResult:
    """What :func:`~ctrkit.fitting.fit_model` returns: the model and its validation."""

    model: Model
    midpoint: dict
    random: dict
    seconds: float
    search: list  #: (angle orders, coefficients, midpoint errors) of every trial
