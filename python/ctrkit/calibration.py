"""Calibration: a robot's section parameters from measured tips (docs/calibration.md).

Nonlinear least squares (scipy's ``least_squares``, trust-region reflective)
on the exact model, with the exact Jacobian of every tip with respect to the
parameters: the solver's variational pass and the implicit-function theorem
through the converged shooting (``LoadedForwardKinematics.parameter_derivatives``),
never finite differences.

Parameters (names as printed, groups in brackets):

* ``tubeI.sectionK.EI_ratio`` [stiffness]: the section's bending stiffness
  relative to tube 1's first section (which stays as the file says: without a
  load only ratios matter). The section's GJ/EI ratio is kept.
* ``tubeI.sectionK.curvature`` [curvature], 1/m: every curved section.
* ``torsion_scale`` [torsion]: one factor on every section's torsional stiffness.
* ``base_x``, ``base_y``, ``base_z`` [base], m: where the measurements see the
  robot's base (added to every model tip). Reported; a robot file has no place
  for it.

Default: stiffness and curvature. Residuals are weighted by the measurement
noise: the three position components divided by ``position_sigma`` (m), the two
components of the tangent's tilt (the model tangent along two unit vectors
perpendicular to the measured one) by ``angle_sigma`` (rad). Standard errors from the
Jacobian at the solution, scaled by the residual variance. Parameters the data
cannot separate (a direction of the scaled Jacobian along which changing them by
100 % moves the residuals by less than the noise) are held at their file values
and reported, not fitted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from . import _core
from .errors import InputError
from .io.measurement_file import Measurements

__all__ = [
    "CalibrationResult",
    "Parameter",
    "available_parameters",
    "calibrate",
    "select_parameters",
]

DEFAULT_PARAMETERS = ("stiffness", "curvature")
DEFAULT_POSITION_SIGMA = 0.05e-3  # m
DEFAULT_ANGLE_SIGMA = math.radians(0.05)  # rad


@dataclass(frozen=True)
class Parameter:
    """One calibration parameter."""

    name: str
    kind: str  #: "EI_ratio", "curvature", "torsion_scale" or "base"
    tube: int = -1  #: 0-based, for section parameters
    section: int = -1  #: 0-based, for section parameters
    axis: int = -1  #: 0, 1, 2 for base offsets
    unit: str = ""


@dataclass
class CalibrationResult:
    """What ``calibrate`` found."""

    parameters: list  #: [Parameter] asked for (fitted and held)
    before: np.ndarray  #: values in the robot file (base: 0)
    after: np.ndarray  #: calibrated values (held parameters: as before)
    std: np.ndarray  #: standard errors (NaN for held parameters)
    identifiable: np.ndarray  #: bool per parameter
    unidentifiable_groups: list  #: [[names]] the data cannot separate
    residual_before: np.ndarray  #: (N, 6) position (m) and tangent residuals before
    residual_after: np.ndarray  #: (N, 6) after
    has_tangents: bool
    converged: bool
    message: str
    evaluations: int
    rows_not_converged: int  #: FK rows that did not converge at the solution
    sections: list = field(default_factory=list)  #: calibrated [[{"EI","GJ","curvature"}]]
    correlation: Optional[np.ndarray] = None  #: of the fitted parameters

    def rms_position(self, after: bool = True) -> float:
        """RMS tip position residual (m), after calibration or (``after=False``) before."""
        r = self.residual_after if after else self.residual_before
        return float(np.sqrt(np.mean(np.sum(r[:, :3] ** 2, axis=1))))

    def rms_angle(self, after: bool = True) -> Optional[float]:
        """RMS tangent residual (rad), or None when the data has no tangents."""
        if not self.has_tangents:
            return None
        r = self.residual_after if after else self.residual_before
        return float(np.sqrt(np.mean(np.sum(r[:, 3:] ** 2, axis=1))))  # rad (small angles)

    def value(self, name: str) -> float:
        """The calibrated value of the parameter called ``name``; KeyError if it was not asked for."""
        for p, v in zip(self.parameters, self.after):
            if p.name == name:
                return float(v)
        raise KeyError(name)

    def to_json(self) -> dict:
        """What ``ctrkit calibrate --json`` prints: parameters (name, unit, before, after, std, identifiable), RMS residuals before and after, unidentifiable groups."""
        def num(v):
            return None if v is None or not math.isfinite(v) else float(v)

        out = {
            "parameters": [
                {"name": p.name, "unit": p.unit, "before": float(b), "after": float(a),
                 "std": num(s), "identifiable": bool(i)}
                for p, b, a, s, i in zip(self.parameters, self.before, self.after, self.std,
                                         self.identifiable)
            ],
            "unidentifiable": self.unidentifiable_groups,
            "rows": int(len(self.residual_after)),
            "rms_position_before_mm": 1e3 * self.rms_position(False),
            "rms_position_after_mm": 1e3 * self.rms_position(True),
            "max_position_after_mm": 1e3 * float(np.max(np.linalg.norm(self.residual_after[:, :3], axis=1))),
            "converged": bool(self.converged),
            "evaluations": int(self.evaluations),
            "rows_not_converged": int(self.rows_not_converged),
            "message": self.message,
        }
        if self.has_tangents:
            out["rms_angle_before_deg"] = math.degrees(self.rms_angle(False))
            out["rms_angle_after_deg"] = math.degrees(self.rms_angle(True))
        return out


def _section_values(description) -> list[list[tuple[float, float, float]]]:
    return [[(s.bending_stiffness, s.torsional_stiffness, s.curvature) for s in t.sections]
            for t in description.tubes]


def available_parameters(robot) -> list[Parameter]:
    """Every parameter ``calibrate`` can fit for this robot."""
    secs = _section_values(robot.spec.description)
    out = []
    for i, tube in enumerate(secs):
        for k, _ in enumerate(tube):
            if i or k:
                out.append(Parameter(f"tube{i + 1}.section{k + 1}.EI_ratio", "EI_ratio", i, k))
    for i, tube in enumerate(secs):
        for k, (_, _, kappa) in enumerate(tube):
            if kappa != 0.0:
                out.append(Parameter(f"tube{i + 1}.section{k + 1}.curvature", "curvature", i, k,
                                     unit="1/m"))
    out.append(Parameter("torsion_scale", "torsion_scale"))
    out += [Parameter(f"base_{c}", "base", axis=a, unit="m") for a, c in enumerate("xyz")]
    return out


_GROUPS = {"stiffness": "EI_ratio", "curvature": "curvature", "torsion": "torsion_scale",
           "base": "base"}


def select_parameters(robot, names: Optional[Sequence[str]] = None) -> list[Parameter]:
    """Parameters by name or group (stiffness, curvature, torsion, base); default
    stiffness and curvature."""
    names = list(DEFAULT_PARAMETERS if names is None else names)
    avail = available_parameters(robot)
    by_name = {p.name: p for p in avail}
    chosen: list[Parameter] = []
    for name in names:
        name = name.strip()
        if name in _GROUPS:
            group = [p for p in avail if p.kind == _GROUPS[name]]
        elif name in by_name:
            group = [by_name[name]]
        else:
            raise InputError(
                f"unknown calibration parameter {name!r}: use a group ({', '.join(_GROUPS)}) or one "
                f"of {', '.join(by_name)}"
            )
        chosen += [p for p in group if p not in chosen]
    if not chosen:
        raise InputError("no calibration parameters chosen")
    return chosen


class _Model:
    """The robot as a function of the parameters: tips, residuals, Jacobian."""

    def __init__(self, robot, params: list[Parameter], data: Measurements, position_sigma: float,
                 angle_sigma: float):
        self.robot = robot
        self.params = params
        self.data = data
        self.sp, self.st = position_sigma, angle_sigma
        self.file = _section_values(robot.spec.description)
        self.ei11 = self.file[0][0][0]
        self.gj_over_ei = [[gj / ei for (ei, gj, _) in t] for t in self.file]
        self.flat = [(i, k) for i, t in enumerate(self.file) for k in range(len(t))]
        self.starts: list = [None] * len(data)
        self.zero = np.zeros(3)

    def initial(self) -> np.ndarray:
        x = []
        for p in self.params:
            if p.kind == "EI_ratio":
                x.append(self.file[p.tube][p.section][0] / self.ei11)
            elif p.kind == "curvature":
                x.append(self.file[p.tube][p.section][2])
            elif p.kind == "torsion_scale":
                x.append(1.0)
            else:
                x.append(0.0)
        return np.array(x, dtype=float)

    def sections(self, x) -> tuple[list[list[list[float]]], float, np.ndarray]:
        """Section values [[EI, GJ, kappa]], the torsion scale, the base offset."""
        vals = [[[ei, gj, ka] for (ei, gj, ka) in t] for t in self.file]
        scale, base = 1.0, np.zeros(3)
        for p, v in zip(self.params, x):
            if p.kind == "EI_ratio":
                vals[p.tube][p.section][0] = v * self.ei11
            elif p.kind == "curvature":
                vals[p.tube][p.section][2] = v
            elif p.kind == "torsion_scale":
                scale = v
            else:
                base[p.axis] = v
        for i, t in enumerate(vals):
            for k, sec in enumerate(t):
                sec[1] = scale * self.gj_over_ei[i][k] * sec[0]
        return vals, scale, base

    def solver(self, vals):
        desc = _core.RobotDescription(self.robot.spec.description)
        tubes = desc.tubes
        for t, tv in zip(tubes, vals):
            secs = t.sections
            for s, (ei, gj, ka) in zip(secs, tv):
                s.bending_stiffness, s.torsional_stiffness, s.curvature = ei, gj, ka
            t.sections = secs
        desc.tubes = tubes
        try:
            core = _core.Robot(desc)
        except ValueError as exc:
            raise InputError(f"the calibration left the robot's range: {exc}") from None
        # A row's first solve (no start yet) finds the unloaded solution as ctrkit fk does
        # (ForwardKinematics' branch search): a row fk solves is never refused here.
        settings = _core.LoadedFKSettings()
        settings.cold_search = True
        return core, _core.LoadedForwardKinematics(core, settings)

    def directions(self, vals, scale) -> np.ndarray:
        """Changes of (EI, GJ, kappa) per section for each parameter the pass sees."""
        pass_params = [p for p in self.params if p.kind != "base"]
        d = np.zeros((len(pass_params), len(self.flat), 3))
        for c, p in enumerate(pass_params):
            for s, (i, k) in enumerate(self.flat):
                if p.kind == "EI_ratio" and (i, k) == (p.tube, p.section):
                    d[c, s, 0] = self.ei11
                    d[c, s, 1] = scale * self.gj_over_ei[i][k] * self.ei11
                elif p.kind == "curvature" and (i, k) == (p.tube, p.section):
                    d[c, s, 2] = 1.0
                elif p.kind == "torsion_scale":
                    d[c, s, 1] = self.gj_over_ei[i][k] * vals[i][k][0]
        return d

    def tips(self, x, jacobian: bool):
        """Model tips (N, 3), tangents (N, 3), per-row d(p, t)/dx (N, 6, P), converged."""
        vals, scale, base = self.sections(x)
        core, fk = self.solver(vals)
        dirs = self.directions(vals, scale)
        pass_idx = [j for j, p in enumerate(self.params) if p.kind != "base"]
        n = len(self.data)
        P = len(self.params)
        pos = np.empty((n, 3))
        tan = np.empty((n, 3))
        jac = np.zeros((n, 6, P)) if jacobian else None
        ok = np.ones(n, dtype=bool)
        for r in range(n):
            q = np.ascontiguousarray(self.data.joints[r])
            start = self.starts[r]
            if start is not None:
                out = fk.solve(q, self.zero, self.zero, False, start[0], start[1], start[2])
            else:
                out = fk.solve(q, self.zero, self.zero)
            ok[r] = out["converged"]
            if ok[r]:
                self.starts[r] = (out["twist"], out["tip_bishop"], float(q[0]))
            R = out["rotation"]
            t = R[:, 2]
            pos[r] = out["position"] + base
            tan[r] = t
            if jacobian:
                if pass_idx:
                    D = fk.parameter_derivatives(dirs)  # (6, P_pass)
                    jac[r, :3, pass_idx] = D[:3].T
                    jac[r, 3:, pass_idx] = np.cross(D[3:].T, t)  # dt = dphi x t
                for j, p in enumerate(self.params):
                    if p.kind == "base":
                        jac[r, p.axis, j] = 1.0
        return pos, tan, jac, ok

    def tangent_basis(self):
        """Two unit vectors perpendicular to each measured tangent: the tangent
        residual is the model tangent's components along them (the tilt, two
        numbers; the third component is second order and carries no noise)."""
        if not hasattr(self, "_basis"):
            t = self.data.tangent
            helper = np.where(np.abs(t[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
            e1 = np.cross(t, helper)
            e1 /= np.linalg.norm(e1, axis=1)[:, None]
            self._basis = (e1, np.cross(t, e1))
        return self._basis

    def weighted(self, x, jacobian: bool):
        pos, tan, jac, ok = self.tips(x, jacobian)
        rp = pos - self.data.position
        parts = [rp / self.sp]
        blocks = []
        if jacobian:
            blocks.append(jac[:, :3, :].reshape(-1, jac.shape[2]) / self.sp)
        rt = None
        if self.data.tangent is not None:
            e1, e2 = self.tangent_basis()
            tilt = np.stack([np.sum(e1 * tan, axis=1), np.sum(e2 * tan, axis=1)], axis=1)
            parts.append(tilt / self.st)
            if jacobian:
                dtilt = np.stack([np.einsum("nc,ncp->np", e1, jac[:, 3:, :]),
                                  np.einsum("nc,ncp->np", e2, jac[:, 3:, :])], axis=1)
                blocks.append(dtilt.reshape(-1, jac.shape[2]) / self.st)
            rt = tan - self.data.tangent
        r = np.concatenate([p.ravel() for p in parts])
        J = np.vstack(blocks) if jacobian else None
        return r, J, ok, np.hstack([rp, rt if rt is not None else np.zeros_like(rp)])


def _parameter_scale(params: list[Parameter], x: np.ndarray) -> np.ndarray:
    """Sizes in which a parameter's standard error is judged: its value (relative
    change) for stiffness ratios, curvatures and the torsion scale, 1 mm for base
    offsets."""
    return np.array([1e-3 if p.kind == "base" else max(abs(v), 1e-12) for p, v in zip(params, x)])


def _weak_groups(J: np.ndarray, scale: np.ndarray, names: list[str]) -> list[list[int]]:
    """Index groups of parameters the (weighted) Jacobian cannot separate: the
    directions of J diag(scale) whose singular value is below 1 (a 100 % change
    moves the weighted residuals by less than one noise unit) or below 1e-9 of
    the largest."""
    Js = J * scale[None, :]
    if Js.size == 0:
        return []
    _, s, vt = np.linalg.svd(Js, full_matrices=False)
    smax = s[0] if s.size else 0.0
    groups = []
    for k in range(len(s)):
        if s[k] >= 1.0 and s[k] >= 1e-9 * smax:
            continue
        v = np.abs(vt[k])
        members = sorted(int(j) for j in np.flatnonzero(v >= 0.25 * v.max()))
        if members not in groups:
            groups.append(members)
    # A rank-deficient J has fewer singular values than parameters when tall is
    # false; the missing directions are the null space of its rows.
    if Js.shape[0] < Js.shape[1]:
        groups.append(list(range(Js.shape[1])))
    return groups


#: How far a measured tip may lie beyond the robot's reach (m): the base offset the
#: calibration can fit, and a tracker's registration error.
REACH_MARGIN = 0.1


def _check_reach(robot, q: np.ndarray, position: np.ndarray, where: str) -> None:
    """A measured tip farther from the base than the robot reaches at joints q (the tip's arc
    length plus tube 1's translation) by more than REACH_MARGIN: not a measurement of this robot
    (often millimetres given for metres)."""
    _, _, l1 = robot.core.place(np.ascontiguousarray(q))
    reach = robot.tip_arc_length(q) + abs(float(l1))
    distance = math.hypot(*(float(v) for v in position))  # no overflow warning at 1e308
    if not distance <= reach + REACH_MARGIN:
        raise InputError(f"{where}: the measured tip (x, y, z) is {distance:.6g} m from the base, beyond the "
                         f"{reach:.4g} m the robot reaches at these joints (+ {REACH_MARGIN:g} m); positions are "
                         "in metres")


def calibrate(robot, data: Measurements, parameters: Optional[Sequence[str]] = None, *,
              position_sigma: float = DEFAULT_POSITION_SIGMA,
              angle_sigma: float = DEFAULT_ANGLE_SIGMA, max_evaluations: int = 100) -> CalibrationResult:
    """Fits the chosen parameters to the measured tips (docs/calibration.md)."""
    from scipy.optimize import least_squares

    if not (position_sigma > 0 and math.isfinite(position_sigma)):
        raise InputError(f"position sigma must be a finite number > 0, got {position_sigma}")
    if not (angle_sigma > 0 and math.isfinite(angle_sigma)):
        raise InputError(f"angle sigma must be a finite number > 0, got {angle_sigma}")
    if data.joints.shape[1] != robot.num_joints:
        raise InputError(f"measurements have {data.joints.shape[1]} joints, {robot.name} has {robot.num_joints}")
    for r, q in enumerate(data.joints):
        # Within the limits (and coupled limits): the robot cannot be measured beyond them.
        err = robot.core.check_joints(np.ascontiguousarray(q), True)
        if err:
            raise InputError(f"{data.source}: line {r + 2}: {err}")
        _check_reach(robot, q, data.position[r], f"{data.source}: line {r + 2}")
    params = select_parameters(robot, parameters)
    model = _Model(robot, params, data, position_sigma, angle_sigma)
    x0 = model.initial()
    names = [p.name for p in params]
    r0, J0, ok0, res_before = model.weighted(x0, True)
    if not ok0.all():
        raise InputError(
            f"{data.source}: the model of {robot.name} does not converge at line "
            f"{int(np.flatnonzero(~ok0)[0]) + 2} (joints {data.joints[~ok0][0].tolist()})"
        )

    # Hold what the data cannot determine, then fit the rest.
    free = list(range(len(params)))
    groups_named = []
    while free:
        groups = _weak_groups(J0[:, free], _parameter_scale([params[j] for j in free], x0[free]),
                              [names[j] for j in free])
        if not groups:
            break
        held = sorted({free[j] for g in groups for j in g})
        for g in groups:
            group = [names[free[j]] for j in g]
            if group not in groups_named:
                groups_named.append(group)
        free = [j for j in free if j not in held]

    x = x0.copy()
    cache = {}

    def full(z):
        y = x0.copy()
        y[free] = z
        return y

    def evaluate(z):
        key = z.tobytes()
        if key not in cache:
            cache.clear()
            r, J, ok, _ = model.weighted(full(z), True)
            cache[key] = (r, J[:, free], ok)
        return cache[key]

    message, converged, nfev = "nothing to fit", True, 0
    std = np.full(len(params), np.nan)
    correlation = None
    if free:
        lower = np.array([1e-3 * x0[j] if params[j].kind in ("EI_ratio", "torsion_scale") else -np.inf
                          for j in free])
        upper = np.full(len(free), np.inf)
        sol = least_squares(lambda z: evaluate(z)[0], x0[free], jac=lambda z: evaluate(z)[1],
                            bounds=(lower, upper), method="trf",
                            x_scale=_parameter_scale([params[j] for j in free], x0[free]),
                            ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=max_evaluations)
        x = full(sol.x)
        message, converged, nfev = sol.message, bool(sol.success), int(sol.nfev)
        r, J, ok = evaluate(sol.x)
        dof = max(len(r) - len(free), 1)
        s2 = float(r @ r) / dof
        try:
            cov = s2 * np.linalg.inv(J.T @ J)
            std[free] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
            d = np.sqrt(np.clip(np.diag(cov), 1e-300, None))
            correlation = cov / np.outer(d, d)
        except np.linalg.LinAlgError:
            converged = False
            message = "the Jacobian at the solution is singular"
    _, _, ok, res_after = model.weighted(x, False)
    vals, _, _ = model.sections(x)
    identifiable = np.zeros(len(params), dtype=bool)
    identifiable[free] = True
    return CalibrationResult(
        parameters=params, before=x0, after=x, std=std, identifiable=identifiable,
        unidentifiable_groups=groups_named, residual_before=res_before, residual_after=res_after,
        has_tangents=data.tangent is not None, converged=converged, message=message,
        evaluations=nfev, rows_not_converged=int((~ok).sum()),
        sections=[[{"EI": ei, "GJ": gj, "curvature": ka} for ei, gj, ka in t] for t in vals],
        correlation=correlation,
    )


def synthetic_measurements(robot, joints: np.ndarray, *, truth: Optional[dict] = None,
                           position_noise: float = 0.0, angle_noise: float = 0.0,
                           rng: Optional[np.random.Generator] = None) -> Measurements:
    """Measurements of a robot whose parameters are ``truth`` ({name: value},
    names as in available_parameters; the rest as in its file), with Gaussian
    noise: ``position_noise`` m per position component, ``angle_noise`` rad per
    component of the tangent's tilt (two, perpendicular to it). For tests and studies."""
    rng = rng or np.random.default_rng()
    params = available_parameters(robot)
    truth = dict(truth or {})
    unknown = set(truth) - {p.name for p in params}
    if unknown:
        raise InputError(f"unknown parameters {sorted(unknown)}")
    chosen = [p for p in params if p.name in truth]
    dummy = Measurements(joints, np.zeros((len(joints), 3)), None)
    model = _Model(robot, chosen or params[:1], dummy, 1.0, 1.0)
    x = model.initial()
    for j, p in enumerate(chosen):
        x[j] = truth[p.name]
    pos, tan, _, ok = model.tips(x, False)
    if not ok.all():
        raise InputError("the true robot does not converge at some configuration")
    pos = pos + position_noise * rng.standard_normal(pos.shape)
    # Tilt each tangent by a vector perpendicular to it whose two components are
    # normal with standard deviation angle_noise (the noise model of calibrate).
    g = angle_noise * rng.standard_normal(tan.shape)
    g -= np.sum(g * tan, axis=1)[:, None] * tan
    a = np.linalg.norm(g, axis=1)
    direction = np.divide(g, a[:, None], out=np.zeros_like(g), where=a[:, None] > 0)
    tan = tan * np.cos(a)[:, None] + direction * np.sin(a)[:, None]
    return Measurements(np.array(joints, dtype=float), pos, tan)
