"""Rank-3 factorization ``W~ = M S`` (Eq. 7) and its metric upgrade.

The affine factors are found from the 2F x 2F Gram matrix ``W~ W~^T`` (never a full SVD of the
2F x Q matrix: Q can be millions). The metric upgrade finds ``L = Q Q^T`` from the camera
constraints of Eq. (8) (Tomasi-Kanade for orthographic cameras, Poelman-Kanade for scaled
orthographic / weak perspective), repairs a non positive-definite ``L`` to the nearest positive
semi-definite matrix, and returns the metric ``M = M^ Q``, ``S = Q^-1 S^``.
"""

from __future__ import annotations

import numpy as np

from ...errors import DegenerateError, FactorcapError

__all__ = ["rank3_from_gram", "gram_matrix", "upgrade_matrix", "AFFINE_MODELS"]

AFFINE_MODELS = ("orthographic", "weak-perspective")


def gram_matrix(W: np.ndarray, t: np.ndarray, chunk: int = 1 << 20) -> np.ndarray:
    """``G = (W - t)(W - t)^T`` of shape (2F, 2F) without forming ``W - t`` (Eq. 4).

    Parameters
    ----------
    W : ndarray, shape (2F, Q), finite
    t : ndarray, shape (2F,)
    """
    Q = W.shape[1]
    G = W @ W.T if Q <= chunk else sum(W[:, a:a + chunk] @ W[:, a:a + chunk].T
                                       for a in range(0, Q, chunk))
    s = W.sum(axis=1)
    return G - np.outer(s, t) - np.outer(t, s) + Q * np.outer(t, t)


def rank3_from_gram(G: np.ndarray):
    """Top-3 eigen-decomposition of the Gram matrix.

    Parameters
    ----------
    G : ndarray, shape (2F, 2F)

    Returns
    -------
    U3 : ndarray, shape (2F, 3)
        Left singular vectors of ``W~`` for the three largest singular values.
    singular_values : ndarray, shape (2F,)
        All singular values of ``W~`` (descending), ``sqrt`` of the eigenvalues of G.
    """
    evals, evecs = np.linalg.eigh(G)
    order = np.argsort(evals)[::-1]
    evals = np.clip(evals[order], 0.0, None)
    sv = np.sqrt(evals)
    if sv[0] <= 0 or sv.size < 3 or sv[2] <= 1e-6 * sv[0]:
        raise DegenerateError(
            "the measurements have rank < 3 (all points collinear or the cameras identical): "
            "a 3-D shape cannot be recovered; check the input points and cameras"
        )
    return evecs[:, order[:3]], sv


