"""Integrating a received Cartesian (pose) policy locally with NumPy, the way the Rust core does
(``crates/dmp/src/cartesian/``): the position part is a three-DOF discrete DMP
(:class:`dmplab_client.dmp.DiscreteDmp`), the orientation part the unit-quaternion DMP of Ude,
Nemec, Petric and Morimoto (2014) on the same phase, basis and tau::

    tau eta' = alpha_z (beta_z 2 log(g_o * conj(q)) - eta) + f_o(x),    tau q' = 1/2 eta * q

Quaternions are ``[w, x, y, z]`` (scalar first, Hamilton product); angular velocities are in the
world frame; ``log`` is eq (19), ``atan2(|u|, w) u / |u|``, not folded onto the shorter rotation.
``q`` is never updated additively: every integrator advances it by a rotation
``q <- exp(sigma / 2) * q`` with ``sigma`` computed in the chart at the current orientation,
where ``sigma' = dexp_inv(sigma, eta / tau)``: ``"euler"`` (``sigma = dt eta / tau``), ``"rk4"``
(Runge-Kutta-Munthe-Kaas) and ``"abm4"`` (Adams-Bashforth-Moulton with an RK4 start, the past
states re-expressed in the chart at the current orientation), as the Rust stepper.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .dmp import INTEGRATORS, DiscreteDmp

_EXP_SERIES_BELOW = 1e-4
_DEXP_SERIES_BELOW = 0.05


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product ``a * b`` (rotate by ``b``, then by ``a``)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def qconj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def qlog(q: np.ndarray) -> np.ndarray:
    """Eq (19): ``atan2(|u|, w) u / |u|`` (0 at the identity); half the rotation angle."""
    u = q[1:]
    n = math.sqrt(float(u @ u))
    if n == 0.0:
        return np.zeros(3)
    return u * (math.atan2(n, q[0]) / n)


def qexp(r: np.ndarray) -> np.ndarray:
    """Eq (25): ``(cos|r|, sin|r| r / |r|)``, the rotation by ``2 |r|`` about ``r``."""
    t = math.sqrt(float(r @ r))
    if t < _EXP_SERIES_BELOW:
        t2 = t * t
        sinc = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0)
    else:
        sinc = math.sin(t) / t
    return np.array([math.cos(t), sinc * r[0], sinc * r[1], sinc * r[2]])


def from_rotation_vector(r: np.ndarray) -> np.ndarray:
    """The rotation by ``|r|`` about ``r``."""
    return qexp(0.5 * np.asarray(r, dtype=float))


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """Axis times angle in ``[0, pi]``, the same for ``q`` and ``-q``."""
    return 2.0 * qlog(-q if q[0] < 0.0 else q)


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """The rotation angle (rad, in ``[0, pi]``) from ``a`` to ``b``, whatever their sheets."""
    d = qmul(b, qconj(a))
    return 2.0 * math.atan2(math.sqrt(float(d[1:] @ d[1:])), abs(d[0]))


def dexp_inv(sigma: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``omega - 1/2 sigma x omega + c(t) sigma x (sigma x omega)``, ``c = (1 - (t/2) cot(t/2)) / t^2``."""
    t2 = float(sigma @ sigma)
    t = math.sqrt(t2)
    if t < _DEXP_SERIES_BELOW:
        c = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 * (1.0 / 30240.0 + t2 / 1209600.0))
    else:
        h = 0.5 * t
        c = (1.0 - h / math.tan(h)) / t2
    s_w = np.cross(sigma, omega)
    return omega - 0.5 * s_w + c * np.cross(sigma, s_w)


def unit_quaternion(values: Sequence[float], name: str) -> np.ndarray:
    """A unit quaternion ``[w, x, y, z]``: normalized within 1e-6 of unit norm, else an error."""
    q = np.asarray(values, dtype=float).reshape(-1)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise ValueError(f"{name} must be four finite values (w, x, y, z)")
    n = float(np.linalg.norm(q))
    if abs(1.0 - n) >= 1e-6:
        raise ValueError(f"{name} has norm {n}: not a unit quaternion")
    return q / n


@dataclass
class CartesianRollout:
    """``steps + 1`` samples (t = 0 included): positions ``(T, 3)``, velocities ``(T, 3)``,
    orientations ``(T, 4)`` (w x y z) and world-frame angular velocities ``(T, 3)``."""

    times: np.ndarray
    phases: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    orientations: np.ndarray
    angular_velocities: np.ndarray

    def __len__(self) -> int:
        return len(self.times)


