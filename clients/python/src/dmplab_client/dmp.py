"""Integrating a received DMP locally with NumPy, the same way the Rust core does
(``crates/dmp/src/primitive/{dmp,basis,phase}.rs``, ``crates/dmp/src/motion/integrate/``),
so a Python user can plot what a robot will execute.

Transformation system (eqs 25-26; periodic eqs 28-29 with ``tau = 1/Omega``)::

    tau z' = alpha_z (beta_z (g - y) - z) + f(phase),    tau y' = z

Discrete (eqs 23-24): ``tau x' = -alpha_x x``, integrated in closed form
``x(t) = exp(-alpha_x t / tau)``, and the forcing term (without footnote 3's ``(g - y0)``
factor, as in the paper and the Rust core)::

    f(x) = x * sum_i w_i Psi_i(x) / sum_i Psi_i(x),    Psi_i(x) = exp(-h_i (x - c_i)^2)

The normalisation is computed relative to the largest activation (log-sum-exp), so it never
becomes 0/0 when every Gaussian underflows after ``t = tau``.

Periodic (eqs 27, 30): ``phi(t) = phi0 + Omega t`` (wrapped to [0, 2 pi)) and
``f(phi) = r sum_i w_i Gamma_i / sum_i Gamma_i``, ``Gamma_i = exp(h_i (cos(phi - c_i) - 1))``.

Integrators (fixed step): ``"euler"``, ``"rk4"`` (classical Runge-Kutta; the forcing term of each
stage is evaluated at the phase of that stage's own time) and ``"abm4"`` (4th-order
Adams-Bashforth-Moulton predictor-corrector with an RK4 start, what the robot agents use).
The state is ``(y, z)`` with ``z = tau * y'``; a rollout starts from ``start`` (default: the
policy's ``y0``) with velocity ``start_velocity`` (default 0).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from .enums import MovementKind

TWO_PI = 2.0 * math.pi

INTEGRATORS = ("euler", "rk4", "abm4")


@dataclass
class Rollout:
    """A rollout: ``steps + 1`` samples (t = 0 included). Arrays are ``(T,)`` or ``(T, D)``."""

    times: np.ndarray
    phases: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray

    def __len__(self) -> int:
        return len(self.times)

    @property
    def final_position(self) -> np.ndarray:
        return self.positions[-1]


def wrap_angle(phi: float) -> float:
    """Wraps an angle into [0, 2 pi)."""
    w = math.fmod(phi, TWO_PI)
    if w < 0.0:
        w += TWO_PI
    return 0.0 if w >= TWO_PI else w


def _gains(gains) -> tuple:
    if gains is None:
        return (12.0, 3.0, 2.0)
    if hasattr(gains, "alpha_z"):
        return (float(gains.alpha_z), float(gains.beta_z), float(gains.alpha_x))
    a, b, c = gains
    return (float(a), float(b), float(c))


class _Primitive:
    """What the integrators need: gains, goal, tau, phase(t) and forcing(phase)."""

    alpha_z: float
    beta_z: float
    alpha_x: float
    goal: np.ndarray
    tau: float
    weights: np.ndarray  # (D, N)

    @property
    def dofs(self) -> int:
        return self.weights.shape[0]

    @property
    def n_basis(self) -> int:
        return self.weights.shape[1]

    def _set_basis(self, weights, centers, widths, goal, gains) -> None:
        """The fields both kinds share: gains (default 12, 3, 2), ``(D, N)`` weights, centres,
        widths and goal as float arrays."""
        self.alpha_z, self.beta_z, self.alpha_x = _gains(gains)
        self.weights = np.atleast_2d(np.asarray(weights, dtype=float))
        self.centers = np.asarray(centers, dtype=float).reshape(-1)
        self.widths = np.asarray(widths, dtype=float).reshape(-1)
        self.goal = np.asarray(goal, dtype=float).reshape(-1)

    def phase(self, t: float) -> float:
        raise NotImplementedError

    def basis_row(self, phase: float) -> np.ndarray:
        raise NotImplementedError

    def forcing(self, phase: float) -> np.ndarray:
        """The forcing term of every DOF at ``phase``, shape ``(D,)``."""
        return self.weights @ self.basis_row(phase)

    def default_start(self) -> np.ndarray:
        return np.array(self.goal, dtype=float)

    def default_duration(self) -> float:
        raise NotImplementedError

    def rollout(
        self,
        dt: float = 0.001,
        duration: Optional[float] = None,
        *,
        steps: Optional[int] = None,
        start: Optional[Sequence[float]] = None,
        start_velocity: Optional[Sequence[float]] = None,
        integrator: str = "rk4",
        goal: Optional[Sequence[float]] = None,
    ) -> Rollout:
        """Integrates ``steps`` steps of ``dt`` (or ``round(duration / dt)``; the default
        duration is tau for a discrete DMP, one period for a periodic one) from ``start``.
        ``goal`` replaces the policy's goal (e.g. one computed with ``GoalModel.goal``)."""
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError("dt must be positive and finite")
        if steps is None:
            steps = int(round((self.default_duration() if duration is None else duration) / dt))
        d = self.dofs
        y = np.array(self.default_start() if start is None else start, dtype=float).reshape(-1)
        v = np.zeros(d) if start_velocity is None else np.array(start_velocity, dtype=float).reshape(-1)
        g = np.array(self.goal if goal is None else goal, dtype=float).reshape(-1)
        if y.shape != (d,) or v.shape != (d,) or g.shape != (d,):
            raise ValueError(f"start, start_velocity and goal must have {d} values")
        a, b, tau = self.alpha_z, self.beta_z, self.tau
        inv_tau = 1.0 / tau

        def deriv(y, z, f):
            return z * inv_tau, (a * (b * (g - y) - z) + f) * inv_tau

        n = steps + 1
        times = np.empty(n)
        phases = np.empty(n)
        pos = np.empty((n, d))
        vel = np.empty((n, d))
        acc = np.empty((n, d))
        z = v * tau
        phase = self.phase(0.0)
        f = self.forcing(phase)
        past = deque(maxlen=3)  # (y, z, f), newest last

        def record(j, t):
            times[j] = t
            phases[j] = phase
            pos[j] = y
            vel[j] = z / tau
            acc[j] = (a * (b * (g - y) - z) + f) / (tau * tau)

        record(0, 0.0)
        for j in range(1, n):
            t = (j - 1) * dt
            if integrator == "euler":
                dy, dz = deriv(y, z, f)
                y = y + dt * dy
                z = z + dt * dz
                phase = self.phase(t + dt)
                f = self.forcing(phase)
            elif integrator == "rk4" or len(past) < 3:
                if integrator == "abm4":
                    past.append((y, z, f))
                f_mid = self.forcing(self.phase(t + 0.5 * dt))
                phase = self.phase(t + dt)
                f_next = self.forcing(phase)
                k1 = deriv(y, z, f)
                k2 = deriv(y + 0.5 * dt * k1[0], z + 0.5 * dt * k1[1], f_mid)
                k3 = deriv(y + 0.5 * dt * k2[0], z + 0.5 * dt * k2[1], f_mid)
                k4 = deriv(y + dt * k3[0], z + dt * k3[1], f_next)
                s = dt / 6.0
                y = y + s * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
                z = z + s * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
                f = f_next
            else:  # abm4 once three past states are known
                k0 = deriv(y, z, f)
                k1, k2, k3 = (deriv(*past[-1]), deriv(*past[-2]), deriv(*past[-3]))
                phase = self.phase(t + dt)
                f_next = self.forcing(phase)
                s = dt / 24.0
                uy = y + s * (55.0 * k0[0] - 59.0 * k1[0] + 37.0 * k2[0] - 9.0 * k3[0])
                uz = z + s * (55.0 * k0[1] - 59.0 * k1[1] + 37.0 * k2[1] - 9.0 * k3[1])
                kp = deriv(uy, uz, f_next)
                past.append((y, z, f))
                y = y + s * (9.0 * kp[0] + 19.0 * k0[0] - 5.0 * k1[0] + k2[0])
                z = z + s * (9.0 * kp[1] + 19.0 * k0[1] - 5.0 * k1[1] + k2[1])
                f = f_next
            record(j, j * dt)
        return Rollout(times, phases, pos, vel, acc)


