"""Robust bundle adjustment of pinhole cameras and points: Levenberg-Marquardt with a Schur complement.

Cameras are few and points are independent given the cameras, so the normal equations have a small
dense camera block ``U`` (a dozen parameters per camera), one 3 x 3 block ``V_q`` per point and a
coupling ``W_q``. Eliminating the points (the Schur complement ``U - sum W_q V_q^-1 W_q^T``) leaves a
system the size of the camera parameters; every point block is solved batched. The robust loss (soft
L1, ``rho(e^2) = 2 s^2 (sqrt(1 + e^2 / s^2) - 1)`` per observation) is minimised by iteratively
re-weighted least squares inside the Levenberg-Marquardt loop. An optional penalty on the points
(the rigid lengths of :mod:`factorcap.capture.selfcal.rigid_pp`) enters the camera system with the
points following the cameras through their elimination.

Projection model (OpenCV, k1 and k2 only): ``c = R X + t``, ``x_n = c_xy / c_z``,
``u = f x_n (1 + k1 r^2 + k2 r^4) + (c_x, c_y)``. Rotations are updated on the left,
``R <- exp([d]_x) R``.
"""

from __future__ import annotations

import numpy as np
from ...transforms import rotvec_matrices

from ...cameras import PinholeCamera

__all__ = ["bundle_adjust"]


class _Params:
    """Camera parameters as arrays of shape (F, ...) and the index of each in the unknown vector."""

    def __init__(self, cameras, shared_focal, free_pp, distortion, focal_range=None):
        F = len(cameras)
        self.focal_range = (np.broadcast_to(np.asarray(focal_range, float), (F, 2)) if focal_range
                            is not None else np.array([[0.0, np.inf]] * F))
        self.F, self.shared, self.free_pp, self.distortion = F, shared_focal, free_pp, distortion
        self.R = np.stack([c.R for c in cameras])
        self.t = np.stack([c.t for c in cameras]).astype(float)
        f = np.array([c.K[0, 0] for c in cameras], float)
        self.f = np.full(F, f.mean()) if shared_focal else f
        self.pp = np.array([[c.K[0, 2], c.K[1, 2]] for c in cameras], float)
        self.k = np.array([c.dist[:2] for c in cameras], float) if distortion else np.zeros((F, 2))
        self.names = [c.name for c in cameras]
        self.sizes = [c.size for c in cameras]
        # parameter columns per camera: rot(3) t(3) f(1) [pp(2)] [k(2)]
        n_local = 6 + (0 if shared_focal else 1) + (2 if free_pp else 0) + (2 if distortion else 0)
        self.n = F * n_local + (1 if shared_focal else 0)
        idx = np.zeros((F, 7 + 2 + 2), int) - 1
        for i in range(F):
            base = i * n_local
            idx[i, :6] = base + np.arange(6)
            j = 6
            if shared_focal:
                idx[i, 6] = F * n_local
            else:
                idx[i, 6] = base + 6
                j = 7
            if free_pp:
                idx[i, 7:9] = base + j + np.arange(2)
                j += 2
            if distortion:
                idx[i, 9:11] = base + j + np.arange(2)
        self.used = np.array([True] * 7 + [free_pp] * 2 + [distortion] * 2)
        self.idx = idx[:, self.used]  # (F, p)

    def copy(self):
        other = object.__new__(_Params)
        other.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v)
                               for k, v in self.__dict__.items()})
        return other

    def update(self, d):
        out = self.copy()
        D = np.zeros((self.F, 11))
        D[:, self.used] = d[self.idx]
        out.R = rotvec_matrices(D[:, :3]) @ self.R
        out.t = self.t + D[:, 3:6]
        f = np.maximum(self.f + D[:, 6], 0.2 * self.f)  # focal lengths stay positive
        out.f = np.clip(f, self.focal_range[:, 0], self.focal_range[:, 1])
        out.pp = self.pp + D[:, 7:9]
        out.k = self.k + D[:, 9:11]
        return out

    def cameras(self):
        out = []
        for i in range(self.F):
            K = np.array([[self.f[i], 0, self.pp[i, 0]], [0, self.f[i], self.pp[i, 1]], [0, 0, 1.0]])
            out.append(PinholeCamera(K, self.R[i], self.t[i], np.array([*self.k[i], 0.0, 0.0]),
                                     self.names[i], self.sizes[i]))
        return out


