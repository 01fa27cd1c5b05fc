"""The Python face of a robot: load it, then ask for kinematics.

All arrays are numpy float64 in SI units. Batch calls run in C++ over the whole
array with the GIL released.
"""

from __future__ import annotations

import itertools
import math
import shlex
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np

from . import _core
from .errors import InputError, RobotFileError, RobotFileWarning
from .io.robot_file import RobotSpec, read_robot_file

__all__ = [
    "FKBatch",
    "FKResult",
    "FKSettings",
    "IntegrationSettings",
    "JacobianMethod",
    "LoadedFKBatch",
    "LoadedFKResult",
    "LoadedFKSettings",
    "Robot",
    "Shape",
    "TipBatch",
    "builtin_robots",
    "load_robot",
]

FKSettings = _core.FKSettings
LoadedFKSettings = _core.LoadedFKSettings
IntegrationSettings = _core.IntegrationSettings
JacobianMethod = _core.JacobianMethod

ArrayLike = Union[Sequence[float], np.ndarray]

#: Largest number of backbone points one Robot.shape call returns (each is a
#: frame and per-tube angles: ~100 bytes), so that a typo cannot exhaust memory.
MAX_SHAPE_POINTS = 100_000
#: Largest number of joint vectors one Robot.random_joints call returns.
MAX_RANDOM_JOINTS = 10_000_000


