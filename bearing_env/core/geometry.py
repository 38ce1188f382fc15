"""Bearing geometry (Section II-B): bearings, projections, rates, incidence and bearing Laplacian.

All functions broadcast over leading dimensions; vectors live on the last axis. The sensed
bearings and rates of a running world are computed by the compiled sensor (core.sensing).
"""

from __future__ import annotations

import math

import numpy as np

Edges = tuple[tuple[int, int], ...]


def bearing(e: np.ndarray) -> np.ndarray:
    """g = e / ‖e‖ (eq:e_ij_g_ij)."""
    return e / np.linalg.norm(e, axis=-1, keepdims=True)


def unit_rows(v: np.ndarray) -> np.ndarray:
    """:func:`bearing` of the rows of a 2-D array with each norm from ``math.hypot``: no CPU-dispatched
    numpy reduction, so a value that shapes a trajectory (a random start, a leader direction) has the
    same bits on any x86-64."""
    return v / np.array([[math.hypot(*(float(x) for x in row))] for row in v])


def projection(g: np.ndarray) -> np.ndarray:
    """P_g = I - g gᵀ, the projection onto the orthogonal complement of g."""
    d = g.shape[-1]
    return np.eye(d) - g[..., :, None] * g[..., None, :]


def incidence_matrix(edges: Edges, n: int) -> np.ndarray:
    """H ∈ R^{m×n}: edge k from tail i to head j has h_kj = +1, h_ki = -1."""
    H = np.zeros((len(edges), n))
    for k, (i, j) in enumerate(edges):
        H[k, i], H[k, j] = -1.0, 1.0
    return H


def _laplacian(p: np.ndarray, edges: Edges, weights: np.ndarray | None = None) -> np.ndarray:
    """Σ_k w_k (r_k r_kᵀ ⊗ P_g_k) over the edges (vectorised; repeated edges add up)."""
    n, d = p.shape
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    i, j = e[:, 0], e[:, 1]
    P = projection(bearing(p[j] - p[i]))
    if weights is not None:
        P = P * weights[:, None, None]
    B4 = np.zeros((n, n, d, d))
    np.add.at(B4, (i, i), P)
    np.add.at(B4, (j, j), P)
    np.add.at(B4, (i, j), -P)
    np.add.at(B4, (j, i), -P)
    return B4.transpose(0, 2, 1, 3).reshape(n * d, n * d)


def bearing_laplacian(p: np.ndarray, edges: Edges) -> np.ndarray:
    """Bearing Laplacian B ∈ R^{dn×dn} of configuration p (n, d) (Section II-B)."""
    return _laplacian(p, edges)


def follower_blocks(B: np.ndarray, n_l: int, d: int) -> tuple[np.ndarray, np.ndarray]:
    """Partition B into (B_ff, B_fl) for leaders 0..n_l-1 and the followers after them."""
    k = n_l * d
    return B[k:, k:], B[k:, :k]


def lambda_min_Bff(p: np.ndarray, edges: Edges, n_l: int) -> float:
    """Smallest eigenvalue of B_ff at configuration p; > 0 iff the formation is unique (Lemma 1)."""
    B_ff, _ = follower_blocks(bearing_laplacian(p, edges), n_l, p.shape[1])
    return float(np.linalg.eigvalsh(B_ff)[0])


def is_connected(edges: Edges, n: int) -> bool:
    """Whether the undirected graph on n vertices is connected."""
    seen, stack = {0}, [0]
    adj: dict[int, list[int]] = {i: [] for i in range(n)}
    for i, j in edges:
        adj[i].append(j)
        adj[j].append(i)
    while stack:
        for j in adj[stack.pop()]:
            if j not in seen:
                seen.add(j)
                stack.append(j)
    return len(seen) == n


def min_pairwise_distance(p: np.ndarray) -> float:
    """Smallest distance between two distinct rows of p (n, d)."""
    diff = p[:, None, :] - p[None, :, :]
    dist = np.linalg.norm(diff, axis=-1)
    dist[np.diag_indices(len(p))] = np.inf
    return float(dist.min())


def weighted_bearing_laplacian(p: np.ndarray, edges: Edges) -> np.ndarray:
    """Σ_k w_k (r_k r_kᵀ ⊗ P_g*k) with w_k = d̄/‖e_k‖ (d̄ the mean edge length): the Jacobian of
    -Σ_j (g_ij - g*_ij) in the follower displacements, times d̄ (so scale-free). A bearing PD law
    u = k_p Σ (g - g*) has the stiffness (k_p/d̄) times this matrix around the target."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    lengths = np.linalg.norm(p[e[:, 1]] - p[e[:, 0]], axis=1)
    return _laplacian(p, edges, lengths.mean() / lengths)


def conditioning(p: np.ndarray, edges: Edges, n_l: int) -> dict:
    """How well a bearing-only law can hold formation p (see docs/conditioning/conditioning.md):
    ``lambda_min`` λ_min(B_ff) (Lemma 1); ``stiffness`` λ_min of the scale-free weighted B_ff;
    ``local`` the smallest λ_min(Σ_j P_g*ij) over followers (a follower whose neighbours are
    nearly collinear with it is weak across that line); and in 3-D ``gravity_compliance``
    max_i ‖[(B^w_ff)⁻¹ z]_i‖ with z the unit vertical for every follower: bearing PD with gain
    k_p sags by m g d̄ · gravity_compliance / k_p under a weight m g."""
    n, d = p.shape
    B = bearing_laplacian(p, edges)
    B_ff, _ = follower_blocks(B, n_l, d)
    W_ff, _ = follower_blocks(weighted_bearing_laplacian(p, edges), n_l, d)
    blocks = np.stack([B[i * d : (i + 1) * d, i * d : (i + 1) * d] for i in range(n_l, n)])  # Σ_j P_g*ij
    local = float(np.linalg.eigvalsh(blocks)[:, 0].min())
    out = {
        "lambda_min": float(np.linalg.eigvalsh(B_ff)[0]),
        "stiffness": float(np.linalg.eigvalsh(W_ff)[0]),
        "local": local,
        "gravity_compliance": 0.0,
    }
    if d == 3 and out["stiffness"] > 0:
        z = np.tile([0.0, 0.0, 1.0], n - n_l)
        sag = np.linalg.solve(W_ff, z).reshape(n - n_l, d)
        out["gravity_compliance"] = float(np.linalg.norm(sag, axis=1).max())
    return out
