"""Bearing geometry (Section II-B): bearings, projections, rates, incidence and bearing Laplacian.

All functions broadcast over leading dimensions; vectors live on the last axis. The sensed
bearings and rates of a running world are computed by the compiled sensor (core.sensing).
"""
from __future__ import annotations

import numpy as np

Edges = tuple[tuple[int, int], ...]


def bearing(e: np.ndarray) -> np.ndarray:
    """g = e / ‖e‖ (eq:e_ij_g_ij)."""
    return e / np.linalg.norm(e, axis=-1, keepdims=True)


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


def bearing_laplacian(p: np.ndarray, edges: Edges) -> np.ndarray:
    """Bearing Laplacian B ∈ R^{dn×dn} of configuration p (n, d) (Section II-B)."""
    n, d = p.shape
    B = np.zeros((n * d, n * d))
    for i, j in edges:
        P = projection(bearing(p[j] - p[i]))
        si, sj = slice(i * d, (i + 1) * d), slice(j * d, (j + 1) * d)
        B[si, si] += P
        B[sj, sj] += P
        B[si, sj] -= P
        B[sj, si] -= P
    return B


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
