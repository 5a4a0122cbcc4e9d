"""Unit quaternions and rotation vectors: the few maps orientation primitives need.

Conventions: quaternions are scalar first, ``q = (w, x, y, z)``, multiplied with the
Hamilton product, and act on vectors as ``q v q*`` (so ``q = (cos(theta/2),
sin(theta/2) u)`` turns by theta about the unit axis u, right-handed). A rotation vector
``v = theta u`` is the logarithm of the rotation; ``||v|| = theta`` is the geodesic
distance of the rotation from the identity on SO(3) (the angle of ``R``), and Exp maps
the open ball ``||v|| < pi`` diffeomorphically onto SO(3) minus the rotations by pi.

Arrays are (..., 4) for quaternions and (..., 3) for rotation vectors; every function
works on one or many.
"""

from __future__ import annotations

import numpy as np


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a b``, shape (..., 4)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conjugate(q: np.ndarray) -> np.ndarray:
    """``q*``, the inverse of a unit quaternion, shape (..., 4)."""
    q = np.asarray(q, float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def exp(v: np.ndarray) -> np.ndarray:
    """The unit quaternion of the rotation vector v (Exp), shape (..., 4).

    ``(cos(theta/2), sin(theta/2)/theta v)``, with the series of sin(x)/x near 0 so that
    tiny rotations keep full relative precision.
    """
    v = np.asarray(v, float)
    theta = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * theta
    # sin(half)/theta = 0.5 sinc(half): numpy's sinc is sin(pi x)/(pi x)
    k = 0.5 * np.sinc(half / np.pi)
    return np.concatenate([np.cos(half), k * v], axis=-1)


def log(q: np.ndarray) -> np.ndarray:
    """The rotation vector of a unit quaternion (Log, principal: ``||v|| <= pi``),
    shape (..., 3). q and -q give the same rotation vector."""
    q = np.asarray(q, float)
    q = np.where(q[..., :1] < 0, -q, q)  # the same rotation, w >= 0: angle <= pi
    w, u = q[..., :1], q[..., 1:]
    s = np.linalg.norm(u, axis=-1, keepdims=True)
    theta = 2.0 * np.arctan2(s, w)
    # v = theta / s * u; theta/s -> 2/w as s -> 0 (and w -> 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(s > 1e-12, theta / np.where(s > 1e-12, s, 1.0), 2.0 / w)
    return k * u


def angle(q: np.ndarray) -> np.ndarray:
    """Rotation angle in [0, pi] of unit quaternions, shape (...)."""
    q = np.asarray(q, float)
    return 2.0 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), np.abs(q[..., 0]))


def to_chart(q: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Rotation vector of q relative to `centre` in the world frame: ``Log(q centre*)``,
    shape (..., 3); its norm is the geodesic distance of q from `centre`."""
    return log(multiply(q, conjugate(centre)))


def from_chart(v: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """The inverse of `to_chart` on ``||v|| < pi``: ``Exp(v) centre``, shape (..., 4)."""
    return multiply(exp(v), np.broadcast_to(np.asarray(centre, float), np.shape(v)[:-1] + (4,)))


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions, shape (..., 3, 3)."""
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w >= 0) of rotation matrices, shape (..., 4) (Shepperd's choice of
    the largest diagonal term, for accuracy near every angle)."""
    R = np.asarray(R, float)
    tr = np.trace(R, axis1=-2, axis2=-1)
    cand = np.stack([tr, R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], -1)
    k = np.argmax(cand, axis=-1)
    q = np.empty(R.shape[:-2] + (4,))
    r = lambda i, j: R[..., i, j]  # noqa: E731  (reads like the formulas)
    for idx, (a, b, c, d) in enumerate([
            (1 + tr, r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1)),
            (r(2, 1) - r(1, 2), 1 + 2 * r(0, 0) - tr, r(0, 1) + r(1, 0), r(0, 2) + r(2, 0)),
            (r(0, 2) - r(2, 0), r(0, 1) + r(1, 0), 1 + 2 * r(1, 1) - tr, r(1, 2) + r(2, 1)),
            (r(1, 0) - r(0, 1), r(0, 2) + r(2, 0), r(1, 2) + r(2, 1), 1 + 2 * r(2, 2) - tr)]):
        vals = np.stack(np.broadcast_arrays(a, b, c, d), -1)
        big = np.sqrt(np.maximum(vals[..., idx], 1e-300))
        q = np.where((k == idx)[..., None], vals / (2.0 * big[..., None]), q)
    return np.where(q[..., :1] < 0, -q, q)


def left_jacobian(v: np.ndarray) -> np.ndarray:
    """``J(v)`` with ``omega = J(v) dv/dt`` for ``R = Exp(v) R0`` (omega in the world frame),
    shape (..., 3, 3): ``I + (1 - cos t)/t^2 [v] + (t - sin t)/t^3 [v]^2``, t = ||v||."""
    v = np.asarray(v, float)
    t = np.linalg.norm(v, axis=-1)[..., None, None]
    K = skew(v)
    small = t < 1e-4
    ts = np.where(small, 1.0, t)
    a = np.where(small, 0.5 - t**2 / 24, (1 - np.cos(ts)) / ts**2)
    b = np.where(small, 1.0 / 6 - t**2 / 120, (ts - np.sin(ts)) / ts**3)
    return np.eye(3) + a * K + b * (K @ K)


def skew(v: np.ndarray) -> np.ndarray:
    """``[v]``, the matrix of ``u -> v x u``, shape (..., 3, 3)."""
    x, y, z = np.moveaxis(np.asarray(v, float), -1, 0)
    o = np.zeros_like(x)
    return np.stack([np.stack([o, -z, y], -1), np.stack([z, o, -x], -1),
                     np.stack([-y, x, o], -1)], -2)
