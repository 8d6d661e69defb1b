"""The supremum over a box of speeds of λ_max of a matrix linear in the speeds.

The K_n bounds of Eq. 17 are ½ λ_max(X(q̇)) with X(q̇) = Σ_i q̇_i X_i linear in q̇ (Ẇ is, for
every weight that is a function of q). λ_max is convex, so its maximum over the box
|q̇_i| ≤ q̇_max is attained at a vertex; since X(−q̇) = −X(q̇), a vertex and its negative are
covered by one eigendecomposition (λ_max(−X) = −λ_min(X)), which halves the vertices to visit.
"""

from __future__ import annotations

from itertools import product

import numpy as np

__all__ = ["MAX_VERTICES", "SEARCH_STARTS", "MAX_SWEEPS", "box_supremum"]

Array = np.ndarray

# Up to this many speed-box vertex pairs (2^(a-1) for a joints H depends on) box_supremum
# enumerates them all (exact supremum; a <= 7, i.e. up to 5 arm links). Beyond, it starts from
# SEARCH_STARTS seeded random vertices and climbs by single sign flips to a local maximum: a
# lower estimate of the supremum, flagged as not exact. (Exhaustive search at 8 links
# costs ~2M eigendecompositions per weight for 1000 states; the search ~50k, and on the 8-link
# test robot it lands within 0.03 % of the exhaustive value.)
MAX_VERTICES = 64
SEARCH_STARTS = 16
# Flip sweeps of the local search (each sweep tries every sign once; it stops when none helps).
MAX_SWEEPS = 20


def _half_vertices(a: int) -> Array:
    """All sign vectors in {±1}^a with first entry +1 (the rest are their negatives)."""
    return np.array([(1.0,) + v for v in product((1.0, -1.0), repeat=a - 1)])


def _signed_eig(lam: Array) -> tuple[Array, Array]:
    """max(λ_max(X), λ_max(−X)) and the sign (+1 / −1) that attains it."""
    pos, neg = lam[..., -1], -lam[..., 0]
    return np.maximum(pos, neg), np.where(pos >= neg, 1.0, -1.0)


def box_supremum(rates: Array, dq_max: float, rng: np.random.Generator) -> tuple[Array, Array, bool]:
    """Per state, sup over the speed box of λ_max(Σ_i q̇_i X_i) and the attaining q̇.

    Args:
        rates: (S, a, k, k) symmetric X_i (whitened or restricted Ẇ(q, e_i)) of the active joints.

    Returns:
        (S,) suprema, (S, a) maximising speeds, whether the search was exhaustive.
    """
    S, a, k, _ = rates.shape
    flat = rates.reshape(S, a, k * k)
    exact = 2 ** (a - 1) <= MAX_VERTICES
    starts = _half_vertices(a) if exact else rng.choice((1.0, -1.0), size=(SEARCH_STARTS, a))
    # Σ_i s_i X_i for every start vertex s: one batched matmul, then one eigvalsh per matrix.
    lam = np.linalg.eigvalsh(np.matmul(starts, flat).reshape(S, len(starts), k, k))
    val, sign = _signed_eig(lam)
    j = val.argmax(axis=1)
    best = val[np.arange(S), j]
    verts = starts[j] * sign[np.arange(S), j][:, None]
    if not exact:
        for _ in range(MAX_SWEEPS):
            improved = False
            for i in range(a):
                trial = verts.copy()
                trial[:, i] *= -1.0
                lam = np.linalg.eigvalsh(np.einsum("si,sik->sk", trial, flat).reshape(S, k, k))
                v, sg = _signed_eig(lam)
                better = v > best * (1.0 + 1e-12)
                if better.any():
                    improved = True
                    best = np.where(better, v, best)
                    verts = np.where(better[:, None], trial * sg[:, None], verts)
            if not improved:
                break
    return dq_max * best, dq_max * verts, exact
