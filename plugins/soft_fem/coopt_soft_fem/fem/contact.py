"""Penalty floor contact with regularised Coulomb friction, built for implicit integration.

Normal: ``f_n = k * max(0, -gap)`` plus damping ``-c_n v_z`` while in contact. Friction follows the
smooth law ``f_t = -mu f_n v_t / sqrt(|v_t|^2 + eps^2)``, treated implicitly at the end-of-step
velocity, with the coupled system's own response: see :func:`friction_schedule`. A node whose
end-of-step slip is << eps sticks; a sliding node feels ``mu f_n``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactParams:
    """Floor contact parameters (units mm, kg, s).

    Attributes:
        stiffness: Normal penalty per node (mN/mm).
        damping: Normal damping per node in contact (mN s/mm).
        friction: Coulomb coefficient mu.
        slip_velocity: Regularisation velocity eps (mm/s) below which a node sticks.
        floor_z: Height of the floor plane.
        iterations: Fixed-point refinements of the friction coefficients after the predictor.
    """

    stiffness: float = 2000.0
    damping: float = 5.0
    friction: float = 1.2
    slip_velocity: float = 0.1
    floor_z: float = 0.0
    iterations: int = 0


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
    free = np.maximum(np.asarray(free_speed, dtype=float), 0.0)
    k = beta * params.friction * fn
    eps2 = params.slip_velocity**2
    tol = 1e-13 * (free + params.slip_velocity)
    # fmax: the viscous value is 0/0 only for eps = 0 and f_n = 0, where the slip value is exact
    u = np.fmax(free - k, free * params.slip_velocity / (params.slip_velocity + k))
    k_eps2 = k * eps2
    for _ in range(60):
        s2 = u * u + eps2
        s = np.sqrt(s2)
        step = (free - u - k * u / s) / (1.0 + k_eps2 / (s2 * s))
        u = np.minimum(u + step, free)
        if not (step > tol).any():
            break
    return u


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
    u1 = solve(probe)
    ratio = free_speed / np.maximum(u1, 1e-12)
    beta = np.where(probe > 0, np.maximum(ratio - 1.0, 0.0) / np.maximum(probe, 1e-300), 0.0)
    u = implicit_slip_speed(free_speed, beta, fn, params)
    coef = params.friction * fn / np.sqrt(u * u + eps * eps)
    for _ in range(params.iterations):
        coef = params.friction * fn / np.sqrt(solve(coef) ** 2 + eps * eps)
    return coef
