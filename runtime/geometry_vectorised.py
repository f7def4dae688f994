"""The geometry of :mod:`runtime.geometry` over many samples at once (leading axis = sample).

Used by the batch simulator, which evaluates device samples in small vectorised batches. Each
function computes the same quantity as its scalar counterpart, equal to it up to floating-point
rounding (the tests compare them to 1e-9).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from runtime.geometry import Array, Screen


def dot(a: Array, b: Array) -> Array:
    """Row-wise dot products of ``(n, 3)`` arrays (either may be a single ``(3,)`` vector)."""
    return np.asarray((a * b).sum(axis=-1))


def normalise(a: Array) -> Array:
    """Each row scaled to unit length."""
    return np.asarray(a / np.linalg.norm(a, axis=-1, keepdims=True))


def matvec(m: Array, v: Array) -> Array:
    """``m[i] @ v[i]`` for ``(n, 3, 3)`` matrices and ``(n, 3)`` (or one ``(3,)``) vectors."""
    if v.ndim == 1:
        return np.asarray(np.einsum("nij,j->ni", m, v))
    return np.asarray(np.einsum("nij,nj->ni", m, v))


def quat_to_matrix_many(q: Array) -> Array:
    """Rotation matrices of ``(n, 4)`` quaternions (x, y, z, w), normalised first."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    s = 2.0 / (x * x + y * y + z * z + w * w)
    return np.stack(
        [
            np.stack([1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)], axis=-1),
            np.stack([s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)], axis=-1),
            np.stack([s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )


def matrix_to_quat_many(m: Array) -> Array:
    """Unit quaternions (x, y, z, w) with w >= 0 of ``(n, 3, 3)`` rotation matrices."""
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    tr = m00 + m11 + m22
    out = np.empty((m.shape[0], 4))
    cases = [
        tr > 0,
        (tr <= 0) & (m00 > m11) & (m00 > m22),
        (tr <= 0) & ~((m00 > m11) & (m00 > m22)) & (m11 > m22),
    ]
    cases.append(~(cases[0] | cases[1] | cases[2]))
    for k, mask in enumerate(cases):
        if not mask.any():
            continue
        a = m[mask]
        if k == 0:
            s = 2.0 * np.sqrt(a[:, 0, 0] + a[:, 1, 1] + a[:, 2, 2] + 1.0)
            q = (
                (a[:, 2, 1] - a[:, 1, 2]) / s,
                (a[:, 0, 2] - a[:, 2, 0]) / s,
                (a[:, 1, 0] - a[:, 0, 1]) / s,
                0.25 * s,
            )
        elif k == 1:
            s = 2.0 * np.sqrt(1.0 + a[:, 0, 0] - a[:, 1, 1] - a[:, 2, 2])
            q = (
                0.25 * s,
                (a[:, 0, 1] + a[:, 1, 0]) / s,
                (a[:, 0, 2] + a[:, 2, 0]) / s,
                (a[:, 2, 1] - a[:, 1, 2]) / s,
            )
        elif k == 2:
            s = 2.0 * np.sqrt(1.0 + a[:, 1, 1] - a[:, 0, 0] - a[:, 2, 2])
            q = (
                (a[:, 0, 1] + a[:, 1, 0]) / s,
                0.25 * s,
                (a[:, 1, 2] + a[:, 2, 1]) / s,
                (a[:, 0, 2] - a[:, 2, 0]) / s,
            )
        else:
            s = 2.0 * np.sqrt(1.0 + a[:, 2, 2] - a[:, 0, 0] - a[:, 1, 1])
            q = (
                (a[:, 0, 2] + a[:, 2, 0]) / s,
                (a[:, 1, 2] + a[:, 2, 1]) / s,
                0.25 * s,
                (a[:, 1, 0] - a[:, 0, 1]) / s,
            )
        out[mask] = np.stack(q, axis=-1)
    out = normalise(out)
    out[out[:, 3] < 0] *= -1.0
    return out


def look_rotation_many(forward: Array, up_hint: Array) -> Array:
    """:func:`runtime.geometry.look_rotation` for ``(n, 3)`` forward vectors and one up hint."""
    z = -normalise(forward)
    x = normalise(np.cross(up_hint, z))
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def to_world_m_many(screen: Screen, screen_mm: Array) -> Array:
    """``(n, 3)`` screen-mm points (z in front of the screen) in the motion-capture frame."""
    s = screen_mm / 1000.0
    return np.asarray(
        screen.origin_m + s[:, 0:1] * screen.x_axis + s[:, 1:2] * screen.y_axis + s[:, 2:3] * screen.normal
    )


def to_screen_mm_many(screen: Screen, world_m: Array) -> Array:
    """``(n, 3)`` motion-capture points in screen mm."""
    d = world_m - screen.origin_m
    return 1000.0 * np.stack([dot(d, screen.x_axis), dot(d, screen.y_axis), dot(d, screen.normal)], axis=-1)


def intersect_many(
    screen: Screen, origin_m: Array, direction: Array
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Rays ``(n, 3)`` against the screen plane: ``(points_mm (n, 3), distance_mm (n,), hit (n,))``;
    rows without a hit (parallel, behind, zero direction) have ``hit`` false and NaN values."""
    norm = np.linalg.norm(direction, axis=-1)
    ok = np.isfinite(norm) & (norm >= 1e-12)
    d = direction / np.where(ok, norm, 1.0)[:, None]
    denom = dot(d, screen.normal)
    ok &= np.abs(denom) >= 1e-9
    t = dot(screen.origin_m - origin_m, screen.normal) / np.where(ok, denom, 1.0)
    ok &= t > 0
    hit = to_screen_mm_many(screen, origin_m + t[:, None] * d)
    hit[:, 2] = 0.0
    hit[~ok] = np.nan
    return hit, np.where(ok, 1000.0 * t, np.nan), ok
