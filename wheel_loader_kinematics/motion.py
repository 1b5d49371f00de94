"""
Input motions: the paper's case-study profiles and trajectory sampling.

:func:`li2015_case` is the case study of Li, Liu & Frimpong (2015), Fig. 8,
exactly as printed: from rest, the lift-arm angular acceleration falls
linearly from 0.077 rad/s^2 at t = 0 to -0.078 rad/s^2 at t = 9 s and is 0
afterwards; the bucket angular acceleration (relative to the lift arm) is 0
until 9 s, then falls linearly from 0.13 rad/s^2 to -0.13 rad/s^2 at 18 s.
Positions and velocities are its exact integrals (piecewise polynomials).

:class:`TrajectorySampler` samples a sequence of timed waypoints with
continuous position and velocity, the way ``joint_trajectory_controller``
does: quintic segments where accelerations are given, cubic Hermite where
velocities are given, and a C2 cubic spline through the positions otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

__all__ = ['CaseProfile', 'LI2015_CASE', 'li2015_case', 'Motion', 'TrajectorySampler']


@dataclass(frozen=True)
class Motion:
    """Positions, velocities and accelerations of two joints at sample times."""

    t: np.ndarray
    q1: np.ndarray
    q1_dot: np.ndarray
    q1_ddot: np.ndarray
    q2: np.ndarray
    q2_dot: np.ndarray
    q2_ddot: np.ndarray


@dataclass(frozen=True)
class CaseProfile:
    """Piecewise-linear angular accelerations of the case study (rad/s^2, s)."""

    lift_start: float = 0.077
    lift_end: float = -0.078
    lift_duration: float = 9.0
    bucket_start_time: float = 9.0
    bucket_start: float = 0.13
    bucket_end: float = -0.13
    bucket_end_time: float = 18.0
    duration: float = 18.0


LI2015_CASE = CaseProfile()


def _ramp(t: np.ndarray, t0: float, t1: float, a0: float, a1: float,
          q0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Integrate an acceleration ramp a0 -> a1 over [t0, t1], 0 outside, from rest.

    Returns position, velocity, acceleration; after t1 the joint coasts at
    its final velocity.
    """
    slope = (a1 - a0) / (t1 - t0)
    s = np.clip(t - t0, 0.0, t1 - t0)
    after = np.maximum(t - t1, 0.0)
    acc = np.where((t >= t0) & (t < t1), a0 + slope * s, 0.0)
    vel = a0 * s + slope * s * s / 2.0
    pos = q0 + a0 * s * s / 2.0 + slope * s ** 3 / 6.0 + vel * after
    return pos, vel, acc


def li2015_case(t: Any, theta2_0: float, theta14_0: float,
                profile: CaseProfile = LI2015_CASE) -> Motion:
    """
    Return the case-study motion at times ``t``: q1 = th2, q2 = th14.

    ``theta2_0`` and ``theta14_0`` are the angles at t = 0 (the initial
    configuration).  Note: as printed, the lift ramp does not integrate to
    zero velocity (0.077 vs -0.078 rad/s^2), so the lift arm coasts at
    -4.5e-3 rad/s after 9 s; this is kept, not tuned away.
    """
    t = np.asarray(t, dtype=float)
    q1, q1_dot, q1_ddot = _ramp(t, 0.0, profile.lift_duration, profile.lift_start,
                                profile.lift_end, theta2_0)
    q2, q2_dot, q2_ddot = _ramp(t, profile.bucket_start_time, profile.bucket_end_time,
                                profile.bucket_start, profile.bucket_end, theta14_0)
    return Motion(t, q1, q1_dot, q1_ddot, q2, q2_dot, q2_ddot)


