"""RK4 for one fixed friction mode and one step size, as matrix products (the batch path's regular
steps).

:class:`drill_plant.integrator.HybridIntegrator` builds one per step size and mode; the
compiled core does the same step in C.
"""
from __future__ import annotations

import numpy as np


class StageRK4:
    """Classic RK4 for one fixed mode and one step size, as matrix products.

    With the modes fixed, ``X' = A X + b u + s T_b(omega_b)``: only the scalar
    friction torque is nonlinear (slip), or absent (stick: the bit-speed row
    of A is zero, so the bit stays exactly at rest). Every RK4 stage state is
    then affine in (X, u, T_1..T_4): ``X_j = P_j X + Q_j u + R_j F``. A step is
    four scalar friction evaluations and three small products.

    Parameters
    ----------
    a, b, s : ndarray
        Linear dynamics (2N, 2N), torque input (2N,), friction input (2N,).
    bit_speed_index : int
    h : float
        Step size [s].
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, s: np.ndarray, bit_speed_index: int,
                 h: float) -> None:
        m = a.shape[0]
        eye = np.eye(m)
        stages_p, stages_q, stages_r = [eye], [np.zeros(m)], [np.zeros((m, 4))]
        k_p, k_q, k_r = [], [], []
        for j in range(4):
            kp, kq, kr = a @ stages_p[j], a @ stages_q[j] + b, a @ stages_r[j]
            kr[:, j] += s
            k_p.append(kp), k_q.append(kq), k_r.append(kr)
            if j < 3:
                c = (0.5, 0.5, 1.0)[j] * h
                stages_p.append(eye + c * kp)
                stages_q.append(c * kq)
                stages_r.append(c * kr)
        wts = (1.0, 2.0, 2.0, 1.0)
        self.h = h
        self.p_t = (eye + h / 6 * sum(w * k for w, k in zip(wts, k_p))).T.copy()
        self.q = h / 6 * sum(w * k for w, k in zip(wts, k_q))
        self.r_t = (h / 6 * sum(w * k for w, k in zip(wts, k_r))).T.copy()
        wb = bit_speed_index
        self.alpha = np.stack([sp[wb] for sp in stages_p], axis=1)
        self.beta = np.array([sq[wb] for sq in stages_q])
        self.gamma = np.array([sr[wb] for sr in stages_r])
        n = m // 2
        # one product gives the new state and the four stage velocities (for the
        # dissipation quadrature): columns [X_new | w_1 | w_2 | w_3 | w_4]
        p_new = eye + h / 6 * sum(w * k for w, k in zip(wts, k_p))
        q_new = h / 6 * sum(w * k for w, k in zip(wts, k_q))
        r_new = h / 6 * sum(w * k for w, k in zip(wts, k_r))
        self.p_t = np.vstack([p_new] + [sp[n:] for sp in stages_p]).T.copy()
        self.q = np.concatenate([q_new] + [sq[n:] for sq in stages_q])
        self.r_t = np.vstack([r_new] + [sr[n:] for sr in stages_r]).T.copy()
        self.weights = np.array(wts) * h / 6
        self.size = m