class CartesianDmp:
    """A Cartesian DMP: ``position`` (a three-DOF :class:`DiscreteDmp`) and the orientation part
    (``orientation_weights`` ``(3, N)`` on the same basis, ``goal_orientation``,
    ``start_orientation``), one tau."""

    def __init__(self, position: DiscreteDmp, orientation_weights, goal_orientation, start_orientation=None):
        if position.dofs != 3:
            raise ValueError(f"the position part has 3 DOFs, not {position.dofs}")
        self.position = position
        self.weights = np.asarray(orientation_weights, dtype=float).reshape(3, -1)
        if self.weights.shape[1] != position.n_basis or not np.all(np.isfinite(self.weights)):
            raise ValueError(f"orientation weights must be 3 x {position.n_basis} finite values")
        self.goal = unit_quaternion(goal_orientation, "goal_orientation")
        self.start = (
            self.goal.copy()
            if start_orientation is None or len(start_orientation) == 0
            else unit_quaternion(start_orientation, "start_orientation")
        )

    @property
    def tau(self) -> float:
        return self.position.tau

    def forcing(self, x: float) -> np.ndarray:
        """``f_o(x)``, eq (23) with three components."""
        return self.weights @ self.position.basis_row(x)

    def eta_derivative(self, q: np.ndarray, eta: np.ndarray, f: np.ndarray, goal: np.ndarray) -> np.ndarray:
        p = self.position
        e = qlog(qmul(goal, qconj(q)))
        return (p.alpha_z * (p.beta_z * 2.0 * e - eta) + f) / p.tau

    def rollout(
        self,
        dt: float = 0.002,
        duration: Optional[float] = None,
        *,
        steps: Optional[int] = None,
        start_position: Optional[Sequence[float]] = None,
        start_orientation: Optional[Sequence[float]] = None,
        integrator: str = "abm4",
    ) -> CartesianRollout:
        """Integrates ``steps`` steps of ``dt`` (default ``round(tau / dt)``) from rest at the start
        pose (default: the policy's ``y0`` and ``start_orientation``)."""
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError("dt must be positive and finite")
        if steps is None:
            steps = int(round((self.tau if duration is None else duration) / dt))
        pos = self.position.rollout(dt, steps=steps, start=start_position, integrator=integrator)
        q = self.start if start_orientation is None else unit_quaternion(start_orientation, "start_orientation")
        goal = self.goal
        if float(q @ goal) < 0.0:  # the start on the goal's sheet
            q = -q
        tau, ax = self.tau, self.position.alpha_x
        inv_tau = 1.0 / tau
        full, half = math.exp(-ax * dt / tau), math.exp(-ax * 0.5 * dt / tau)
        n = steps + 1
        orientations = np.empty((n, 4))
        omegas = np.empty((n, 3))
        phases = np.empty(n)
        eta = np.zeros(3)
        phase = 1.0
        f = self.forcing(phase)
        eta_dot = self.eta_derivative(q, eta, f, goal)
        past: deque = deque(maxlen=3)  # (q, eta, f), newest last

        def stage(sigma, e, fs):
            qs = qmul(from_rotation_vector(sigma), q)
            return dexp_inv(sigma, e * inv_tau), self.eta_derivative(qs, e, fs, goal)

        def rk4():
            nonlocal q, eta, phase, f
            h = 0.5 * dt
            f_mid, x_end = self.forcing(phase * half), phase * full
            f_end = self.forcing(x_end)
            k1s, k1e = eta * inv_tau, eta_dot
            k2s, k2e = stage(k1s * h, eta + h * k1e, f_mid)
            k3s, k3e = stage(k2s * h, eta + h * k2e, f_mid)
            k4s, k4e = stage(k3s * dt, eta + dt * k3e, f_end)
            s = dt / 6.0
            sigma = s * (k1s + 2.0 * k2s + 2.0 * k3s + k4s)
            deta = s * (k1e + 2.0 * k2e + 2.0 * k3e + k4e)
            q = qmul(from_rotation_vector(sigma), q)
            eta = eta + deta
            phase, f = x_end, f_end

        for j in range(n):
            if j > 0:
                if integrator == "euler":
                    sigma = eta * (dt * inv_tau)
                    q = qmul(from_rotation_vector(sigma), q)
                    eta = eta + dt * eta_dot
                    phase *= full
                    f = self.forcing(phase)
                elif integrator == "rk4":
                    rk4()
                elif len(past) < 3:
                    past.append((q, eta, f))
                    rk4()
                else:
                    x_end = phase * full
                    f_end = self.forcing(x_end)
                    qc = qconj(q)
                    ks = [eta * inv_tau]
                    ke = [eta_dot]
                    for pq, pe, pf in reversed(past):
                        ks.append(dexp_inv(rotation_vector(qmul(pq, qc)), pe * inv_tau))
                        ke.append(self.eta_derivative(pq, pe, pf, goal))
                    s = dt / 24.0
                    sigma_p = s * (55.0 * ks[0] - 59.0 * ks[1] + 37.0 * ks[2] - 9.0 * ks[3])
                    eta_p = eta + s * (55.0 * ke[0] - 59.0 * ke[1] + 37.0 * ke[2] - 9.0 * ke[3])
                    kps, kpe = stage(sigma_p, eta_p, f_end)
                    sigma = s * (9.0 * kps + 19.0 * ks[0] - 5.0 * ks[1] + ks[2])
                    deta = s * (9.0 * kpe + 19.0 * ke[0] - 5.0 * ke[1] + ke[2])
                    past.append((q, eta, f))
                    q = qmul(from_rotation_vector(sigma), q)
                    eta = eta + deta
                    phase, f = x_end, f_end
                eta_dot = self.eta_derivative(q, eta, f, goal)
            orientations[j] = q
            omegas[j] = eta * inv_tau
            phases[j] = phase
        return CartesianRollout(pos.times, phases, pos.positions, pos.velocities, orientations, omegas)


def from_cartesian_policy(policy) -> CartesianDmp:
    """The NumPy Cartesian DMP of a received policy of kind ``MOVEMENT_KIND_CARTESIAN``."""
    n = len(policy.centers)
    if len(policy.goal) != 3 or len(policy.weights) != 3 * n:
        raise ValueError(f"a Cartesian policy has 3 x {n} position weights and a goal of 3 values")
    position = DiscreteDmp(
        np.asarray(policy.weights, dtype=float).reshape(3, n),
        policy.centers,
        policy.widths,
        policy.goal,
        policy.tau,
        policy.gains,
        policy.y0,
    )
    return CartesianDmp(
        position,
        np.asarray(policy.orientation_weights, dtype=float).reshape(3, n),
        policy.goal_orientation,
        policy.start_orientation,
    )
