"""Penalty floor contact with regularised Coulomb friction, built for implicit integration.

Normal: ``f_n = k * max(0, -gap)`` plus damping ``-c_n v_z`` while in contact. Friction follows the
smooth law ``f_t = -mu f_n v_t / sqrt(|v_t|^2 + eps^2)``, treated implicitly at the end-of-step
velocity, with the coupled system's own response: :func:`newton_friction` solves the coupled law
(default), :func:`friction_schedule` approximates it with three solves. A node whose
end-of-step slip is << eps sticks; a sliding node feels ``mu f_n``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from coopt_core.errors import ConfigError

FRICTION_SOLVERS = ("schedule", "newton")


@dataclass(frozen=True)
class ContactParams:
    """Floor contact parameters (units mm, kg, s).

    Attributes:
        stiffness: Normal penalty per node (mN/mm).
        damping: Normal damping per node in contact (mN s/mm).
        friction: Coulomb coefficient mu.
        slip_velocity: Regularisation velocity eps (mm/s) below which a node sticks.
        floor_z: Height of the floor plane.
        iterations: Fixed-point refinements of the friction coefficients after the predictor
            (``solver="schedule"`` only).
        solver: ``"newton"`` (default: the schedule's step refined by Newton's method on the coupled
            law until it holds to ``tolerance``, :func:`newton_friction`; ~8 linear solves a step) or
            ``"schedule"`` (one probing solve, then the coefficients of :func:`friction_schedule`: three
            linear solves a step, the regularised law met only approximately — it leaves 20-130% of
            the Coulomb force unmet on a loaded leg — kept for speed and for earlier results).
        tolerance: ``solver="newton"``: largest friction-force residual left, as a fraction of the
            total Coulomb force ``sum(mu f_n)`` of the touching nodes.
        max_newton: ``solver="newton"``: most Newton iterations a step.
    """

    stiffness: float = 2000.0
    damping: float = 5.0
    friction: float = 1.2
    slip_velocity: float = 0.1
    floor_z: float = 0.0
    iterations: int = 0
    solver: str = "newton"
    tolerance: float = 1e-6
    max_newton: int = 30

    def __post_init__(self) -> None:
        if self.solver not in FRICTION_SOLVERS:
            raise ConfigError(f"Unknown friction solver {self.solver!r}; valid options: {', '.join(FRICTION_SOLVERS)}.")


@dataclass
class NormalContact:
    """Normal contact terms of nodes.

    Attributes:
        force_z: Normal force ``(n,)`` (penalty + damping).
        kz: Normal stiffness ``(n,)`` (0 where not in contact).
        cz: Normal damping ``(n,)``.
        fn: Penalty normal force ``(n,)`` used by friction.
        active: Nodes in contact.
    """

    force_z: np.ndarray
    kz: np.ndarray
    cz: np.ndarray
    fn: np.ndarray
    active: np.ndarray


def normal_contact(x: np.ndarray, v: np.ndarray, params: ContactParams) -> NormalContact:
    """Penalty normal forces at positions ``x`` and velocities ``v`` ``(n, 3)``."""
    gap = x[:, 2] - params.floor_z
    active = gap < 0
    kz = np.where(active, params.stiffness, 0.0)
    cz = np.where(active, params.damping, 0.0)
    fn = np.where(active, -params.stiffness * gap, 0.0)
    return NormalContact(fn - cz * v[:, 2], kz, cz, fn, active)


def friction_coefficient(vt: np.ndarray, fn: np.ndarray, params: ContactParams) -> np.ndarray:
    """Viscous coefficient ``g`` of the regularised law ``f_t = -g v_t``, ``g = mu f_n / sqrt(|v_t|^2 + eps^2)``."""
    s = np.sqrt(np.einsum("ni,ni->n", vt, vt) + params.slip_velocity**2)
    return params.friction * fn / s


def implicit_slip_speed(free_speed: np.ndarray, beta: np.ndarray, fn: np.ndarray, params: ContactParams) -> np.ndarray:
    """End-of-step slip speed ``u`` of a point mass under the regularised law, solved exactly.

    Solves ``u + beta * mu * f_n * u / sqrt(u^2 + eps^2) = free_speed`` (``beta = h / m``). The left
    side ``g`` is increasing and concave in ``u >= 0``, so Newton's method started left of the root
    climbs monotonically to it without overshoot; it starts at the larger of the pure-slip value
    ``free_speed - beta mu f_n`` and the viscous-stick value ``free_speed / (1 + beta mu f_n / eps)``
    (``g`` is at most the free speed at both; the latter is the first Newton step from 0) and stops
    at round-off. ``u`` is ~0 (stick) when the free speed is below ``beta mu f_n``, and
    ``free_speed - beta mu f_n`` when the node slides.
    """
    free = np.ascontiguousarray(free_speed, dtype=float).ravel()
    k = np.ascontiguousarray(np.broadcast_to(beta * params.friction * fn, free.shape), dtype=float)
    return _slip_speed(free, k, params.slip_velocity, params.slip_velocity**2).reshape(np.shape(free_speed))


@numba.njit(cache=True, error_model="numpy")
def _maximum(a: float, b: float) -> float:
    """``np.maximum`` of two floats (NaN if either is NaN)."""
    return a if a >= b or a != a else b


@numba.njit(cache=True, error_model="numpy")
def _minimum(a: float, b: float) -> float:
    """``np.minimum`` of two floats (NaN if either is NaN)."""
    return a if a <= b or a != a else b


@numba.njit(cache=True, error_model="numpy")
def _slip_speed(free_speed: np.ndarray, k: np.ndarray, eps: float, eps2: float) -> np.ndarray:
    """Newton passes of :func:`implicit_slip_speed` over all nodes (``k = beta mu f_n``), compiled.

    Every pass updates every node, until no node's step exceeds ``1e-13 (free + eps)`` (the same
    arithmetic, NaN handling included, as the elementwise numpy form).
    """
    n = free_speed.size
    free, u, tol, k_eps2 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        f = _maximum(free_speed[i], 0.0)
        free[i] = f
        tol[i] = 1e-13 * (f + eps)
        slide, stick = f - k[i], f * eps / (eps + k[i])
        # fmax: the viscous value is 0/0 only for eps = 0 and f_n = 0, where the slip value is exact
        u[i] = slide if slide >= stick or stick != stick else stick
        k_eps2[i] = k[i] * eps2
    for _ in range(60):
        moving = False
        for i in range(n):
            s2 = u[i] * u[i] + eps2
            s = np.sqrt(s2)
            step = (free[i] - u[i] - k[i] * u[i] / s) / (1.0 + k_eps2[i] / (s2 * s))
            u[i] = _minimum(u[i] + step, free[i])
            moving |= step > tol[i]
        if not moving:
            break
    return u


@numba.njit(cache=True, error_model="numpy")
def _schedule_coef(free_speed: np.ndarray, u1: np.ndarray, probe: np.ndarray, fn: np.ndarray, mu: float,
                   eps: float, eps2: float) -> np.ndarray:
    """Coefficients of :func:`friction_schedule` from the probing solve's slip speeds ``u1``, compiled."""
    n = free_speed.size
    k = np.empty(n)
    for i in range(n):
        ratio = free_speed[i] / _maximum(u1[i], 1e-12)
        beta = _maximum(ratio - 1.0, 0.0) / _maximum(probe[i], 1e-300) if probe[i] > 0 else 0.0
        k[i] = beta * mu * fn[i]
    u = _slip_speed(free_speed, k, eps, eps2)
    return mu * fn / np.sqrt(u * u + eps * eps)