def _project(par, cam, X, jac=False, by_cam=None):
    """Pixels (n, 2) of points X (n, 3) seen by cameras ``cam`` (n,); with jac also the Jacobians.

    ``by_cam``: the slice of the observations of each camera (``cam`` sorted), so that the
    rotations are applied one camera at a time (a BLAS product each) instead of per observation.
    """
    if by_cam is None:
        RX = np.einsum("nij,nj->ni", par.R[cam], X)
    else:
        RX = np.empty_like(X)
        for i, s in enumerate(by_cam):
            RX[s] = X[s] @ par.R[i].T
    c = RX + par.t[cam]
    z = c[:, 2]
    zs = np.where(np.abs(z) > 1e-12, z, 1e-12)
    xn = c[:, :2] / zs[:, None]
    r2 = np.sum(xn * xn, axis=1)
    k1, k2 = par.k[cam, 0], par.k[cam, 1]
    d = 1 + k1 * r2 + k2 * r2 * r2
    f = par.f[cam]
    u = (f * d)[:, None] * xn + par.pp[cam]
    if not jac:
        return u, z
    n = X.shape[0]
    # du/dxn = f (d I + g xn xn^T), g = 2 k1 + 4 k2 r2; dxn/dc = [I | -xn] / z; their product
    # du/dc = f / z [d I + g xn xn^T | -(d + g r2) xn], written out (no batched 2 x 2 products)
    g = 2 * k1 + 4 * k2 * r2
    a = f / zs
    Juc = np.empty((n, 2, 3))
    Juc[:, :, :2] = (a * g)[:, None, None] * (xn[:, :, None] * xn[:, None, :])
    Juc[:, 0, 0] += a * d
    Juc[:, 1, 1] += a * d
    Juc[:, :, 2] = (-a * (d + g * r2))[:, None] * xn
    if by_cam is None:
        Jp = Juc @ par.R[cam]  # d u / d X
    else:
        Jp = np.empty((n, 2, 3))
        for i, s in enumerate(by_cam):
            Jp[s] = Juc[s] @ par.R[i]
    Jc = np.empty((n, 2, 11))
    # d c / d rot = -[R X]_x, so each row j of du/dc times it is RX x j (a row times [v]_x is j x v)
    v = RX[:, None, :]
    Jc[:, :, 0] = v[..., 1] * Juc[..., 2] - v[..., 2] * Juc[..., 1]
    Jc[:, :, 1] = v[..., 2] * Juc[..., 0] - v[..., 0] * Juc[..., 2]
    Jc[:, :, 2] = v[..., 0] * Juc[..., 1] - v[..., 1] * Juc[..., 0]
    Jc[:, :, 3:6] = Juc
    Jc[:, :, 6] = d[:, None] * xn
    Jc[:, :, 7:9] = np.eye(2)
    Jc[:, :, 9] = (f * r2)[:, None] * xn
    Jc[:, :, 10] = (f * r2 * r2)[:, None] * xn
    return u, z, Jc[:, :, par.used], Jp


