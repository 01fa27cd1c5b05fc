"""Fitted real-time models: a :class:`Model` loaded or just fitted, and its evaluation.

A model is the product Fourier (or Fourier x spline) approximation of a robot's
forward kinematics (docs/design.md). Its file format is io/model_file.py's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

import numpy as np

from . import _core
from .io import json_text
from .errors import InputError, ModelFileError
from .io.model_file import MODEL_FORMAT_VERSION, build_header, read_model_file, write_model_file
from .robot import Robot

__all__ = ["MODEL_FORMAT_VERSION", "Model", "ModelFileError", "ModelOutput", "load_model", "make_model"]


@dataclass(frozen=True)
class ModelOutput:
    """Approximated tips: positions (N, 3) m, unit tangents (N, 3), and optionally
    the Jacobian (N, 6, inputs) of (p, t) with respect to the inputs."""

    position: np.ndarray
    tangent: np.ndarray
    jacobian: Optional[np.ndarray] = None
    seconds: float = 0.0  #: time in the C++ loop
    #: (N,) whether each input lies in the model's fitted domain; outside it the
    #: values are extrapolations the model does not vouch for (use the exact model).
    in_domain: Optional[np.ndarray] = None


class Model:
    """A fitted model: the robot, the basis, the coefficients, the validation figures."""

    def __init__(self, robot: Robot, core, header: dict):
        self.robot = robot
        self.core = core
        self.header = header

    # --- description -----------------------------------------------------
    @property
    def angle_orders(self) -> list[int]:
        """Fourier orders of the angle basis, alpha_2..alpha_n."""
        return [a["order"] for a in self.header["angles"]]

    @property
    def translations(self) -> list[dict]:
        """The translation bases, one per free translation (as in the file header)."""
        return self.header["translations"]

    @property
    def num_coefficients(self) -> int:
        """Fitted coefficients per output (the paper counts these: 125 for its model).
        A spline basis stores more (second derivatives too); they follow from these."""
        return int(self.header.get("fitted_coefficients_per_output", self.core.coefficients_per_output))

    @property
    def domain(self) -> list[dict]:
        """The fitted box of each free translation offset: ``[{"joint", "lower", "upper"}]`` (m).
        The model claims nothing outside it (``in_domain``)."""
        names = [t["joint"] for t in self.translations]
        return [{"joint": nm, "lower": float(lo), "upper": float(hi)}
                for nm, lo, hi in zip(names, self.core.domain_lower, self.core.domain_upper)]

    @property
    def translation_map(self) -> Optional[dict]:
        """The change of translation coordinates ``{"matrix", "origin", "rigid", "inputs"}``:
        the model's translation inputs are u = matrix (d - origin); None: u = d."""
        return self.header.get("translation_map")

    def inputs(self, q) -> np.ndarray:
        """(N, translation inputs): the model's translation inputs u of joints q (the
        offsets d without a translation map); ``evaluate_reduced`` takes these."""
        arr = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        if arr.ndim != 2 or arr.shape[1] != self.robot.num_joints:
            raise InputError(f"expected (N, {self.robot.num_joints}) joint values, got shape {arr.shape}")
        return np.asarray(self.core.inputs(arr))

    def in_domain(self, q) -> np.ndarray:
        """(N,) bools: whether joints q (one row or (N, num_joints)) lie in the fitted domain
        (the box of the translation inputs and, with a translation map, the joint limits)."""
        arr = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        if arr.ndim != 2 or arr.shape[1] != self.robot.num_joints:
            raise InputError(f"expected (N, {self.robot.num_joints}) joint values, got shape {arr.shape}")
        return np.asarray(self.core.in_domain(arr), dtype=bool)

    @property
    def validation(self) -> dict:
        """The fit's validation figures (midpoint and random sets), from the header."""
        return self.header.get("validation", {})

    def __repr__(self) -> str:
        return (f"Model({self.robot.name!r}, angle orders {self.angle_orders}, "
                f"{self.num_coefficients} coefficients per output)")

    # --- the Kinematics protocol (kinematics.py) ---------------------------------
    #: What the IK runs on, for reports.
    label = "fitted model"

    def cycle_ik(self):
        """A new loop IK strategy on this model (``_core.ModelCycleIK``)."""
        return _core.ModelCycleIK(self.core)

    def follower_simulation(self, settings, q0):
        """The loop's IK stage on this model without a clock, from desired joints q0
        (``_core.FollowerSimulation``)."""
        return _core.FollowerSimulation(self.core, settings, np.ascontiguousarray(q0, dtype=float))

    def path_tips(self, q, twist=None):
        """The tips along joint rows q (N, num_joints) as the loop's IK follows them:
        (positions, tangents, None). A fitted model has one branch; `twist` is ignored."""
        out = self.evaluate(q)
        return out.position, out.tangent, None

    # --- evaluation ------------------------------------------------------
    def evaluate(self, q, *, jacobian: bool = False) -> ModelOutput:
        """Approximate tip (base frame, eq. 6) for joints q: one row or (N, num_joints)."""
        arr = np.ascontiguousarray(np.atleast_2d(np.asarray(q, dtype=float)))
        if arr.ndim != 2 or arr.shape[1] != self.robot.num_joints:
            raise InputError(f"expected (N, {self.robot.num_joints}) joint values, got shape {arr.shape}")
        out = self.core.evaluate(arr, np.zeros((arr.shape[0], 0)), True, jacobian)
        return ModelOutput(out["out"][:, :3], out["out"][:, 3:], out.get("jacobian"), out["seconds"],
                           np.asarray(self.core.in_domain(arr), dtype=bool))

    def evaluate_reduced(self, alpha, translations=None, *, jacobian: bool = False) -> ModelOutput:
        """Approximate g1 for input angles alpha_2..n (N, n-1) and the model's translation
        inputs (N, n_free): the offsets d, or u = A (d - d0) with a translation map (``inputs``)."""
        a = np.ascontiguousarray(np.atleast_2d(np.asarray(alpha, dtype=float)))
        nt = self.core.num_translations
        if translations is None:
            t = np.zeros((a.shape[0], nt))
        else:
            t = np.ascontiguousarray(np.asarray(translations, dtype=float).reshape(a.shape[0], nt))
        out = self.core.evaluate(a, t, False, jacobian)
        lo, hi = np.asarray(self.core.domain_lower), np.asarray(self.core.domain_upper)
        inside = np.all((t >= lo - 1e-9) & (t <= hi + 1e-9), axis=1)
        return ModelOutput(out["out"][:, :3], out["out"][:, 3:], out.get("jacobian"), out["seconds"], inside)

    def design_matrix(self, alpha, translations=None) -> np.ndarray:
        """The fit's design rows at reduced inputs, from the C++ basis: (N, blocks x angle
        functions) with ``rows @ coefficients.reshape(-1, 6)`` = the outputs before the
        tangent is normalised (docs/model-format.md)."""
        a = np.ascontiguousarray(np.atleast_2d(np.asarray(alpha, dtype=float)))
        nt = self.core.num_translations
        t = (np.zeros((a.shape[0], nt)) if translations is None
             else np.ascontiguousarray(np.asarray(translations, dtype=float).reshape(a.shape[0], nt)))
        return self.core.design_matrix(a, t)

    # --- files -------------------------------------------------------------
    def save(self, path: Union[str, Path]) -> Path:
        """Writes the model atomically; returns the path."""
        return write_model_file(path, self.header, self.core.get_coefficients())