class TrajectorySampler:
    """
    Sample timed waypoints of several joints with continuous position and velocity.

    ``times`` (s, strictly increasing, shape (n,)), ``positions`` (n, k),
    optional ``velocities`` and ``accelerations`` (n, k).  Before the first
    waypoint the first is held, after the last the last, at rest (the caller
    prepends the current state as a first waypoint to start from it).
    """

    def __init__(self, times: Any, positions: Any, velocities: Any = None,
                 accelerations: Any = None) -> None:
        """Validate the waypoints and prepare the segments."""
        t = np.asarray(times, dtype=float)
        q = np.asarray(positions, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise ValueError('a trajectory needs at least one point')
        if q.ndim != 2 or q.shape[0] != t.size:
            raise ValueError('positions must have one row per point')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise ValueError('trajectory times and positions must be finite')
        if np.any(np.diff(t) <= 0.0):
            raise ValueError('trajectory times must be strictly increasing')
        v = None if velocities is None else np.asarray(velocities, dtype=float)
        a = None if accelerations is None else np.asarray(accelerations, dtype=float)
        for name, array in (('velocities', v), ('accelerations', a)):
            if array is not None:
                if array.shape != q.shape:
                    raise ValueError(f'{name} must have the shape of positions')
                if not np.all(np.isfinite(array)):
                    raise ValueError(f'trajectory {name} must be finite')
        if a is not None and v is None:
            raise ValueError('accelerations need velocities')
        self.times, self.positions = t, q
        self._velocities, self._accelerations = v, a
        self._spline = None
        if v is None and t.size >= 2:
            self._spline = CubicSpline(t, q, axis=0, bc_type='clamped')

    @property
    def duration(self) -> float:
        """Time of the last waypoint relative to the first (s)."""
        return float(self.times[-1] - self.times[0])

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration of every joint at time ``t``."""
        times, q = self.times, self.positions
        k = q.shape[1]
        if t <= times[0]:
            return q[0].copy(), np.zeros(k), np.zeros(k)
        if t >= times[-1]:
            return q[-1].copy(), np.zeros(k), np.zeros(k)
        if self._spline is not None:
            return self._spline(t), self._spline(t, 1), self._spline(t, 2)
        i = int(np.searchsorted(times, t, side='right')) - 1
        h = times[i + 1] - times[i]
        s = (t - times[i]) / h
        v = self._velocities
        a = self._accelerations
        a0 = np.zeros(k) if a is None else a[i] * h * h
        a1 = np.zeros(k) if a is None else a[i + 1] * h * h
        return _quintic(s, h, q[i], v[i] * h, a0, q[i + 1], v[i + 1] * h, a1,
                        cubic=a is None)


def _quintic(s: float, h: float, p0: np.ndarray, v0: np.ndarray, a0: np.ndarray,
             p1: np.ndarray, v1: np.ndarray, a1: np.ndarray,
             cubic: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Hermite segment on s in [0, 1] with scaled end velocities/accelerations.

    Cubic (position and velocity matched) or quintic (also acceleration).
    Returns position, and velocity and acceleration in real time.
    """
    if cubic:
        c0, c1 = p0, v0
        c2 = 3.0 * (p1 - p0) - 2.0 * v0 - v1
        c3 = 2.0 * (p0 - p1) + v0 + v1
        coeffs = [c0, c1, c2, c3]
    else:
        c0, c1, c2 = p0, v0, a0 / 2.0
        d = p1 - (c0 + c1 + c2)
        e = v1 - (c1 + 2.0 * c2)
        f = a1 - 2.0 * c2
        c3 = 10.0 * d - 4.0 * e + f / 2.0
        c4 = -15.0 * d + 7.0 * e - f
        c5 = 6.0 * d - 3.0 * e + f / 2.0
        coeffs = [c0, c1, c2, c3, c4, c5]
    pos = np.zeros_like(p0)
    vel = np.zeros_like(p0)
    acc = np.zeros_like(p0)
    for n, c in enumerate(coeffs):
        pos = pos + c * s ** n
        if n >= 1:
            vel = vel + n * c * s ** (n - 1)
        if n >= 2:
            acc = acc + n * (n - 1) * c * s ** (n - 2)
    return pos, vel / h, acc / (h * h)