def _inv3(A):
    """Inverses of symmetric 3 x 3 matrices A (N, 3, 3) by their adjugates (a few array operations
    instead of a LAPACK call per matrix; the points' blocks of the normal equations, damped)."""
    a, b, c = A[:, 0, 0], A[:, 0, 1], A[:, 0, 2]
    d, e, f = A[:, 1, 1], A[:, 1, 2], A[:, 2, 2]
    out = np.empty_like(A)
    out[:, 0, 0] = d * f - e * e
    out[:, 0, 1] = out[:, 1, 0] = c * e - b * f
    out[:, 0, 2] = out[:, 2, 0] = b * e - c * d
    out[:, 1, 1] = a * f - c * c
    out[:, 1, 2] = out[:, 2, 1] = b * c - a * e
    out[:, 2, 2] = a * d - b * b
    det = a * out[:, 0, 0] + b * out[:, 0, 1] + c * out[:, 0, 2]
    return out / det[:, None, None]


def _robust(e2, loss, s):
    """Cost (n,) and IRLS weight (n,) of squared residual norms ``e2``."""
    if loss == "linear":
        return e2, np.ones_like(e2)
    if loss == "cauchy":
        z = e2 / (s * s)
        return s * s * np.log1p(z), 1 / (1 + z)
    q = np.sqrt(1 + e2 / (s * s))
    return 2 * s * s * (q - 1), 1 / q