def make_model(robot: Robot, angle_orders, translations, coefficients: np.ndarray, extra: dict,
               domain: Optional[list] = None, translation_map: Optional[dict] = None) -> Model:
    """A Model from fitted coefficients (blocks, angle_basis_size, 6). ``domain``: the
    fitted box, ``[{"joint", "lower", "upper"}]`` per translation input (None: the nodes' range).
    ``translation_map``: ``{"matrix", "origin", "rigid", "inputs"}`` (docs/model-format.md): the
    inputs are u = matrix (d - origin), named by ``inputs``; None: u = d."""
    coefficients = np.ascontiguousarray(coefficients, dtype=float)
    lower = [float(d["lower"]) for d in domain] if domain else []
    upper = [float(d["upper"]) for d in domain] if domain else []
    matrix, origin, rigid = [], [], []
    if translation_map is not None:
        matrix = [float(v) for row in translation_map["matrix"] for v in row]
        origin = [float(v) for v in translation_map["origin"]]
        rigid = [bool(v) for v in translation_map["rigid"]]
    bases = [json_text.dumps(t) for t in translations]  # the C++ reads them as a model file's entries
    core = _core.TipModel(robot.core, [int(q) for q in angle_orders], bases, coefficients, lower, upper,
                          matrix, origin, rigid)
    names = [t["joint"] for t in translations]
    domain = [{"joint": nm, "lower": float(lo), "upper": float(hi)}
              for nm, lo, hi in zip(names, core.domain_lower, core.domain_upper)]
    if any(not (np.isfinite(d["lower"]) and np.isfinite(d["upper"])) for d in domain):
        # A Fourier basis has no nodes: its domain is the range it was fitted on.
        raise InputError("a model with a Fourier translation basis needs its fitted domain")
    extra = dict(extra, domain=domain)
    if translation_map is not None:
        extra["translation_map"] = translation_map
    header = build_header(robot, angle_orders, translations, coefficients, extra)
    return Model(robot, core, header)


def load_model(path: Union[str, Path], robot: Optional[Robot] = None) -> Model:
    """Reads a model file. With ``robot``, also checks that the model was fitted for it."""
    path = Path(path)
    core, header, spec = read_model_file(path)
    embedded = Robot(spec)
    if robot is not None and robot.hash != spec.hash:
        raise ModelFileError(
            f"{path}: this model was fitted for robot '{embedded.name}' (hash {spec.hash[:12]}), "
            f"not for '{robot.name}' (hash {robot.hash[:12]})")
    return Model(robot or embedded, core, header)