def _g(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Coefficients of ``a L b^T`` in the 6 unknowns of a symmetric L (rows of a, b: (n, 3))."""
    return np.stack([
        a[:, 0] * b[:, 0],
        a[:, 0] * b[:, 1] + a[:, 1] * b[:, 0],
        a[:, 0] * b[:, 2] + a[:, 2] * b[:, 0],
        a[:, 1] * b[:, 1],
        a[:, 1] * b[:, 2] + a[:, 2] * b[:, 1],
        a[:, 2] * b[:, 2],
    ], axis=1)


def _sym(l):
    return np.array([[l[0], l[1], l[2]], [l[1], l[3], l[4]], [l[2], l[4], l[5]]])


def upgrade_matrix(M_hat: np.ndarray, model: str = "weak-perspective"):
    """Metric upgrade ``Q`` (3, 3) for the affine motion matrix ``M^`` (2F, 3).

    Constraints on the metric rows ``i_f = m^_f Q`` and ``j_f`` (Eq. 8: unit, orthogonal image axes):

    - ``orthographic``: ``|i_f|^2 = |j_f|^2 = 1`` and ``i_f . j_f = 0`` (3F equations);
    - ``weak-perspective``: ``|i_f|^2 = |j_f|^2`` and ``i_f . j_f = 0`` (2F homogeneous equations,
      plus mean ``|i_f|^2 = 1`` to fix the free global scale).

    Returns
    -------
    Q : ndarray, shape (3, 3)
    info : dict
        ``psd_repaired`` (bool), ``eigenvalues`` of L before repair, ``condition``.
    """
    if model not in AFFINE_MODELS:
        raise FactorcapError(f"affine camera model must be one of {', '.join(AFFINE_MODELS)}, got {model!r}")
    F = M_hat.shape[0] // 2
    if F < 3:
        raise DegenerateError(
            f"a metric upgrade needs at least 3 cameras, got {F}: with 2 the constraints leave a "
            "one-parameter family of shapes (the bas-relief ambiguity); add a camera"
        )
    I, J = M_hat[:F], M_hat[F:]
    gii, gjj, gij = _g(I, I), _g(J, J), _g(I, J)
    if model == "orthographic":
        A = np.vstack([gii, gjj, gij])
        rhs = np.concatenate([np.ones(F), np.ones(F), np.zeros(F)])
        l, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    else:
        A = np.vstack([gii - gjj, gij])
        _, _, Vt = np.linalg.svd(A)
        l = Vt[-1]
        norm = np.mean(np.concatenate([gii, gjj]) @ l)
        if abs(norm) < 1e-300:
            raise DegenerateError("the weak-perspective upgrade is degenerate; cameras may be parallel")
        l = l / norm
    L = _sym(l)
    evals, evecs = np.linalg.eigh(L)
    before = evals.tolist()
    repaired = bool(evals.min() <= 1e-12 * max(abs(evals).max(), 1e-300))
    if repaired:
        floor = 1e-6 * max(evals.max(), 1e-12)
        evals = np.clip(evals, floor, None)  # nearest PSD (Higham), kept positive definite
    Q = evecs * np.sqrt(evals)
    refined = False
    if repaired:
        Q, refined = _refine_upgrade(M_hat, Q, model)
    info = {"psd_repaired": repaired, "refined": refined, "eigenvalues": before,
            "condition": float(np.linalg.cond(Q) ** 2)}
    return Q, info


def _constraint_residuals(M_hat, Q, model):
    F = M_hat.shape[0] // 2
    M = M_hat @ Q
    I, J = M[:F], M[F:]
    ii, jj, ij = (I * I).sum(1), (J * J).sum(1), (I * J).sum(1)
    if model == "orthographic":
        return np.concatenate([ii - 1, jj - 1, ij])
    n = ii + jj
    return np.concatenate([(ii - jj) / n, 2 * ij / n])


def _refine_upgrade(M_hat, Q0, model):
    """Non-linear metric upgrade with ``L = Q Q^T`` positive definite by construction.

    When the linear solution for L is indefinite (noise, or perspective images seen as affine), the
    nearest PSD matrix is nearly singular and flattens the shape. Instead, minimise the camera
    constraints of Eq. (8) (normalised, for weak perspective) over a Cholesky factor of L, started
    from the repaired solution and from the identity, and keep the best.
    """
    from scipy.optimize import least_squares

    tri = np.tril_indices(3)

    def unpack(x):
        C = np.zeros((3, 3))
        C[tri] = x
        return C

    def fun(x):
        return _constraint_residuals(M_hat, unpack(x), model)

    L0 = Q0 @ Q0.T
    starts = []
    try:
        starts.append(np.linalg.cholesky(L0 + 1e-9 * np.trace(L0) * np.eye(3))[tri])
    except np.linalg.LinAlgError:
        pass
    scale = np.sqrt(3.0 / max(np.sum(M_hat ** 2) / (M_hat.shape[0] / 2), 1e-300))
    starts.append((np.eye(3) * scale)[tri])
    best, best_cost = None, np.inf
    for x0 in starts:
        res = least_squares(fun, x0, method="lm", max_nfev=2000)
        if res.cost < best_cost:
            best, best_cost = res.x, res.cost
    if best is None:
        return Q0, False
    Q = unpack(best)
    if model == "weak-perspective":
        M = M_hat @ Q
        Q = Q / np.sqrt(np.mean((M * M).sum(1)))
    if not np.isfinite(Q).all() or abs(np.linalg.det(Q)) < 1e-12 * np.abs(Q).max() ** 3:
        return Q0, False
    return Q, True
