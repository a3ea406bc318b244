"""Desired object trajectories as Drake ``Trajectory`` objects (SPEC section 7).

A :class:`Task` holds the 3-row pose trajectory ``x_d(t) = [x, y, theta](t)`` (world
frame, [m, m, rad]) on ``[0, T]`` and its time derivative ``v_d(t)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import BsplineBasis, KnotVectorType
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial, Trajectory

from drake_push.errors import ConfigError
from drake_push.scenario import TaskConfig


@dataclass(frozen=True)
class Task:
    """A desired trajectory and its derivative, both ``Trajectory`` with 3 rows.

    ``orientation`` optionally replaces the third row of ``pose`` (and its derivative
    that of ``velocity``): see :meth:`with_orientation`.
    """

    pose: Trajectory  # x_d(t) [m, m, rad]
    velocity: Trajectory  # v_d(t) [m/s, m/s, rad/s], world frame
    orientation: Trajectory | None = None  # theta_d(t) override, 1 row [rad]
    orientation_rate: Trajectory | None = None  # its derivative [rad/s]

    @property
    def duration(self) -> float:
        return self.pose.end_time() - self.pose.start_time()

    def pose_at(self, t: float) -> np.ndarray:
        x = self.pose.value(t).ravel()
        if self.orientation is not None:
            x[2] = self.orientation.value(t)[0, 0]
        return x

    def velocity_at(self, t: float) -> np.ndarray:
        v = self.velocity.value(t).ravel()
        if self.orientation_rate is not None:
            v[2] = self.orientation_rate.value(t)[0, 0]
        return v

    def with_orientation(self, times, theta) -> Task:
        """The same path with the orientation reference ``theta(times)`` (shape-preserving
        cubic through the samples), e.g. the optimiser's predicted ``theta_o(k)``."""
        theta_traj = PiecewisePolynomial.CubicShapePreserving(
            np.asarray(times, dtype=float), np.asarray(theta, dtype=float)[None, :], True
        )
        return Task(self.pose, self.velocity, theta_traj, theta_traj.MakeDerivative(1))

    def sample(self, times) -> tuple[np.ndarray, np.ndarray]:
        """Poses and velocities at ``times``: two arrays of shape ``(len(times), 3)``."""
        times = np.clip(
            np.asarray(times, dtype=float), self.pose.start_time(), self.pose.end_time()
        )
        X = np.array([self.pose_at(t) for t in times])
        V = np.array([self.velocity_at(t) for t in times])
        return X, V

    def path_length(self, samples: int = 2001) -> float:
        """Length of the planar path [m]."""
        X, _ = self.sample(np.linspace(self.pose.start_time(), self.pose.end_time(), samples))
        return float(np.sum(np.linalg.norm(np.diff(X[:, :2], axis=0), axis=1)))

    def mean_speed(self) -> float:
        """Path length over duration [m/s]."""
        return self.path_length() / self.duration


def _rows_with_orientation(points_xy: np.ndarray, orientation: float) -> np.ndarray:
    """3 x K matrix of [x; y; theta] with theta held at ``orientation``."""
    return np.vstack([points_xy.T, np.full(points_xy.shape[0], orientation)])


def bspline_task(points, order: int, duration: float, orientation: float = 0.0) -> Task:
    """Clamped uniform B-spline through the given control points."""
    P = _rows_with_orientation(np.asarray(points, dtype=float), orientation)
    basis = BsplineBasis(order, P.shape[1], KnotVectorType.kClampedUniform, 0.0, duration)
    pose = BsplineTrajectory(basis, [P[:, [i]] for i in range(P.shape[1])])
    return Task(pose=pose, velocity=pose.MakeDerivative(1))


def polynomial_task(
    coefficients_x, coefficients_y, duration: float, orientation: float = 0.0
) -> Task:
    """``x(s) = sum c_k s^k`` (likewise y) with ``s = t / T``, as one polynomial segment.

    Built exactly by Lagrange interpolation at ``degree + 1`` Chebyshev times.
    """
    degree = max(len(coefficients_x), len(coefficients_y), 2) - 1
    s = 0.5 - 0.5 * np.cos(np.pi * np.arange(degree + 1) / degree)
    x = np.polynomial.polynomial.polyval(s, coefficients_x)
    y = np.polynomial.polynomial.polyval(s, coefficients_y)
    samples = _rows_with_orientation(np.stack([x, y], axis=1), orientation)
    pose = PiecewisePolynomial.LagrangeInterpolatingPolynomial(s * duration, samples)
    return Task(pose=pose, velocity=pose.MakeDerivative(1))


def piecewise_linear_task(points, duration: float, orientation: float = 0.0) -> Task:
    """Straight segments between waypoints, traversed at constant speed."""
    points = np.asarray(points, dtype=float)
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    if np.any(lengths <= 0):
        raise ConfigError("task.points", "consecutive waypoints must differ")
    times = duration * np.concatenate([[0.0], np.cumsum(lengths)]) / lengths.sum()
    pose = PiecewisePolynomial.FirstOrderHold(times, _rows_with_orientation(points, orientation))
    return Task(pose=pose, velocity=pose.MakeDerivative(1))


def make_task(config: TaskConfig) -> Task:
    """The :class:`Task` a scenario's ``task`` section describes."""
    if config.kind == "bspline":
        task = bspline_task(config.points, config.order, config.duration, config.orientation)
    elif config.kind == "polynomial":
        task = polynomial_task(
            config.coefficients_x, config.coefficients_y, config.duration, config.orientation
        )
    elif config.kind == "piecewise_linear":
        task = piecewise_linear_task(config.points, config.duration, config.orientation)
    else:
        raise ConfigError("task.kind", f"unknown kind '{config.kind}'")
    X, _ = task.sample(np.linspace(0.0, task.duration, 11))
    if not np.all(np.isfinite(X)):
        raise ConfigError("task", "the trajectory evaluates to NaN or infinity")
    if task.path_length() <= 0:
        raise ConfigError("task.points", "the trajectory has zero length")
    return task