def friction_schedule(solve, free_speed: np.ndarray, fn: np.ndarray, dt: float, params: ContactParams):
    """Implicit friction coefficients of active contact nodes, consistent with the coupled step.

    ``solve(coef)`` must return the end-of-step slip speeds of the active nodes when each has the
    viscous friction coefficient ``coef`` (all solved together). Each node's response is modelled as
    ``u = v_free / (1 + beta c)``; ``beta`` (its effective step compliance, which includes the mass
    it drags through the elastic body) comes from one probing solve, and the regularised law is then
    solved exactly for that model (:func:`implicit_slip_speed`). ``params.iterations`` fixed-point
    passes may follow.

    Args:
        solve: Callable ``coef -> slip speeds``.
        free_speed: Slip speeds of the step solved without friction.
        fn: Normal forces.
        dt: Time step (unused by the model, kept for the error message).
        params: Contact parameters.

    Returns:
        The coefficients to use in the final solve.
    """
    eps = params.slip_velocity
    probe = params.friction * fn / np.sqrt(free_speed**2 + eps**2)
    u1 = np.ascontiguousarray(solve(probe), dtype=float)
    free, fn = np.ascontiguousarray(free_speed, dtype=float), np.ascontiguousarray(fn, dtype=float)
    coef = _schedule_coef(free, u1, probe, fn, params.friction, eps, eps**2)
    for _ in range(params.iterations):
        coef = params.friction * fn / np.sqrt(solve(coef) ** 2 + eps * eps)
    return coef