class DiscreteDmp(_Primitive):
    """A discrete DMP (eqs 23-26). ``weights`` has shape ``(D, N)``."""

    def __init__(self, weights, centers, widths, goal, tau: float, gains=None, y0=None):
        self._set_basis(weights, centers, widths, goal, gains)
        self.tau = float(tau)
        self.y0 = self.goal.copy() if y0 is None or len(y0) == 0 else np.asarray(y0, dtype=float).reshape(-1)
        _check(self)

    def phase(self, t: float) -> float:
        """x(t) = exp(-alpha_x t / tau) (eq 24 in closed form)."""
        return math.exp(-self.alpha_x * t / self.tau)

    def basis_row(self, x: float) -> np.ndarray:
        """``x Psi_i(x) / sum_j Psi_j(x)`` for every i (eq 6), normalised stably."""
        e = self.widths * (x - self.centers) ** 2
        r = np.exp(e.min() - e)
        return r * (x / r.sum())

    def default_start(self) -> np.ndarray:
        return self.y0.copy()

    def default_duration(self) -> float:
        return self.tau


class PeriodicDmp(_Primitive):
    """A periodic DMP (eqs 27-30) with frequency ``omega`` (rad/s)."""

    def __init__(self, weights, centers, widths, goal, omega: float, phi0: float = 0.0, amplitude: float = 1.0, gains=None):
        self._set_basis(weights, centers, widths, goal, gains)
        self.omega = float(omega)
        self.tau = 1.0 / self.omega
        self.phi0 = wrap_angle(float(phi0))
        self.amplitude = float(amplitude)
        _check(self)

    def phase(self, t: float) -> float:
        """phi(t) = phi0 + Omega t, wrapped to [0, 2 pi) (eq 30)."""
        return wrap_angle(self.phi0 + t / self.tau)

    def basis_row(self, phi: float) -> np.ndarray:
        """``r Gamma_i(phi) / sum_j Gamma_j(phi)`` for every i (eq 7)."""
        e = self.widths * (np.cos(phi - self.centers) - 1.0)
        r = np.exp(e - e.max())
        return r * (self.amplitude / r.sum())

    def default_duration(self) -> float:
        return TWO_PI * self.tau


