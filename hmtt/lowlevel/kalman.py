"""Kalman filter of the low-level trackers (§5.4.1, Appendix D).

State ``x = (x, ẋ, y, ẏ, h, ḣ, w, ẇ, θ)``, observation ``z = (x, y, h, w, θ)``. Each
(value, rate) pair follows a constant-speed model with white acceleration noise (eqs.
5.15–5.25); θ has no speed, its noise is a random walk; position and size are
independent, so the matrices are block diagonal.

The maths is in free functions (``predict``, ``update``, ``innovation``,
``mahalanobis2``) that take and return arrays, with :class:`KalmanFilter` a thin class over
them (filterpy style).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from hmtt.lowlevel.config import LowLevelConfig

__all__ = ["StateSpaceModel", "block_matrices", "model_matrices", "predict", "update",
           "innovation", "mahalanobis2", "asymptotic_innovation_covariance",
           "asymptotic_uncertainty", "KalmanFilter", "STATE_DIM", "OBS_DIM", "OBSERVED"]

STATE_DIM = 9
OBS_DIM = 5
OBSERVED = (0, 2, 4, 6, 8)  # state indices of x, y, h, w, θ


def block_matrices(dt: float, accel_std: float, obs_std: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One (value, rate) block of the model: ``A_1, C_1, Q_1, R_1`` (eqs. 5.18–5.25).

    ``A_1 = [[1, Δ], [0, 1]]``, ``C_1 = [1, 0]``, ``G_1 = [Δ²/2, Δ]ᵀ``,
    ``Q_1 = σ_a² G_1 G_1ᵀ = σ_a² [[Δ⁴/4, Δ³/2], [Δ³/2, Δ²]]``, ``R_1 = σ_v²``.
    """
    a1 = np.array([[1.0, dt], [0.0, 1.0]])  # eq. 5.18
    c1 = np.array([[1.0, 0.0]])  # eq. 5.19
    g1 = np.array([[dt * dt / 2.0], [dt]])  # eq. 5.21
    q1 = accel_std ** 2 * (g1 @ g1.T)  # eqs. 5.22–5.24
    r1 = np.array([[obs_std ** 2]])  # eq. 5.25
    return a1, c1, q1, r1


@dataclass(frozen=True, slots=True, eq=False)
class StateSpaceModel:
    """The LLT model ``x_t = A x_{t−1} + w``, ``z_t = C x_t + v`` (eq. 5.14).

    Attributes
    ----------
    A : (9, 9), C : (5, 9), Q : (9, 9), R : (5, 5) float64 ndarrays
    """

    A: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def model_matrices(cfg: LowLevelConfig = LowLevelConfig()) -> StateSpaceModel:
    """Block-diagonal A, C, Q, R of the 9-state LLT model from the config."""
    blocks = [block_matrices(cfg.dt, cfg.accel_position_std, cfg.obs_position_std),
              block_matrices(cfg.dt, cfg.accel_position_std, cfg.obs_position_std),
              block_matrices(cfg.dt, cfg.accel_size_std, cfg.obs_size_std),
              block_matrices(cfg.dt, cfg.accel_size_std, cfg.obs_size_std)]
    A = scipy.linalg.block_diag(*(b[0] for b in blocks), np.eye(1))
    C = scipy.linalg.block_diag(*(b[1] for b in blocks), np.eye(1))
    # θ: a random walk, its change per frame is the noise (§5.4.1)
    Q = scipy.linalg.block_diag(*(b[2] for b in blocks), np.array([[cfg.angle_std ** 2]]))
    R = scipy.linalg.block_diag(*(b[3] for b in blocks), np.array([[cfg.obs_angle_std ** 2]]))
    for m in (A, C, Q, R):
        m.setflags(write=False)
    return StateSpaceModel(A, C, Q, R)


def predict(x: np.ndarray, P: np.ndarray, A: np.ndarray, Q: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Temporal prior: ``x⁻ = A x`` (eq. D.6), ``P⁻ = A P Aᵀ + Q`` (eq. D.7 / 5.27)."""
    x = A @ x
    P = A @ P @ A.T + Q
    return x, P


def innovation(x: np.ndarray, P: np.ndarray, z: np.ndarray, C: np.ndarray, R: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Residual ``y = z − C x`` (eq. D.10) and innovation covariance ``S = C P Cᵀ + R``
    (eq. D.11 / 5.28)."""
    y = np.asarray(z, float) - C @ x
    S = C @ P @ C.T + R
    return y, S


def update(x: np.ndarray, P: np.ndarray, z: np.ndarray, C: np.ndarray, R: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Correction with observation ``z``: ``K = P Cᵀ S⁻¹`` (D.12), ``x = x + K y`` (D.8),
    ``P = (I − K C) P`` (D.9), written in the symmetric Joseph form."""
    y, S = innovation(x, P, z, C, R)
    K = np.linalg.solve(S, C @ P).T  # P Cᵀ S⁻¹ (S and P symmetric)
    x = x + K @ y
    ikc = np.eye(len(x)) - K @ C
    P = ikc @ P @ ikc.T + K @ R @ K.T
    return x, P


def mahalanobis2(y: np.ndarray, S: np.ndarray) -> float:
    """Mahalanobis squared distance ``yᵀ S⁻¹ y`` (eq. 5.29), χ² distributed with
    ``len(y)`` degrees of freedom (eq. 5.30)."""
    y = np.asarray(y, float)
    return float(y @ np.linalg.solve(S, y))


def asymptotic_innovation_covariance(A: np.ndarray, C: np.ndarray, Q: np.ndarray,
                                     R: np.ndarray) -> np.ndarray:
    """Steady-state innovation covariance ``S∞ = C P∞ Cᵀ + R`` of a filter receiving an
    observation every frame, with ``P∞`` the prior covariance solving the discrete
    algebraic Riccati equation ``P = A P Aᵀ − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ + Q``."""
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)
    return C @ P @ C.T + R


def asymptotic_uncertainty(A: np.ndarray, C: np.ndarray, Q: np.ndarray, R: np.ndarray) -> float:
    """``u∞ = sqrt(det S∞)``, the value the track uncertainty falls to (§5.4.4)."""
    return float(np.sqrt(np.linalg.det(asymptotic_innovation_covariance(A, C, Q, R))))


class KalmanFilter:
    """Thin stateful wrapper over the free functions (one LLT's filter).

    Parameters
    ----------
    x : (n,) initial state, P : (n, n) initial covariance
    model : StateSpaceModel
    """

    def __init__(self, x: np.ndarray, P: np.ndarray, model: StateSpaceModel) -> None:
        self.x = np.asarray(x, float).copy()
        self.P = np.asarray(P, float).copy()
        self.model = model

    def predict(self) -> None:
        self.x, self.P = predict(self.x, self.P, self.model.A, self.model.Q)

    def innovation(self, z: np.ndarray, R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        return innovation(self.x, self.P, z, self.model.C, self.model.R if R is None else R)

    def update(self, z: np.ndarray, R: np.ndarray | None = None) -> None:
        """Correct with ``z``; ``R`` overrides the model's observation noise for this call."""
        self.x, self.P = update(self.x, self.P, z, self.model.C,
                                self.model.R if R is None else R)
