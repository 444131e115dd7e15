"""Dynamic time warping distance between sampled trajectories (paper eq. 18).

DTW(a, b) = the smallest sum, over a monotone path of index pairs (i, j) from (0, 0) to (T-1, S-1)
that advances i, j or both by one per step, of the Euclidean distances ||a_i - b_j||. Trajectories
are (T, D) arrays (time first); the unit of the distance is the unit of the samples (rad for joint
trajectories).

The recursion D[i, j] = c[i, j] + min(D[i-1, j], D[i, j-1], D[i-1, j-1]) is swept along
anti-diagonals (i + j constant), whose cells do not depend on one another, so each sweep step is a
numpy operation over the whole diagonal and over a batch of trajectories at once.
"""

from __future__ import annotations

import numpy as np


def local_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distances (..., T, S) between every sample of a (..., T, D) and of b (S, D)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    sq = np.sum(a**2, axis=-1)[..., :, None] + np.sum(b**2, axis=-1)[None, :] - 2.0 * (a @ b.T)
    return np.sqrt(np.maximum(sq, 0.0))


def dtw_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray | float:
    """DTW distance of trajectories a (..., T, D) (a batch of them, or one) to b (S, D).

    Returns:
        (...,) distances, or a float for a single trajectory a (T, D).
    """
    a = np.asarray(a, dtype=float)
    single = a.ndim == 2
    cost = local_distances(a if not single else a[None], b)       # (B, T, S)
    batch, t_len, s_len = cost.shape
    inf = np.inf
    # acc[d] holds D on anti-diagonal d, indexed by i (row), padded: entries outside the grid are inf
    prev2 = np.full((batch, t_len + 1), inf)   # diagonal d - 2, index i + 1 (slot 0 = i = -1)
    prev1 = np.full((batch, t_len + 1), inf)   # diagonal d - 1
    prev1[:, 1] = cost[:, 0, 0]                # d = 0: cell (0, 0)
    rows = np.arange(t_len)
    for d in range(1, t_len + s_len - 1):
        i_lo, i_hi = max(0, d - s_len + 1), min(d, t_len - 1)
        i = rows[i_lo:i_hi + 1]
        j = d - i
        up = prev1[:, i]           # (i - 1, j) on diagonal d - 1, slot i
        left = prev1[:, i + 1]     # (i, j - 1) on diagonal d - 1, slot i + 1
        diag = prev2[:, i]         # (i - 1, j - 1) on diagonal d - 2, slot i
        current = np.full((batch, t_len + 1), inf)
        current[:, i + 1] = cost[:, i, j] + np.minimum(np.minimum(up, left), diag)
        prev2, prev1 = prev1, current
    result = prev1[:, t_len]
    return float(result[0]) if single else result