def regularised_friction(u: np.ndarray, fn: np.ndarray, params: ContactParams) -> tuple[np.ndarray, np.ndarray]:
    """Friction force on the body and its slip-velocity tangent at end-of-step slips ``u (k, 2)``.

    The force ``f = -mu f_n u / s`` (``s = sqrt(|u|^2 + eps^2)``) is returned with the sign of a
    resistance, ``F = mu f_n u / s``, and ``H = dF/du = mu f_n (I / s - u u^T / s^3)`` (symmetric,
    positive semi-definite: ``F`` is the gradient of the convex ``mu f_n (s - eps)``).

    Returns:
        ``(F (k, 2), H (k, 2, 2))``.
    """
    s = np.sqrt(np.einsum("ki,ki->k", u, u) + params.slip_velocity**2)
    g = params.friction * fn / s
    hess = g[:, None, None] * (np.eye(2) - u[:, :, None] * u[:, None, :] / (s * s)[:, None, None])
    return g[:, None] * u, hess


def newton_friction(solve, coef: np.ndarray, fn: np.ndarray, params: ContactParams) -> tuple[np.ndarray, int, float]:
    """A step whose end-of-step slips meet the regularised friction law of the touching nodes.

    ``solve(H, f0)`` must solve the step with the friction resistance linearised as ``f0 + H u``
    (``H (k, 2, 2)``, ``f0 (k, 2)``; the viscous law of :func:`friction_schedule` is ``H = c I``,
    ``f0 = 0``) and return ``(u (k, 2), x)``: the end-of-step slips and the step's solution as a flat
    array (both linear in the right-hand side). Starting from the viscous step with coefficients
    ``coef``, Newton's method on the coupled system ``A dv = b - h P^T F(u)`` takes the linearisation
    at the latest slips; a backtracking line search on the residual's L1 norm (a Newton direction
    descends it) keeps every iterate better than the last. The residual of a point between two
    solutions needs no solve: both solve their own linear systems exactly, so their combination leaves
    ``h P^T`` (the true force minus the combined linear ones).

    Returns:
        ``(x, iterations, residual)``: the solution, Newton iterations used, and the residual left as a
        fraction of ``sum(mu f_n)`` (at most ``params.tolerance`` unless ``params.max_newton`` ran out).
    """
    scale = max(float(np.sum(params.friction * fn)), 1e-300)
    hess = coef[:, None, None] * np.eye(2)
    f0 = np.zeros((coef.size, 2))
    u, x = solve(hess, f0)
    lin = np.einsum("kij,kj->ki", hess, u)  # the linear force this solution balances
    force, hess = regularised_friction(u, fn, params)
    merit = float(np.abs(force - lin).sum()) / scale
    it = 0
    while merit > params.tolerance and it < params.max_newton:
        it += 1
        u_new, x_new = solve(hess, force - np.einsum("kij,kj->ki", hess, u))
        lin_new = force + np.einsum("kij,kj->ki", hess, u_new - u)
        t = 1.0
        while True:
            u_t = u + t * (u_new - u)
            f_t, h_t = regularised_friction(u_t, fn, params)
            res_t = f_t - (lin + t * (lin_new - lin))
            merit_t = float(np.abs(res_t).sum()) / scale
            if merit_t < merit or t < 1e-3:
                break
            t *= 0.5
        if merit_t >= merit:  # no decrease along the Newton direction: keep the best iterate
            break
        u, x, lin, force, hess, merit = u_t, x + t * (x_new - x), lin + t * (lin_new - lin), f_t, h_t, merit_t
    return x, it, merit
