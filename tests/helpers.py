"""Small shared helpers for the tests."""
import numpy as np

from bearing_env import ObservationLayout


def bearing_pd(layout: ObservationLayout, obs: np.ndarray, k_p: float = 40.0, k_v: float = 30.0) -> np.ndarray:
    """u = k_p Σ (g - g*) + k_v Σ ġ over real neighbour slots, for obs (..., size)."""
    o = layout.unpack(obs)
    m = o.mask[..., None]
    return k_p * np.sum(m * (o.g - o.g_star), axis=-2) + k_v * np.sum(m * o.g_dot, axis=-2)
