"""What the loop's IK and the apps run on: the :class:`Kinematics` protocol, met by
a fitted :class:`~ctrkit.model.Model` and by :class:`~ctrkit.ik.ExactKinematics`.
Code that needs kinematics asks them what it needs (their loop IK strategy, the
loop's IK stage without a clock, the tips along a path) instead of asking which
kind they are."""

from __future__ import annotations

from typing import Optional, Protocol, runtime_checkable

import numpy as np

__all__ = ["Kinematics"]


@runtime_checkable
class Kinematics(Protocol):
    """The protocol (structural: nothing to inherit)."""

    #: The robot (:class:`~ctrkit.robot.Robot`): the exact model of the measured joints.
    robot: object
    #: What the IK runs on, for reports ("fitted model", "exact model").
    label: str

    def evaluate(self, q, *, jacobian: bool = False):
        """Tips of joints q (one row or (N, num_joints)) as a ``model.ModelOutput``."""

    def in_domain(self, q) -> np.ndarray:
        """(N,) bools: where the kinematics vouch for their answers."""

    def cycle_ik(self):
        """A new loop IK strategy (``_core.CycleIK``) for a ``control.Loop``."""

    def follower_simulation(self, settings, q0):
        """The loop's IK stage without a clock (``_core.FollowerSimulation``) from desired joints q0."""

    def path_tips(self, q, twist=None) -> Optional[tuple]:
        """(positions, tangents, twist at the end or None) along joint rows q as the loop's
        IK follows them, or None where the path leaves the branch it starts on."""