def _count(value, name: str, lowest: int, highest: int) -> int:
    """An integer size argument in [lowest, highest], or an InputError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer, got {value!r}")
    if not lowest <= value <= highest:
        raise InputError(f"{name} must be in [{lowest}, {highest}], got {value}")
    return int(value)


@dataclass(frozen=True)
class FKResult:
    """Forward kinematics of one configuration, in the base frame."""

    position: np.ndarray  #: tip position (3,), m
    rotation: np.ndarray  #: tip tube's material frame (3, 3); column 2 is the tangent
    converged: bool  #: Newton met the tolerance
    iterations: int  #: Newton steps
    residual: float  #: largest input-angle mismatch, rad
    twist: np.ndarray  #: per-tube twist theta(d_i) - theta(distal end), rad (warm start)
    #: elastic stability measure (docs/stability.md): min over s of the Jacobi
    #: determinant, 1 for uncoupled tubes, > 0 stable, <= 0 on an unstable branch
    #: (None for a loaded solve that did not ask for it)
    stability: Optional[float] = field(default=None, kw_only=True)
    #: "stable", "bistable" (a cold start found several stable solutions),
    #: "unstable" (converged on an unstable branch: it snaps) or "not_converged"
    status: Optional[str] = field(default=None, kw_only=True)
    #: distinct stable solutions a cold start found (None: no search, a warm start)
    stable_branches: Optional[int] = field(default=None, kw_only=True)

    @property
    def tangent(self) -> np.ndarray:
        """The unit tip tangent (the rotation's third column)."""
        return self.rotation[:, 2].copy()

    @property
    def stable(self) -> Optional[bool]:
        """Converged with a stability measure > 0 (None when it was not computed)."""
        if self.stability is None:
            return None
        return bool(self.converged and self.stability > 0.0)

    def to_json(self) -> dict:
        """JSON-ready dict: position, tangent, rotation, converged, iterations, and
        stable, stability, status (stable_branches after a cold search) when known."""
        out = {
            "position": [float(v) for v in self.position],
            "tangent": [float(v) for v in self.tangent],
            "rotation": [[float(v) for v in row] for row in self.rotation],
            "converged": bool(self.converged),
            "iterations": int(self.iterations),
        }
        if self.stability is not None:
            out["stable"] = self.stable
            out["stability"] = float(self.stability) if math.isfinite(self.stability) else None
        if self.status is not None:
            out["status"] = self.status
        if self.stable_branches is not None:
            out["stable_branches"] = int(self.stable_branches)
        return out


@dataclass(frozen=True)
class LoadedFKResult(FKResult):
    """Forward kinematics under a tip wrench (docs/loads.md), in the base frame."""

    force: np.ndarray  #: tip force (3,), N
    moment: np.ndarray  #: tip moment about the tip (3,), N m
    load_levels: int  #: continuation levels solved (1: the load directly)
    base_moment: np.ndarray  #: internal moment at s = 0 (3,), N m: what the base holds
    tip_bishop: np.ndarray  #: the tip's Bishop frame (3, 3): with twist, the warm-start state
    theta1: float  #: tube 1's joint rotation of this solution (warm starts turn with it)
    #: d(tip)/d(F, M) (6, 6): rows displacement x, y, z (m) and rotation vector (rad),
    #: columns F x, y, z (N) and M x, y, z (N m); None unless asked for
    compliance: Optional[np.ndarray] = None
    #: d(tip)/d(q) (6, num_joints), same rows; None unless asked for
    joint_jacobian: Optional[np.ndarray] = None
    #: the largest bending strain (OD / 2 times the norm of curvature minus precurvature, at a tube's outer
    #: surface), the tube's name and the arc length (m) where it is; a solve that ended short
    #: of the whole load gives that of the part solved last (load_fraction; the whole load
    #: strains more). None when no tube gives its outer diameter or no part was solved.
    max_strain: Optional[float] = None
    strain_tube: Optional[str] = None
    strain_s: Optional[float] = None
    #: the load strains a tube beyond LoadedFKSettings.max_strain (NiTi's 8 % by default):
    #: not a physical solution (status "overstrained")
    overstrained: bool = False
    #: the part of the load solved: 1 when converged, else the continuation's last level
    load_fraction: float = 1.0
    #: the shooting's Newton Jacobian the solve ended with (tubes + 3 square: distal angles
    #: and tip rotation), which a warm start from this result steps with; None when not kept
    newton_jacobian: Optional[np.ndarray] = None
    # stability (min over s of the Jacobi determinant, > 0 stable) is inherited;
    # here None unless asked for.

    def to_json(self) -> dict:
        """JSON-ready dict: the unloaded keys plus force, moment, load_levels, base_moment, max_strain
        (null when unknown; else with strain_tube and strain_s), overstrained, load_fraction (and
        stability)."""
        out = super().to_json()
        out["force"] = [float(v) for v in self.force]
        out["moment"] = [float(v) for v in self.moment]
        out["load_levels"] = int(self.load_levels)
        out["base_moment"] = [float(v) for v in self.base_moment]
        out["max_strain"] = self.max_strain
        if self.max_strain is not None:
            out["strain_tube"] = self.strain_tube
            out["strain_s"] = self.strain_s
        out["overstrained"] = bool(self.overstrained)
        out["load_fraction"] = float(self.load_fraction)
        if self.compliance is not None:
            out["compliance"] = [[float(v) for v in row] for row in self.compliance]
        if self.joint_jacobian is not None:
            out["joint_jacobian"] = [[float(v) for v in row] for row in self.joint_jacobian]
        return out


@dataclass(frozen=True)
class LoadedFKBatch:
    """Forward kinematics of N configurations under tip wrenches."""

    position: np.ndarray  #: (N, 3), m
    rotation: np.ndarray  #: (N, 3, 3)
    converged: np.ndarray  #: (N,) bool
    iterations: np.ndarray  #: (N,) int
    load_levels: np.ndarray  #: (N,) int
    residual: np.ndarray  #: (N,), rad
    twist: np.ndarray  #: (N, n_tubes), rad
    base_moment: np.ndarray  #: (N, 3), N m
    max_strain: np.ndarray  #: (N,) largest bending strain (NaN: no tube gives its diameter)
    overstrained: np.ndarray  #: (N,) bool: a tube strained beyond the limit (not physical)
    compliance: Optional[np.ndarray] = None  #: (N, 6, 6) when asked for
    joint_jacobian: Optional[np.ndarray] = None  #: (N, 6, num_joints) when asked for
    stability: Optional[np.ndarray] = None  #: (N,) when asked for
    seconds: float = 0.0  #: time spent in the C++ loop

    @property
    def tangent(self) -> np.ndarray:
        """(N, 3) unit tip tangents (the rotations' third columns)."""
        return self.rotation[:, :, 2].copy()


@dataclass(frozen=True)
class FKBatch:
    """Forward kinematics of N configurations."""

    position: np.ndarray  #: (N, 3), m
    rotation: np.ndarray  #: (N, 3, 3)
    converged: np.ndarray  #: (N,) bool
    iterations: np.ndarray  #: (N,) int
    residual: np.ndarray  #: (N,), rad
    twist: np.ndarray  #: (N, n_tubes), rad
    stability: np.ndarray  #: (N,) stability measure (docs/stability.md), > 0 stable
    stable: np.ndarray  #: (N,) bool: converged and stability > 0
    status: np.ndarray  #: (N,) str: stable, bistable, unstable, not_converged
    stable_branches: np.ndarray  #: (N,) int: stable solutions a cold start found (-1: warm)
    seconds: float = 0.0  #: time spent in the C++ loop

    @property
    def tangent(self) -> np.ndarray:
        """(N, 3) unit tip tangents (the rotations' third columns)."""
        return self.rotation[:, :, 2].copy()


@dataclass(frozen=True)
class TipBatch:
    """Tip initial-value solves: the reduced model g1 (theta_1 = l_1 = 0)."""

    alpha: np.ndarray  #: input angles alpha_2..n(0), (N, n-1), rad
    position: np.ndarray  #: tip position in the reduced frame, (N, 3), m
    rotation: np.ndarray  #: tip frame (N, 3, 3)
    seconds: float = 0.0  #: time spent in the C++ loop

    @property
    def tangent(self) -> np.ndarray:
        """(N, 3) unit tip tangents (the rotations' third columns)."""
        return self.rotation[:, :, 2].copy()


@dataclass(frozen=True)
class Shape:
    """The backbone at arc lengths s, in the base frame."""

    s: np.ndarray  #: (M,), m
    position: np.ndarray  #: (M, 3), m
    rotation: np.ndarray  #: (M, 3, 3) Bishop frames; column 2 is the tangent
    theta: np.ndarray  #: (M, n_tubes) tube angles about the tangent, rad
    present: np.ndarray  #: (M, n_tubes) bool: tube i exists at s
    offsets: np.ndarray  #: (n_tubes,) proximal-end offsets d_i, m
    fk: FKResult


def _builtin_dir():
    return resources.files("ctrkit") / "robots"


def builtin_robots() -> list[str]:
    """Names of the robots shipped with ctrkit."""
    return sorted(p.name[: -len(".yaml")] for p in _builtin_dir().iterdir() if p.name.endswith(".yaml"))


def load_robot(name_or_path: Union[str, Path]) -> "Robot":
    """Loads a built-in robot by name, or a robot YAML file by path."""
    text = str(name_or_path)
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or path.exists() or "/" in text:
        robot = Robot(read_robot_file(path))
        for why in robot.implausible_values():
            warnings.warn(f"{path}: {why}", RobotFileWarning, stacklevel=2)
        return robot
    names = builtin_robots()
    if text in names:
        with resources.as_file(_builtin_dir() / f"{text}.yaml") as p:
            spec = read_robot_file(p)
        return Robot(spec, builtin=text)
    raise RobotFileError(
        f"unknown robot {text!r}: not a file, and not a built-in ({', '.join(names)})"
    )


#: Beyond these a value is legal but unlike any concentric tube robot: usually a unit slip.
PLAUSIBLE_MAX_DIAMETER = 0.020  # m
PLAUSIBLE_MIN_YOUNGS_MODULUS = 1e9  # Pa (NiTi 60-80 GPa, polymers a few GPa)
PLAUSIBLE_MAX_ROTATION_RANGE = 100.0  # rad
PLAUSIBLE_MAX_TRANSLATION = 1.0  # m



def _threads(threads) -> int:
    """A batch call's thread count for the core: 0 (one per core) for None."""
    if threads is None:
        return 0
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= threads <= 1024:
        raise InputError(f"threads must be an integer in [1, 1024] or None (one per core), got {threads!r}")
    return int(threads)

class Robot:
    """A validated robot with its solvers."""

    def __init__(self, spec: RobotSpec, builtin: Optional[str] = None):
        self.spec = spec
        self.core = _core.Robot(spec.description)
        self.builtin = builtin

    # --- description -----------------------------------------------------
    @property
    def name(self) -> str:
        """The robot's name."""
        return self.core.name

    @property
    def argument(self) -> str:
        """How a command line names this robot, shell-quoted, for the commands a message
        suggests: the built-in name, else the path of the file it was read from as given
        (``examples/my_robot/lab3.yaml``, not the name ``lab3``, which ``load_robot``
        would not find); the name when it came from neither (a model's embedded robot)."""
        return shlex.quote(self.builtin or self.spec.source or self.name)

    @property
    def description(self) -> str:
        """The robot file's description text."""
        return self.spec.canonical.get("description", "")

    @property
    def num_tubes(self) -> int:
        """The number of tubes (tube 1 is the outermost)."""
        return self.core.num_tubes

    @property
    def num_joints(self) -> int:
        """The number of joints (rotations of tubes 1..n, then translations)."""
        return self.core.num_joints

    @property
    def joint_names(self) -> list[str]:
        """Joint names in joint order."""
        return [self.core.joint_name(j) for j in range(self.num_joints)]

    @property
    def tube_names(self) -> list[str]:
        """Tube names, outermost first."""
        return [t.name for t in self.core.description.tubes]

    @property
    def joint_limits(self) -> np.ndarray:
        """(num_joints, 2) lower and upper limits; rotations may be infinite."""
        d = self.core.description
        rows = [(r.lower, r.upper) for r in d.rotations] + [(t.lower, t.upper) for t in d.translations]
        return np.array(rows, dtype=float)

    @property
    def ik_gamma(self) -> float:
        """The IK's tangent-error scale gamma, m/rad."""
        return self.core.description.ik_gamma

    @property
    def hash(self) -> str:
        """SHA-256 of the canonical description: equal for files describing the same robot."""
        return self.spec.hash

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, tubes={self.num_tubes}, joints={self.joint_names})"

    def home(self) -> np.ndarray:
        """A joint vector inside the limits: zero rotations, translations at mid-range
        (moved to the nearest point that satisfies the coupled limits, if any)."""
        q = np.zeros(self.num_joints)
        lim = self.joint_limits
        for j in range(self.num_tubes, self.num_joints):
            q[j] = 0.5 * (lim[j, 0] + lim[j, 1])
        q = np.clip(q, lim[:, 0], lim[:, 1])
        if self.core.coupled_constraints[1].size:
            q = np.asarray(self.core.project_joints(q))
        return q

    @property
    def coupled_constraints(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, b): the coupled limits of the robot file as linear inequalities A q >= b."""
        a, b = self.core.coupled_constraints
        return np.asarray(a), np.asarray(b)

    def within_coupled_limits(self, q: np.ndarray) -> np.ndarray:
        """Whether each joint vector (a row of q, or q itself) satisfies the coupled limits
        (1e-12 m tolerance); all True for a robot without any. Limits are not checked."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.num_joints:
            raise InputError(f"{self.name}: joint vectors have {self.num_joints} values "
                             f"({', '.join(self.joint_names)}), got shape {q.shape}")
        a, b = self.coupled_constraints
        if b.size == 0:
            return np.ones(q.shape[:-1], dtype=bool)
        return np.all(q @ a.T >= b - 1e-12, axis=-1)

    def random_joints(self, count: int, rng: Optional[np.random.Generator] = None) -> np.ndarray:
        """Uniform random joints: rotations in [-pi, pi] (or their limits), translations in
        their limits and, when the robot has coupled limits, inside them (uniform over
        that set, by rejection)."""
        count = _count(count, "count", 0, MAX_RANDOM_JOINTS)
        rng = rng or np.random.default_rng()
        lim = self.joint_limits
        lo = np.where(np.isinf(lim[:, 0]), -math.pi, lim[:, 0])
        hi = np.where(np.isinf(lim[:, 1]), math.pi, lim[:, 1])
        if self.coupled_constraints[1].size == 0:
            return lo + (hi - lo) * rng.random((count, self.num_joints))
        out = np.empty((count, self.num_joints))
        filled, tries = 0, 0
        while filled < count:
            batch = lo + (hi - lo) * rng.random((max(2 * (count - filled), 64), self.num_joints))
            ok = batch[self.within_coupled_limits(batch)]
            take = min(len(ok), count - filled)
            out[filled:filled + take] = ok[:take]
            filled += take
            tries += 1
            if tries > 1000 and filled < count:
                raise InputError(
                    f"{self.name}: the coupled limits leave too small a part of the translation box "
                    f"to sample by rejection ({filled} of {count} after {tries} batches)"
                )
        return out

    # --- input checks ----------------------------------------------------
    def _joints(self, q: ArrayLike, check_limits: bool) -> np.ndarray:
        try:
            arr = np.ascontiguousarray(q, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"joints must be {self.num_joints} numbers, got {q!r}") from None
        if arr.shape != (self.num_joints,):
            raise InputError(
                f"expected {self.num_joints} joint values ({', '.join(self.joint_names)}), "
                f"got shape {arr.shape}"
            )
        err = self.core.check_joints(arr, check_limits)
        if err:
            raise InputError(err)
        return arr

    def _matrix(self, a: ArrayLike, cols: int, what: str) -> np.ndarray:
        try:
            arr = np.ascontiguousarray(a, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be numbers") from None
        if arr.ndim == 1 and cols == 0 and arr.size == 0:
            arr = arr.reshape(0, 0)
        if arr.ndim != 2 or arr.shape[1] != cols:
            raise InputError(f"{what} must have shape (N, {cols}), got {arr.shape}")
        return arr

    def tip_arc_length(self, q: ArrayLike) -> float:
        """Arc length s_max of the tip (the furthest distal end) for joints q."""
        _, offsets, _ = self.core.place(self._joints(q, False))
        tubes = self.core.description.tubes
        return float(max(offsets[i] + tubes[i].length for i in range(self.num_tubes)))

    def max_reach(self) -> float:
        """The farthest any tip point can be from the base frame's origin, m: the tip's arc
        length plus tube 1's translation, at its largest over the translation limits (it is
        linear in them, so at a corner of their box; the coupled limits only shrink it). A
        target beyond it is unreachable whatever the joints (often millimetres given for
        metres)."""
        lo, hi = self.joint_limits[self.num_tubes:, 0], self.joint_limits[self.num_tubes:, 1]
        best = 0.0
        for corner in itertools.product(*zip(lo, hi)):
            q = np.concatenate([np.zeros(self.num_tubes), corner])
            _, _, l1 = self.core.place(np.ascontiguousarray(q))
            best = max(best, self.tip_arc_length(q) + abs(float(l1)))
        return best

    def implausible_values(self) -> list:
        """Values that load but are unlike any concentric tube robot, each a sentence naming
        the tube or joint, the value and the unit it suggests: a diameter over 20 mm, a
        Young's modulus (EI / I of an absolute-stiffness robot) under 1 GPa, a rotation range
        over 100 rad, a translation limit beyond 1 m. Empty for a plausible robot."""
        out = []
        d = self.core.description
        for t in d.tubes:
            if t.outer_diameter > PLAUSIBLE_MAX_DIAMETER:
                out.append(f"tube {t.name}: outer_diameter {t.outer_diameter:g} m is over "
                           f"{PLAUSIBLE_MAX_DIAMETER * 1e3:g} mm (millimetres given for metres?)")
            second_moment = math.pi / 64 * (t.outer_diameter ** 4 - t.inner_diameter ** 4)
            if d.relative_stiffness or not second_moment > 0:
                continue
            for k, sec in enumerate(t.sections):
                youngs = sec.bending_stiffness / second_moment
                if youngs < PLAUSIBLE_MIN_YOUNGS_MODULUS:
                    out.append(f"tube {t.name} section {k + 1}: E = EI / I = {youngs:.3g} Pa is under "
                               f"{PLAUSIBLE_MIN_YOUNGS_MODULUS / 1e9:g} GPa (GPa given for Pa?)")
                    break
        for name, lim in zip(self.joint_names[:self.num_tubes], d.rotations):
            if lim.upper - lim.lower > PLAUSIBLE_MAX_ROTATION_RANGE and math.isfinite(lim.upper - lim.lower):
                out.append(f"joint {name}: a range of {lim.upper - lim.lower:g} rad is over "
                           f"{PLAUSIBLE_MAX_ROTATION_RANGE:g} rad (degrees given for radians?)")
        for name, lim in zip(self.joint_names[self.num_tubes:], d.translations):
            if max(abs(lim.lower), abs(lim.upper)) > PLAUSIBLE_MAX_TRANSLATION:
                out.append(f"joint {name}: limits [{lim.lower:g}, {lim.upper:g}] m reach beyond "
                           f"{PLAUSIBLE_MAX_TRANSLATION:g} m (millimetres given for metres?)")
        return out

    # --- kinematics ------------------------------------------------------
    def fk(
        self,
        q: ArrayLike,
        *,
        twist_guess: Optional[ArrayLike] = None,
        settings: Optional[FKSettings] = None,
        check_limits: bool = True,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
        start: Optional[LoadedFKResult] = None,
        compliance: bool = False,
        joint_jacobian: bool = False,
        stability: bool = False,
        loaded_settings: Optional[LoadedFKSettings] = None,
    ) -> FKResult:
        """Forward kinematics (boundary-value problem) for joints q.

        ``twist_guess`` (one value per tube, e.g. ``previous.twist``) warm-starts
        Newton (it follows that branch); without it a cold start searches for the
        stable solution and says in ``status`` / ``stable_branches`` when several
        exist (bistable) or none (docs/stability.md). Every result carries
        ``stability`` (> 0 stable) and ``stable``.

        With ``force`` (N) and/or ``moment`` (N m), both in the base frame, at the
        tip (the moment about the tip point), the loaded model is solved and a
        :class:`LoadedFKResult` returned (docs/loads.md); the robot needs absolute
        stiffness. ``start`` (a previous LoadedFKResult) warm-starts it;
        ``compliance``, ``joint_jacobian`` and ``stability`` add those derivatives.
        """
        arr = self._joints(q, check_limits)
        if force is not None or moment is not None or start is not None:
            return self._loaded_fk(arr, force, moment, start, compliance, joint_jacobian,
                                   stability, loaded_settings)
        guess = None
        if twist_guess is not None:
            guess = np.ascontiguousarray(twist_guess, dtype=float)
        solver = _core.ForwardKinematics(self.core, settings or FKSettings())
        return _fk_result(solver.solve(arr, guess))

    def _loaded_solver(self, settings: Optional[LoadedFKSettings]):
        if self.core.description.relative_stiffness:
            raise InputError(
                f"robot {self.name!r} gives relative stiffnesses (relative_EI): a load needs the "
                "bending stiffness in N m^2 (EI, or E with the tube diameters)"
            )
        return _core.LoadedForwardKinematics(self.core, settings or LoadedFKSettings())

    def _loaded_fk(self, q, force, moment, start, compliance, joint_jacobian, stability,
                   settings) -> LoadedFKResult:
        f = _vector3(force, "force")
        m = _vector3(moment, "moment")
        solver = self._loaded_solver(settings)
        # The loaded solver refuses bad input with an InputError: joints, a non-finite load,
        # a load beyond any tube (a unit mistake).
        if start is not None:
            kept = start.newton_jacobian
            out = solver.solve(q, f, m, False, np.ascontiguousarray(start.twist, dtype=float),
                               np.ascontiguousarray(start.tip_bishop, dtype=float), float(start.theta1),
                               None if kept is None else np.ascontiguousarray(kept, dtype=float))
        else:
            out = solver.solve(q, f, m)
        der = {}
        if compliance or joint_jacobian or stability:
            der = solver.derivatives(joint_jacobian, compliance, stability)
        return LoadedFKResult(
            position=out["position"],
            rotation=out["rotation"],
            converged=bool(out["converged"]),
            iterations=int(out["iterations"]),
            residual=float(out["residual"]),
            twist=out["twist"],
            force=f,
            moment=m,
            load_levels=int(out["load_levels"]),
            base_moment=out["base_moment"],
            tip_bishop=out["tip_bishop"],
            theta1=float(q[0]),
            compliance=der.get("compliance"),
            joint_jacobian=der.get("joint_jacobian"),
            stability=der.get("stability"),
            status=_loaded_status(bool(out["converged"]), der.get("stability"), bool(out["overstrained"])),
            newton_jacobian=out["newton_jacobian"],
            **self._strain(out),
        )

    def _strain(self, out: dict) -> dict:
        """The strain fields of a LoadedFKResult from the solver's dict."""
        known = math.isfinite(out["max_strain"])
        return {"max_strain": float(out["max_strain"]) if known else None,
                "strain_tube": (self.core.description.tubes[int(out["strain_tube"])].name
                                if known and out["strain_tube"] >= 0 else None),
                "strain_s": float(out["strain_s"]) if known else None,
                "overstrained": bool(out["overstrained"]),
                "load_fraction": float(out["load_fraction"])}

    def fk_batch(
        self,
        q: ArrayLike,
        *,
        warm_start: bool = False,
        settings: Optional[FKSettings] = None,
        check_limits: bool = True,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
        compliance: bool = False,
        joint_jacobian: bool = False,
        stability: bool = False,
        loaded_settings: Optional[LoadedFKSettings] = None,
        threads: Optional[int] = None,
    ):
        """Forward kinematics for every row of q (N x num_joints).

        With ``warm_start`` each row starts from the previous row's solution
        (for trajectories, in one thread); otherwise every row starts cold, and
        the rows are shared among ``threads`` threads (None: one per core; the
        results do not depend on it). With ``force`` and/or ``moment`` (shape (3,)
        for all rows, or (N, 3)) the loaded model is solved and a
        :class:`LoadedFKBatch` returned.
        """
        arr = self._matrix(q, self.num_joints, "joint array")
        nthreads = _threads(threads)
        if force is None and moment is None:
            out = _core.fk_batch(self.core, settings or FKSettings(), arr, warm_start, check_limits,
                                 nthreads)
            out["status"] = np.array(_core.FK_STATUS)[out["status"]]
            return FKBatch(**out)
        rows = arr.shape[0]
        f = _rows3(force, rows, "force")
        m = _rows3(moment, rows, "moment")
        solver_settings = loaded_settings or LoadedFKSettings()
        self._loaded_solver(solver_settings)  # the relative-stiffness check
        out = _core.loaded_fk_batch(self.core, solver_settings, arr, f, m, warm_start, check_limits,
                                    joint_jacobian, compliance, stability, nthreads)
        return LoadedFKBatch(**out)

    def tip_ivp(
        self,
        psi: ArrayLike,
        translations: Optional[ArrayLike] = None,
        *,
        settings: Optional[IntegrationSettings] = None,
        threads: Optional[int] = None,
    ) -> TipBatch:
        """Tip initial-value solves of the reduced model (paper III.A).

        ``psi``: distal-end angles psi_2..psi_n relative to tube 1, shape (N, n-1)
        (or one row). ``translations``: the free translation joints' offsets d
        (relative to tube 1), shape (N, n_free); default zeros. ``threads``: as
        in :meth:`fk_batch`.
        """
        nthreads = _threads(threads)
        u = self.num_tubes - 1
        nf = self.core.num_free_translations
        psi_arr = np.asarray(psi, dtype=float)
        if psi_arr.ndim <= 1:
            psi_arr = psi_arr.reshape(1, u)
        psi_arr = self._matrix(psi_arr, u, "distal angle array")
        if translations is None:
            tr = np.zeros((psi_arr.shape[0], nf))
        else:
            tr = np.asarray(translations, dtype=float)
            if tr.ndim <= 1:
                tr = tr.reshape(1, nf) if tr.size == nf else tr
            tr = self._matrix(tr, nf, "translation array")
        out = _core.tip_ivp_batch(self.core, settings or IntegrationSettings(), psi_arr, tr, nthreads)
        tip = out.pop("tip")  # position, tangent: the position's three columns
        return TipBatch(position=np.ascontiguousarray(tip[:, :3]), **out)

    def shape(
        self,
        q: ArrayLike,
        s: Optional[ArrayLike] = None,
        *,
        num: int = 200,
        settings: Optional[FKSettings] = None,
        check_limits: bool = True,
        force: Optional[ArrayLike] = None,
        moment: Optional[ArrayLike] = None,
    ) -> Shape:
        """Backbone frames at arc lengths ``s`` (default: ``num`` points from 0 to the tip),
        under a tip ``force`` and ``moment`` when given (then ``fk`` is a LoadedFKResult)."""
        arr = self._joints(q, check_limits)
        if s is None:
            num = _count(num, "num", 2, MAX_SHAPE_POINTS)
            s = np.linspace(0.0, self.tip_arc_length(arr), num)
        try:
            s_arr = np.ascontiguousarray(s, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError("arc lengths s must be numbers") from None
        if s_arr.size > MAX_SHAPE_POINTS:
            raise InputError(f"at most {MAX_SHAPE_POINTS} arc lengths per shape call, got {s_arr.size}")
        if force is not None or moment is not None:
            return self._loaded_shape(arr, s_arr, force, moment)
        out = _core.shape(self.core, settings or FKSettings(), arr, s_arr)
        return Shape(
            s=s_arr,
            position=out["position"],
            rotation=out["rotation"],
            theta=out["theta"],
            present=out["present"],
            offsets=out["offsets"],
            fk=_fk_result(out["fk"]),
        )

    def _loaded_shape(self, q, s, force, moment) -> Shape:
        f = _vector3(force, "force")
        m = _vector3(moment, "moment")
        solver = self._loaded_solver(None)
        res = solver.solve(q, f, m)
        out = solver.shape(s)
        _, offsets, _ = self.core.place(q)
        fk = LoadedFKResult(
            position=res["position"], rotation=res["rotation"], converged=bool(res["converged"]),
            iterations=int(res["iterations"]), residual=float(res["residual"]), twist=res["twist"],
            force=f, moment=m, load_levels=int(res["load_levels"]), base_moment=res["base_moment"],
            tip_bishop=res["tip_bishop"], theta1=float(q[0]),
            status=_loaded_status(bool(res["converged"]), None, bool(res["overstrained"])),
            newton_jacobian=res["newton_jacobian"], **self._strain(res),
        )
        return Shape(s=s, position=out["position"], rotation=out["rotation"], theta=out["theta"],
                     present=out["present"], offsets=offsets, fk=fk)


def _loaded_status(converged: bool, stability: Optional[float], overstrained: bool = False) -> Optional[str]:
    """A loaded solve's status: overstrained (the load strains a tube beyond its limit: not
    physical, whether or not it converged), not_converged, or stable / unstable when the
    measure is known."""
    if overstrained:
        return "overstrained"
    if not converged:
        return "not_converged"
    if stability is None:
        return None
    return "stable" if stability > 0.0 else "unstable"


def _vector3(v: Optional[ArrayLike], what: str) -> np.ndarray:
    """A 3-vector of finite numbers (zero when None)."""
    if v is None:
        return np.zeros(3)
    try:
        arr = np.ascontiguousarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be 3 numbers (x, y, z), got {v!r}") from None
    if arr.shape != (3,):
        raise InputError(f"{what} must be 3 numbers (x, y, z), got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} must be finite, got {arr.tolist()}")
    return arr


def _rows3(v: Optional[ArrayLike], rows: int, what: str) -> np.ndarray:
    """(rows, 3): one 3-vector for every row, or one per row."""
    if v is None:
        return np.zeros((rows, 3))
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers") from None
    if arr.shape == (3,):
        arr = np.broadcast_to(arr, (rows, 3))
    if arr.shape != (rows, 3):
        raise InputError(f"{what} must have shape (3,) or ({rows}, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what} must be finite")
    return np.ascontiguousarray(arr)


def _fk_result(d: dict) -> FKResult:
    return FKResult(
        position=d["position"],
        rotation=d["rotation"],
        converged=bool(d["converged"]),
        iterations=int(d["iterations"]),
        residual=float(d["residual"]),
        twist=d["twist"],
        stability=float(d["stability"]),
        status=str(d["status"]),
        stable_branches=None if d["stable_branches"] < 0 else int(d["stable_branches"]),
    )
