"""Planar pose steps and the covariance a PyFG file puts on them (coopnav's DR carries none).

An ``EDGE_SE2`` holds one pose in the frame of the one before (:func:`relative`,
undone by :func:`compose`) and a 3x3 covariance, and a robot's first pose a
prior. Whoever writes a graph says what those covariances are, as an
:class:`EdgeNoise`: :class:`OdometryNoise` is the same covariance on every step
(``coopnav convert``'s ``--odom-sigma``/``--heading-sigma``); a noise that grows
with the step's length and duration (coopnav's own odometry model) is another.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from coopnav.frames import wrap_scalar
from coopnav.io.formats.pyfg_graph import Cov6
from coopnav.validate import positive

Pose = tuple[float, float, float]


class EdgeNoise(Protocol):
    """The covariances of a robot's start prior and of each of its odometry steps."""

    def start_covariance(self) -> Cov6:
        """The first pose's prior covariance (PyFG's upper triangle)."""
        ...

    def step_covariance(self, step: Pose, dt_s: float) -> Cov6:
        """One step's covariance, in the frame of the pose it starts from.

        Args:
            step: The step (``relative(before, after)``).
            dt_s: Its duration (s).
        """
        ...


@dataclass(frozen=True, slots=True)
class OdometryNoise:
    """One covariance on every odometry edge and start prior.

    Attributes:
        sigma_m: One-sigma error of a step along each axis (m).
        sigma_rad: One-sigma error of a step's heading change (rad).
    """

    sigma_m: float
    sigma_rad: float

    def __post_init__(self) -> None:
        positive("sigma_m", self.sigma_m, "m")
        positive("sigma_rad", self.sigma_rad, "rad")

    @property
    def covariance(self) -> Cov6:
        """The 3x3 diagonal covariance as PyFG's upper triangle."""
        return diagonal_covariance(self.sigma_m, self.sigma_m, self.sigma_rad)

    def start_covariance(self) -> Cov6:
        """:attr:`covariance`."""
        return self.covariance

    def step_covariance(self, step: Pose, dt_s: float) -> Cov6:
        """:attr:`covariance`, whatever the step."""
        return self.covariance


def diagonal_covariance(sigma_x: float, sigma_y: float, sigma_theta: float) -> Cov6:
    """A diagonal pose covariance from its three sigmas, as PyFG's upper triangle."""
    return (sigma_x**2, 0.0, 0.0, sigma_y**2, 0.0, sigma_theta**2)


def relative(a: Pose, b: Pose) -> Pose:
    """Pose ``b`` in pose ``a``'s frame (what an ``EDGE_SE2`` from ``a`` to ``b`` holds)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return (c * dx + s * dy, -s * dx + c * dy, wrap_scalar(b[2] - a[2]))


def compose(a: Pose, d: Pose) -> Pose:
    """Pose ``a`` moved by ``d``, given in ``a``'s frame (the inverse of :func:`relative`)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * d[0] - s * d[1], a[1] + s * d[0] + c * d[1], wrap_scalar(a[2] + d[2]))