def _check(p: _Primitive) -> None:
    n = p.centers.shape[0]
    if n == 0 or p.widths.shape[0] != n or p.weights.shape[1] != n:
        raise ValueError(f"{p.weights.shape[1]} weights per DOF, {n} centres and {p.widths.shape[0]} widths do not match")
    if p.goal.shape[0] != p.weights.shape[0]:
        raise ValueError(f"{p.goal.shape[0]} goal values for {p.weights.shape[0]} DOFs")
    if not (math.isfinite(p.tau) and p.tau > 0.0):
        raise ValueError("tau (or 1/omega) must be positive and finite")
    for name in ("weights", "centers", "widths", "goal"):
        if not np.all(np.isfinite(getattr(p, name))):
            raise ValueError(f"{name} must be finite")


def from_policy(policy):
    """The NumPy DMP of a received :class:`dmplab_client.messages.Policy` (any object with its
    fields: this module does not depend on the messages): a :class:`DiscreteDmp`, a
    :class:`PeriodicDmp`, or for a Cartesian policy a :class:`dmplab_client.cartesian.CartesianDmp`."""
    n = len(policy.centers)
    d = len(policy.goal)
    if n == 0 or len(policy.weights) != n * d:
        raise ValueError(f"{len(policy.weights)} weights do not match {n} basis functions x {d} DOFs")
    w = np.asarray(policy.weights, dtype=float).reshape(d, n)  # DOF-major on the wire
    if policy.kind == MovementKind.DISCRETE.value:
        return DiscreteDmp(w, policy.centers, policy.widths, policy.goal, policy.tau, policy.gains, policy.y0)
    if policy.kind == MovementKind.PERIODIC.value:
        return PeriodicDmp(w, policy.centers, policy.widths, policy.goal, policy.omega, policy.phi0, policy.amplitude, policy.gains)
    if policy.kind == MovementKind.CARTESIAN.value:
        from .cartesian import from_cartesian_policy

        return from_cartesian_policy(policy)
    raise ValueError(f"the policy's movement kind is not given ({policy.kind})")
