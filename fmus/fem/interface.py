"""Track–substructure interaction matrices (Xu 2022, Eq. 8–9).

The track's lowest layer at m interface points (DOFs ``track_dofs``) rests on the
substructure through spring–dashpots (k_i, c_i).  The substructure's vertical
displacement at point i is w_i·X_S, interpolated with its element shape functions
(``substructure_rows``, so the two meshes need not match — the multi-scale coupling of
the seed).  The energy ½k_i(X_T,i − w_i·X_S)² gives

    K_TT += k_i e_i e_iᵀ        (in the track model: its lowest spring)
    K_SS += k_i w_i w_iᵀ        (added to the substructure)
    K_TS  = −Σ k_i e_i w_iᵀ,    K_ST = K_TSᵀ      (C likewise with c_i)

and Eq. 9: F̃_T = −K_TS·X_S − C_TS·Ẋ_S,  F_S = −K_ST·X_T − C_ST·Ẋ_T.  In a
co-simulation only the interface-point values cross: the track receives
z_S,i = w_i·X_S (and ż_S,i), the substructure receives z_T,i = X_T[track_dofs[i]].
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .point_coupling import PointRows

#: W is kept dense for the per-step products when more than this fraction is nonzero
DENSE_ROWS_FRACTION = 0.25


class TrackSubstructureInterface:
    def __init__(self, track_dofs, substructure_rows: PointRows, stiffness, damping,
                 track_size: int, substructure_size: int):
        self.track_dofs = np.asarray(track_dofs, dtype=np.int64)
        self.rows = substructure_rows
        m = self.track_dofs.size
        if self.rows.dofs.shape[0] != m:
            raise ValueError(f"{m} track interface DOFs but {self.rows.dofs.shape[0]} substructure rows")
        self.stiffness = np.broadcast_to(np.asarray(stiffness, dtype=float), (m,)).copy()
        self.damping = np.broadcast_to(np.asarray(damping, dtype=float), (m,)).copy()
        self.track_size, self.substructure_size = int(track_size), int(substructure_size)
        self.point_count = m
        # W, for the per-step products; the rows of a modal substructure run over all its
        # modes, and then dense storage (8 instead of 12 bytes an entry, BLAS products)
        # serves them better (2-car line: 1.4 M entries, products 2.4-3.3 ms as CSR)
        shape = self._shape()
        dense = shape.nnz > DENSE_ROWS_FRACTION * shape.shape[0] * shape.shape[1]
        self._rows_matrix: sp.csr_matrix | np.ndarray = shape.toarray() if dense else shape

    # --- explicit matrices -------------------------------------------------------------
    def _selection(self) -> sp.csr_matrix:
        """E (m × n_T): row i picks the track DOF of interface point i (an empty row for a
        point whose track DOF is −1: track at rest outside a moving window)."""
        m = self.point_count
        inside = self.track_dofs >= 0
        return sp.csr_matrix((np.ones(int(inside.sum())), (np.arange(m)[inside], self.track_dofs[inside])),
                             shape=(m, self.track_size))

    def _shape(self) -> sp.csr_matrix:
        """W (m × n_S): row i is w_i (shape-function weights on substructure DOFs)."""
        k, p = self.rows.dofs.shape
        return sp.csr_matrix((self.rows.weights.ravel(), (np.repeat(np.arange(k), p), self.rows.dofs.ravel())),
                             shape=(k, self.substructure_size))

    def coupling_matrices(self, coefficients) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
        """(X_TS, X_ST, X_SS-addition) for the coefficient vector k (or c)."""
        E, W, D = self._selection(), self._shape(), sp.diags(np.asarray(coefficients, dtype=float))
        ts = -(E.T @ D @ W).tocsr()
        return ts, ts.T.tocsr(), (W.T @ D @ W).tocsr()

    def stiffness_matrices(self):
        """K_TS, K_ST and the K_SS addition."""
        return self.coupling_matrices(self.stiffness)

    def damping_matrices(self):
        """C_TS, C_ST and the C_SS addition."""
        return self.coupling_matrices(self.damping)

    # --- interface-point kinematics and forces (what crosses between FMUs) -------------
    def substructure_point_values(self, substructure_vector) -> np.ndarray:
        """w_i·X_S at every interface point (displacement or velocity)."""
        return self._rows_matrix @ np.asarray(substructure_vector, dtype=float)

    def track_point_values(self, track_vector) -> np.ndarray:
        return np.asarray(track_vector, dtype=float)[self.track_dofs]

    def spring_forces(self, track_disp, track_vel, sub_disp, sub_vel) -> np.ndarray:
        """Downward force of each interface spring–dashpot on the substructure, from the
        interface-point values (positive = compression)."""
        return self.stiffness * (track_disp - sub_disp) + self.damping * (track_vel - sub_vel)

    def force_on_track(self, sub_disp_points, sub_vel_points) -> np.ndarray:
        """F̃_T = −K_TS·X_S − C_TS·Ẋ_S, from the substructure's interface-point values."""
        f = np.zeros(self.track_size)
        np.add.at(f, self.track_dofs, self.stiffness * sub_disp_points + self.damping * sub_vel_points)
        return f

    def force_on_substructure(self, track_disp_points, track_vel_points) -> np.ndarray:
        """F_S = −K_ST·X_T − C_ST·Ẋ_T, from the track's interface-point values."""
        values = self.stiffness * track_disp_points + self.damping * track_vel_points
        return self._rows_matrix.T @ values
