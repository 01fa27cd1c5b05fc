"""Inverse kinematics on the real-time model (paper III.B), with exact refinement.

``IKSolver.solve`` is one control cycle: damped Gauss-Newton from a seed (the
previous cycle's joints), within the iteration and time budget of the
settings. Without a seed it solves from the robot's home configuration (with
restarts). ``exact=True`` finishes on the exact boundary-value model, so the
joints carry no approximation error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _core
from .errors import InputError
from .model import Model

__all__ = ["ExactIKSettings", "ExactIKSolver", "ExactKinematics", "IKBatch", "IKResult", "IKSettings", "IKSolver",
           "NullSpaceSettings", "exact_ik_settings", "ik_settings", "ik_solver_for"]

IKSettings = _core.IKSettings
IKSettings.__doc__ = """Settings of the IK (C++ ``ctrkit::IKSettings``, which shares ``LMSettings`` with
:class:`ExactIKSettings`: both IKs run one Levenberg-Marquardt core); make one, then set fields:
``s = IKSettings(); s.max_iterations = 100``, or ``ik_settings(max_iterations=100)``.

==========================  ========  ===========================================
field                       default   meaning
==========================  ========  ===========================================
gamma                       0.0       tangent-error scale, m/rad (0: the robot's ``ik_gamma``)
position_tolerance          1e-6      converged when the position error is below it, m
angle_tolerance             1e-5      and the tangent error below this, rad
max_iterations              50        damped Gauss-Newton iterations per solve
max_microseconds            0.0       time budget per solve, us (0: none), checked before every evaluation
initial_damping             1e-4      Levenberg-Marquardt damping to start with
max_rotation_step           0.5       largest rotation change per iteration, rad
max_translation_step        0.01      largest translation change per iteration, m
exact_position_tolerance    1e-7      exact refinement (``exact=True``): position, m
exact_angle_tolerance       1e-7      exact refinement: tangent, rad
==========================  ========  ===========================================
"""
STATUS = _core.IK_STATUS


def ik_settings(**fields) -> IKSettings:
    """An :class:`IKSettings` with the given fields set, e.g.
    ``ik_settings(max_iterations=100, position_tolerance=1e-7)``; unknown names are a TypeError."""
    s = IKSettings()
    for name, value in fields.items():
        if name.startswith("_") or not hasattr(s, name):
            raise TypeError(f"IKSettings has no field {name!r}")
        setattr(s, name, value)
    return s


@dataclass(frozen=True)
class IKResult:
    """One IK solve: the joints and how well they reach the target."""

    joints: np.ndarray  #: (num_joints,)
    position: np.ndarray  #: achieved tip position (m), on the model solved
    tangent: np.ndarray  #: achieved tangent
    status: str  #: converged, budget, unreachable or invalid
    iterations: int  #: accepted steps (a solve with restarts: over all its starts)
    position_error: float  #: m
    angle_error: float  #: rad
    microseconds: float
    evaluations: int = 0  #: model or exact-FK evaluations (the cost; with restarts: over all starts)
    #: with an anatomy (:class:`ExactIKSolver`): the clearance at the joints, m (the IK's own measure)
    clearance: Optional[float] = None
    #: what the null-space steps did (:class:`ExactIKSolver` with ``null_space_steps``), or None
    null_space: Optional[dict] = None

    def to_json(self) -> dict:
        """JSON-ready dict (what ``ctrkit ik --json`` prints)."""
        return {"joints": [float(v) for v in self.joints], "position": [float(v) for v in self.position],
                "tangent": [float(v) for v in self.tangent], "position_error": float(self.position_error),
                "angle_error": float(self.angle_error), "iterations": int(self.iterations),
                "evaluations": int(self.evaluations), "status": self.status}


@dataclass(frozen=True)
class IKBatch:
    """N IK solves (:meth:`IKSolver.solve_batch`), one row per target."""

    joints: np.ndarray  #: (N, num_joints)
    status: np.ndarray  #: (N,) strings
    iterations: np.ndarray
    position_error: np.ndarray
    angle_error: np.ndarray
    microseconds: np.ndarray  #: the approximate solve of each target
    exact_microseconds: np.ndarray  #: the exact refinement (0 without)


def _vec3(v, what) -> np.ndarray:
    try:
        a = np.ascontiguousarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be 3 numbers") from None
    if a.shape != (3,):
        raise InputError(f"{what} must be 3 numbers, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be finite, got {a.tolist()}")
    return a


class IKSolver:
    """Inverse kinematics on a fitted :class:`~ctrkit.model.Model`, with exact refinement.

    Args:
        model: the real-time model solved on (``load_model``, ``fit_model(...).model``).
        settings: an :class:`IKSettings` (default: its defaults, table above).
        integration: ``ctrkit.IntegrationSettings`` of the exact refinement
            (default: its defaults, as the forward kinematics).

    ``solve`` is one control cycle: warm-started from a seed (the previous
    joints); ``solve_batch`` tracks a sequence of targets.
    """

    def __init__(self, model: Model, settings: Optional[IKSettings] = None, integration=None):
        self.model = model
        self.robot = model.robot
        self.settings = settings or IKSettings()
        self.integration = integration or _core.IntegrationSettings()
        self._ik = _core.InverseKinematics(model.core, self.settings)
        self._exact = _core.ExactRefinement(self.robot.core, self.settings, self.integration)

    @property
    def gamma(self) -> float:
        """The tangent-error scale in use, m/rad (the settings' or the robot's)."""
        return self._ik.gamma

    def _seed(self, seed) -> np.ndarray:
        return _checked_seed(self.robot, seed)

    def solve(self, position, tangent, seed=None, *, exact: bool = False) -> IKResult:
        """Joints reaching the tip `position` (m) with `tangent` (any length > 0).

        Args:
            position: target tip position, 3 values, m, base frame.
            tangent: target tip tangent, 3 values (normalised here).
            seed: start joints (the previous cycle's); None: the robot's home,
                with restarts.
            exact: finish on the exact model (no approximation error).

        Returns an :class:`IKResult`; bad input is an InputError (a ValueError).
        """
        p, t = _checked_target(position, tangent)
        s = self._seed(seed)
        out = self._ik.solve(self.model.core, p, t, s, seed is None)
        if exact and out["status"] != "invalid":
            approx_iters, approx_evals = out["iterations"], out["evaluations"]
            out = self._exact.solve(self.robot.core, p, t, out["joints"])
            out["iterations"] += approx_iters
            out["evaluations"] += approx_evals
        return IKResult(out["joints"], out["position"], out["tangent"], out["status"], out["iterations"],
                        out["position_error"], out["angle_error"], out["microseconds"], out["evaluations"])

    def solve_batch(self, targets, seed=None, *, exact: bool = False) -> IKBatch:
        """Targets (N x 6: position, tangent) in order, each warm-started from the last."""
        tg = _checked_targets(targets)
        out = _core.ik_batch(self.model.core, self.settings, tg, self._seed(seed), seed is None, exact,
                             self.integration)
        status = np.array([STATUS[i] for i in out["status"]])
        return IKBatch(out["joints"], status, out["iterations"], out["position_error"], out["angle_error"],
                       out["microseconds"], out["exact_microseconds"])



def _checked_target(position, tangent):
    """One target as two 3-vectors; InputError for a zero tangent."""
    p, t = _vec3(position, "position"), _vec3(tangent, "tangent")
    if np.linalg.norm(t) < 1e-9:
        raise InputError("tangent must not be zero")
    return p, t


def _checked_targets(targets) -> np.ndarray:
    """Targets as a finite N x 6 array (position, tangent); InputError naming the problem."""
    try:
        tg = np.ascontiguousarray(targets, dtype=float)
    except (TypeError, ValueError):
        raise InputError("targets must be numbers") from None
    if tg.ndim != 2 or tg.shape[1] != 6:
        raise InputError(f"targets must have shape (N, 6), got {tg.shape}")
    if not np.all(np.isfinite(tg)):
        bad = int(np.argwhere(~np.all(np.isfinite(tg), axis=1))[0, 0])
        raise InputError(f"target row {bad} is not finite")
    return tg


def _checked_seed(robot, seed) -> np.ndarray:
    """The start joints: the robot's home for None, else checked against its joints and limits."""
    if seed is None:
        return robot.home()
    try:
        s = np.ascontiguousarray(seed, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError("seed must be numbers") from None
    if s.shape != (robot.num_joints,):
        raise InputError(f"seed must have {robot.num_joints} joint values "
                         f"({', '.join(robot.joint_names)}), got {s.size}")
    err = robot.core.check_joints(s, False)
    if err:
        raise InputError(f"seed: {err}")
    return s


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between two vectors, rad (atan2: accurate near 0 and pi)."""
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))


# --- the exact model's IK (no fitted model) ------------------------------------

ExactIKSettings = _core.ExactIKSettings
ExactIKSettings.__doc__ = """Settings of the exact-model IK (C++ ``ctrkit::ExactIKSettings``):
``s = ExactIKSettings(); s.max_evaluations = 200``, or ``exact_ik_settings(max_evaluations=200)``.

==========================  ========  ===========================================
field                       default   meaning
==========================  ========  ===========================================
gamma                       0.0       tangent-error scale, m/rad (0: the robot's ``ik_gamma``)
position_tolerance          1e-7      converged when the position error is below it, m
angle_tolerance             1e-7      and the tangent error below this, rad
max_evaluations             60        evaluations per solve: an exact FK solve (a trial point) or an
                                      analytic Jacobian pass; the budgets are checked before each
secant_updates              True      warm solves update the Jacobian by Broyden's formula and redo the
                                      analytic pass only when it mispredicts a step (cold: analytic)
max_microseconds            0.0       time budget per solve, us (0: none), checked before every evaluation
initial_damping             1e-4      Levenberg-Marquardt damping to start with
max_rotation_step           0.5       largest rotation change per iteration, rad
max_translation_step        0.01      largest translation change per iteration, m
min_stability               nan       reject iterates whose stability measure is below it (nan: off)
fk                                    the exact model's settings (``LoadedFKSettings``)
clearance                   0.0       with an anatomy: the clearance every accepted iterate keeps, m
clearance_activation        0.002     clearance minima below clearance + this are rows of the step, m
null_space                            secondary goals of a redundant robot (``NullSpaceSettings``:
                                      max_steps 0, max_evaluations 400, clearance_weight 1,
                                      comfort_clearance 0.002 m, stability_weight 0.01,
                                      comfort_stability 0.5, limits_weight 1e-4; docs/clearance.md)
==========================  ========  ===========================================
"""


NullSpaceSettings = _core.NullSpaceSettings
NullSpaceSettings.__doc__ = """Secondary goals of a redundant robot once the task is reached (C++
``ctrkit::NullSpaceSettings``; docs/clearance.md, "Redundancy"): ``max_steps`` (0: off),
``max_evaluations``, and the weights and comfort levels of the objective
``w_c sum u_k^2 / 2 + w_s v^2 / 2 + w_l sum z_j^2 / 2`` (clearance, stability, joint limits)."""


def exact_ik_settings(**fields) -> ExactIKSettings:
    """An :class:`ExactIKSettings` with the given fields set; unknown names are a TypeError."""
    s = ExactIKSettings()
    for name, value in fields.items():
        if name.startswith("_") or not hasattr(s, name):
            raise TypeError(f"ExactIKSettings has no field {name!r}")
        setattr(s, name, value)
    return s


class ExactIKSolver:
    """Inverse kinematics on the exact model (C++ ``ctrkit::ExactIK``): no fitted model.

    Levenberg-Marquardt on the exact forward kinematics with its exact Jacobian
    (variational equations), the joint limits and coupled limits as constraints,
    an optional stability margin (docs/design.md, "Exact-model IK").

    Args:
        robot: the :class:`~ctrkit.robot.Robot`.
        settings: an :class:`ExactIKSettings` (default: its defaults, table above).
        anatomy: a ``_core.Anatomy`` (``io.anatomy.load_anatomy``) the backbone keeps
            ``settings.clearance`` from (docs/clearance.md, "IK with anatomy"); exact
            mesh distances, or with ``grid`` the anatomy's built distance grid.
    """

    def __init__(self, robot, settings: Optional[ExactIKSettings] = None, *, anatomy=None, grid: bool = False):
        self.robot = robot
        self.settings = settings or ExactIKSettings()
        try:
            self._ik = _core.ExactIK(robot.core, self.settings)
            if anatomy is not None:
                self._ik.set_anatomy(anatomy, not grid)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        self.anatomy = anatomy

    @property
    def gamma(self) -> float:
        """The tangent-error scale in use, m/rad (the settings' or the robot's)."""
        return self._ik.gamma

    def _seed(self, seed) -> np.ndarray:
        return _checked_seed(self.robot, seed)

    def solve(self, position, tangent, seed=None, *, exact: bool = True) -> IKResult:
        """Joints reaching the tip `position` (m) with `tangent`, on the exact model.

        Args:
            position: target tip position, 3 values, m, base frame.
            tangent: target tip tangent, 3 values (normalised here); None: the
                position alone (the tangent is free, and so are three more joints
                for the null space).
            seed: start joints (the previous cycle's); None: the robot's home, with restarts.
            exact: accepted for the same call as :meth:`IKSolver.solve` (always exact here).

        With ``settings.null_space.max_steps`` > 0 the answer's ``null_space`` says
        what the secondary goals gained; with an anatomy ``clearance`` is the
        clearance at the answer (m).
        """
        position_only = tangent is None
        p, t = _checked_target(position, (0.0, 0.0, 1.0) if position_only else tangent)
        self._ik.position_only = position_only
        out = self._ik.solve(p, t, self._seed(seed), seed is None)
        angle = math.nan if position_only else out["angle_error"]
        clearance = float(out["clearance"]["clearance"]) if "clearance" in out else None
        null = dict(out["null_space"]) if self.settings.null_space.max_steps > 0 else None
        return IKResult(out["joints"], out["position"], out["tangent"], out["status"], out["iterations"],
                        out["position_error"], angle, out["microseconds"], out["evaluations"], clearance, null)

    def solve_batch(self, targets, seed=None, *, exact: bool = True, cold_each: bool = False) -> IKBatch:
        """Targets (N x 6: position, tangent) in order, each warm-started from the last
        (``cold_each``: every one cold from `seed` or the home). ``iterations`` holds
        the FK evaluations of each solve."""
        tg = _checked_targets(targets)
        out = _core.exact_ik_batch(self.robot.core, self.settings, tg, self._seed(seed), seed is None, cold_each)
        status = np.array([STATUS[i] for i in out["status"]])
        return IKBatch(out["joints"], status, out["evaluations"], out["position_error"], out["angle_error"],
                       out["microseconds"], np.zeros(len(tg)))


class ExactKinematics:
    """The exact model in the place of a fitted :class:`~ctrkit.model.Model`, for the
    loop and the apps (``--ik exact``; the Kinematics protocol, kinematics.py): the
    loop's IK is the exact IK (``ExactCycleIK``), ``evaluate`` the exact FK."""

    #: What the IK runs on, for reports.
    label = "exact model"

    def __init__(self, robot):
        self.robot = robot
        self.core = robot.core

    def cycle_ik(self):
        """A new loop IK strategy on the exact model (``_core.ExactCycleIK``, with the
        loop's stability margin)."""
        return _core.ExactCycleIK(self.robot.core)

    def follower_simulation(self, settings, q0):
        """The loop's IK stage on the exact model without a clock, from desired joints q0
        (``_core.FollowerSimulation``; its first cycle cold, as the loop's)."""
        return _core.FollowerSimulation(self.robot.core, settings, np.ascontiguousarray(q0, dtype=float))

    def path_tips(self, q, twist=None):
        """The tips along joint rows q (N, num_joints) on one branch, as the loop's IK
        follows them: row 0 from the branch of `twist` (None: a cold solve), each next
        row by Newton from the previous (``_core.solve_along_path``). Returns
        (positions, tangents, the branch's twists at the last row), or None when the
        branch ends on the way (no solution on it, or one below the loop's stability
        margin: a fold the robot would snap at)."""
        from .records import path_tip_dtype, records

        rows = records(_core.solve_along_path(self.robot.core, np.ascontiguousarray(q, dtype=float), twist),
                       path_tip_dtype(self.robot))
        if not np.all(rows["converged"]) or not np.all(rows["stability"] >= _core.EXACT_LOOP_STABILITY_MARGIN):
            return None
        return rows["position"].copy(), rows["tangent"].copy(), rows["twist"][-1].copy()

    def __repr__(self) -> str:
        return f"ExactKinematics({self.robot.name!r})"

    def in_domain(self, q) -> np.ndarray:
        """True for every joint vector (one row or (N, num_joints)): the exact model has
        no fitted domain (the joint limits are checked where joints enter)."""
        return np.ones(np.atleast_2d(np.asarray(q, dtype=float)).shape[0], dtype=bool)

    def evaluate(self, q, *, jacobian: bool = False):
        """Exact tips for joints q (one row or (N, num_joints)), as a ModelOutput."""
        from .model import ModelOutput

        if jacobian:
            raise InputError("ExactKinematics.evaluate gives no Jacobian (use Robot.fk(joint_jacobian=True))")
        arr = np.atleast_2d(np.asarray(q, dtype=float))
        batch = self.robot.fk_batch(arr, check_limits=False, warm_start=True)
        return ModelOutput(np.asarray(batch.position), np.asarray(batch.tangent))


def ik_solver_for(source):
    """The IK for a fitted :class:`~ctrkit.model.Model` (:class:`IKSolver`) or for
    :class:`ExactKinematics` (:class:`ExactIKSolver`)."""
    if isinstance(source, ExactKinematics):
        return ExactIKSolver(source.robot, exact_ik_settings(max_evaluations=400))
    return IKSolver(source)