def bundle_adjust(cameras, xy, weights, X, *, shared_focal=False, free_principal_point=False,
                  distortion=False, loss: str = "soft_l1", f_scale: float = 2.0,
                  max_iterations: int = 50, tol: float = 1e-9, focal_range=None,
                  damping: float = 1e-3, penalty=None):
    """Refine pinhole cameras and 3-D points to minimise the robust reprojection error.

    Parameters
    ----------
    cameras : list of PinholeCamera, length F
        Starting cameras (``dist`` k1, k2 are refined when ``distortion``).
    xy : ndarray, shape (F, N, 2)
        Observations (px, x right, y down), NaN = unobserved.
    weights : ndarray, shape (F, N)
        Observation weights (e.g. confidence), 0 = unused.
    X : ndarray, shape (N, 3)
        Starting points (finite) in the cameras' world frame.
    shared_focal, free_principal_point, distortion : bool
        One focal length for all cameras; refine the principal point; refine k1, k2.
    loss : {"soft_l1", "cauchy", "linear"}
    f_scale : float
        Scale of the robust loss (px).
    max_iterations : int
    tol : float
        Stop when an accepted step lowers the cost by less than this fraction (the iterations
        converge linearly, about x0.3 a step with the robust loss).
    focal_range : array-like, shape (2,) or (F, 2), optional
        Bounds (px) the focal lengths are kept in (a guard against a focal length collapsing
        towards 0 or running off to infinity in a poorly determined scene).
    damping : float
        Initial Levenberg-Marquardt damping (relative to the diagonal); a start already near the
        minimum (a converged subset's cameras) takes Gauss-Newton steps with a small one.
    penalty : object, optional
        A term added to the cost (px^2), such as
        :class:`factorcap.capture.selfcal.rigid_pp.RigidLengthPenalty`: ``penalty.cost(par, X)``
        and ``penalty.normal(par, X, T, X0)``, the Gauss-Newton matrix (n, n) and gradient (n,) over
        the camera parameters, with the points following the cameras as ``dX_q = T_q dc + X0_q``
        (``T`` (N, 3, n), ``X0`` (N, 3): the points' own Gauss-Newton elimination).

    Returns
    -------
    cameras : list of PinholeCamera
    X : ndarray, shape (N, 3)
    cost : float
        Mean robust cost per used observation (px^2) at the solution.
    """
    par = _Params(cameras, shared_focal, free_principal_point, distortion, focal_range)
    par.f = np.clip(par.f, par.focal_range[:, 0], par.focal_range[:, 1])
    use = np.isfinite(xy).all(axis=2) & (weights > 0)
    cam, pt = np.nonzero(use)
    by_cam = [slice(a, b) for a, b in zip(np.searchsorted(cam, np.arange(par.F)),
                                          np.searchsorted(cam, np.arange(par.F), side="right"))]
    obs = xy[cam, pt]
    wc = weights[cam, pt]
    X = np.array(X, dtype=np.float64)
    N, n = X.shape[0], par.n

    def cost_of(par_, X_):
        u, z = _project(par_, cam, X_[pt], by_cam=by_cam)
        e2 = np.sum((u - obs) ** 2, axis=1)
        rho, _ = _robust(np.where(np.isfinite(e2), e2, 1e30), loss, f_scale)
        return float(np.sum(wc * rho)) + (0.0 if penalty is None else penalty.cost(par_, X_))

    cost = cost_of(par, X)
    lam = float(damping)
    for _ in range(max_iterations):
        u, z, Jc, Jp = _project(par, cam, X[pt], jac=True, by_cam=by_cam)
        e = u - obs
        _, irls = _robust(np.sum(e * e, axis=1), loss, f_scale)
        w = wc * irls
        # normal equations: U (n, n), V (N, 3, 3), W (N, n, 3), gradients
        U = np.zeros((n, n))
        gc = np.zeros(n)
        Wt = np.zeros((n, N, 3))  # W^T of the Schur step, camera parameter first: (n, 3N) free
        Jpw = Jp * w[:, None, None]
        JpJp = Jpw.transpose(0, 2, 1) @ Jp  # (n_obs, 3, 3)
        Jpe = (Jpw.transpose(0, 2, 1) @ e[..., None])[..., 0]  # (n_obs, 3)
        Vb = np.zeros((N, 3, 3))
        gp = np.zeros((N, 3))
        for i, s in enumerate(by_cam):  # a camera sees a point once: plain fancy-index sums
            ix = par.idx[i]
            Jci = Jc[s]
            Jw = Jci * w[s][:, None, None]
            A, Aw = Jci.reshape(-1, ix.size), Jw.reshape(-1, ix.size)
            U[np.ix_(ix, ix)] += Aw.T @ A
            gc[ix] += Aw.T @ e[s].ravel()
            ps = pt[s]
            block = (Jw.transpose(0, 2, 1) @ Jp[s]).transpose(1, 0, 2)  # (p, n_i, 3)
            if np.all(np.diff(ix) == 1):  # the camera's own columns: a slice (no shared focal)
                Wt[ix[0]:ix[-1] + 1, ps, :] += block
            else:
                Wt[ix[:, None], ps[None, :], :] += block
            Vb[ps] += JpJp[s]
            gp[ps] += Jpe[s]
        Wflat = Wt.reshape(n, -1)
        if penalty is not None:
            V0 = _inv3(Vb + 1e-12 * np.eye(3))
            Hp, gpen = penalty.normal(par, X, -(V0 @ Wt.transpose(1, 2, 0)), -(V0 @ gp[..., None])[..., 0])
            U, gc = U + Hp, gc + gpen
        improved = False
        for _ in range(10):
            Ud = U + lam * np.diag(np.diag(U) + 1e-9 * np.trace(U) / n)
            Vd = Vb + lam * (Vb * np.eye(3) + 1e-12 * np.eye(3))
            Vinv = _inv3(Vd)
            WV = (Wt[:, :, None, :] @ Vinv).reshape(n, -1)  # W V^-1, (n, 3N)
            S = Ud - WV @ Wflat.T
            rhs = gc - WV @ gp.ravel()
            try:
                dc = np.linalg.solve(S, -rhs)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            dp = -(Vinv @ (gp + (dc @ Wflat).reshape(N, 3))[..., None])[..., 0]
            par_new, X_new = par.update(dc), X + dp
            c_new = cost_of(par_new, X_new)
            if np.isfinite(c_new) and c_new < cost:
                rel = (cost - c_new) / max(cost, 1e-300)
                par, X, cost = par_new, X_new, c_new
                lam = max(lam / 5, 1e-9)
                improved = True
                break
            lam *= 10
        if not improved or rel < tol:
            break
    return par.cameras(), X, cost / max(cam.size, 1)
