"""Kalman matrices (eqs. 5.15–5.25), free functions vs class, asymptotic uncertainty."""

from __future__ import annotations

import numpy as np
import pytest

from hmtt.lowlevel.config import LowLevelConfig
from hmtt.lowlevel.kalman import (KalmanFilter, asymptotic_innovation_covariance,
                                  asymptotic_uncertainty, block_matrices, innovation,
                                  mahalanobis2, model_matrices, predict, update)


def test_block_matrices_hand_computed():
    A1, C1, Q1, R1 = block_matrices(2.0, 3.0, 0.5)
    assert A1.tolist() == [[1.0, 2.0], [0.0, 1.0]]
    assert C1.tolist() == [[1.0, 0.0]]
    # σ_a² [[Δ⁴/4, Δ³/2], [Δ³/2, Δ²]] with Δ = 2, σ_a = 3
    assert Q1.tolist() == [[36.0, 36.0], [36.0, 36.0]]
    assert R1.tolist() == [[0.25]]
    _, _, Q1, _ = block_matrices(1.0, 1.0, 1.0)
    assert Q1.tolist() == [[0.25, 0.5], [0.5, 1.0]]


def test_full_model_is_block_diagonal_with_theta_random_walk():
    cfg = LowLevelConfig(accel_position_std=2.0, accel_size_std=1.0, angle_std=0.1,
                         obs_position_std=3.0, obs_size_std=5.0, obs_angle_std=0.2)
    m = model_matrices(cfg)
    assert m.A.shape == (9, 9) and m.C.shape == (5, 9) and m.Q.shape == (9, 9) and m.R.shape == (5, 5)
    A = np.eye(9)
    for k in (0, 2, 4, 6):
        A[k, k + 1] = 1.0
    assert np.array_equal(m.A, A)
    C = np.zeros((5, 9))
    C[[0, 1, 2, 3, 4], [0, 2, 4, 6, 8]] = 1.0
    assert np.array_equal(m.C, C)
    Q = np.zeros((9, 9))
    for k, s in ((0, 2.0), (2, 2.0), (4, 1.0), (6, 1.0)):
        Q[k:k + 2, k:k + 2] = s * s * np.array([[0.25, 0.5], [0.5, 1.0]])
    Q[8, 8] = 0.01
    assert np.allclose(m.Q, Q)
    assert np.allclose(m.R, np.diag([9.0, 9.0, 25.0, 25.0, 0.04]))
    with pytest.raises(ValueError):
        m.A[0, 0] = 2.0


def test_one_step_by_hand():
    # 1-D constant speed: x = (0, 1), P = I, Δ = 1, σ_a = 1, σ_v = 1
    A1, C1, Q1, R1 = block_matrices(1.0, 1.0, 1.0)
    x, P = predict(np.array([0.0, 1.0]), np.eye(2), A1, Q1)
    assert x.tolist() == [1.0, 1.0]
    # A P Aᵀ + Q = [[2, 1], [1, 1]] + [[0.25, 0.5], [0.5, 1]]
    assert np.allclose(P, [[2.25, 1.5], [1.5, 2.0]])
    y, S = innovation(x, P, np.array([2.0]), C1, R1)
    assert y.tolist() == [1.0] and np.allclose(S, [[3.25]])
    assert mahalanobis2(y, S) == pytest.approx(1.0 / 3.25)
    x2, P2 = update(x, P, np.array([2.0]), C1, R1)
    K = np.array([2.25, 1.5]) / 3.25
    assert np.allclose(x2, x + K * 1.0)
    assert np.allclose(P2, (np.eye(2) - np.outer(K, [1.0, 0.0])) @ P)


def test_free_functions_and_class_agree():
    m = model_matrices()
    rng = np.random.default_rng(0)
    x = rng.normal(size=9)
    P = np.diag(rng.uniform(1, 5, 9))
    kf = KalmanFilter(x, P, m)
    xf, Pf = x.copy(), P.copy()
    for _ in range(10):
        z = rng.normal(size=5) * 3
        xf, Pf = predict(xf, Pf, m.A, m.Q)
        kf.predict()
        assert np.allclose(kf.x, xf) and np.allclose(kf.P, Pf)
        xf, Pf = update(xf, Pf, z, m.C, m.R)
        kf.update(z)
        assert np.allclose(kf.x, xf) and np.allclose(kf.P, Pf)
    R2 = m.R * 4
    x3, P3 = update(kf.x, kf.P, np.zeros(5), m.C, R2)
    kf.update(np.zeros(5), R=R2)
    assert np.allclose(kf.x, x3) and np.allclose(kf.P, P3)


def test_asymptotic_uncertainty_is_the_riccati_limit():
    m = model_matrices()
    P = np.eye(9) * 100.0
    for _ in range(3000):  # iterate the filter's covariance recursion to convergence
        Pm = m.A @ P @ m.A.T + m.Q
        S = m.C @ Pm @ m.C.T + m.R
        K = Pm @ m.C.T @ np.linalg.inv(S)
        P = (np.eye(9) - K @ m.C) @ Pm
    Pm = m.A @ P @ m.A.T + m.Q
    S_iter = m.C @ Pm @ m.C.T + m.R
    assert np.allclose(asymptotic_innovation_covariance(m.A, m.C, m.Q, m.R), S_iter, rtol=1e-6)
    assert asymptotic_uncertainty(m.A, m.C, m.Q, m.R) == pytest.approx(
        np.sqrt(np.linalg.det(S_iter)), rel=1e-6)


def test_config_validation():
    with pytest.raises(ValueError, match="obs_position_std must be > 0. Got 0"):
        LowLevelConfig(obs_position_std=0.0)
    with pytest.raises(ValueError, match="gate_confidence must be in"):
        LowLevelConfig(gate_confidence=1.0)
    with pytest.raises(ValueError, match="confirm_confidence must not exceed"):
        LowLevelConfig(confirm_confidence=0.995)
    with pytest.raises(ValueError, match="remove_factor must exceed"):
        LowLevelConfig(remove_factor=1.1)
