"""Compiled sensor ↔ TCP wrench transforms of the robot (the F/T sensor on the arm).

A wrench is [f (3,); m (3,)] [N; N m]. The sensor reads it in sensor axes about the sensor
origin; the laws use world axes about the TCP point: f = R_s f_s, m = R_s m_s + (p_s − p_t) × f
(so that J_sᵀ [f; R_s m_s] = J_tᵀ [f; m], virtual work), the primitives
:func:`vfix.geometry.primitives.t_wrench_to_world` / ``t_wrench_to_sensor``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vfix.geometry.primitives import (
    nb_wrench_sensor_to_world,
    nb_wrench_world_to_sensor,
    t_add,
    t_mat,
    t_mtv,
    t_mv,
    t_sub,
    t_vec,
    t_wrench_to_sensor,
    t_wrench_to_world,
)

__all__ = ["wrench_fk", "wrench_transform"]


@njit(cache=True)
def wrench_transform(Hs: np.ndarray, Ht: np.ndarray, w: np.ndarray, to_tcp: bool) -> np.ndarray:
    """Sensor wrench (sensor axes, about the sensor origin) <-> world wrench about the TCP.

    to_tcp: f = R_s f_s, m = R_s m_s + (p_s − p_t) × f. Otherwise the inverse. ``Hs``, ``Ht``
    (4, 4): the frames' homogeneous placements (the reference :func:`wrench_fk` is tested
    against; :class:`vfix.robot.Robot` uses :func:`wrench_fk`, which reads the joint
    placements directly). Returns the wrench (6,).
    """
    out = np.empty(6)
    R_s = np.ascontiguousarray(Hs[:3, :3])
    if to_tcp:
        nb_wrench_sensor_to_world(R_s, Hs[:3, 3], Ht[:3, 3], w, out)
    else:
        nb_wrench_world_to_sensor(R_s, Hs[:3, 3], Ht[:3, 3], w, out)
    return out


@njit(cache=True)
def wrench_fk(Rs_i, ts_i, Rt_i, tt_i, pl, w, to_tcp):  # type: ignore[no-untyped-def]
    """:func:`wrench_transform` from the placements of the frames' parent joints.

    ``Rs_i``, ``ts_i`` (``Rt_i``, ``tt_i``): ``data.oMi`` of the sensor's (TCP's) parent joint
    after ``forwardKinematics``; ``pl`` (24,): the sensor frame's placement in its joint
    (rotation row-major (9), translation (3) [m]), then the TCP frame's. Same formulas as
    ``updateFramePlacement`` (oMf = oMi · placement); the wrench transform is
    :func:`vfix.geometry.primitives.t_wrench_to_world` with R_s = Rs_i R_pl applied as two
    rotations. Returns the wrench (6,) [N; N m].
    """
    Rs = t_mat(Rs_i)
    R_pl = (pl[0], pl[1], pl[2], pl[3], pl[4], pl[5], pl[6], pl[7], pl[8])
    # p_s − p_t = (Rs_i t_pl,s + ts_i) − (Rt_i t_pl,t + tt_i)
    r = t_sub(
        t_add(t_mv(Rs, (pl[9], pl[10], pl[11])), t_vec(ts_i)),
        t_add(t_mv(t_mat(Rt_i), (pl[21], pl[22], pl[23])), t_vec(tt_i)),
    )
    if to_tcp:
        f, m = t_wrench_to_world(Rs, r, t_mv(R_pl, t_vec(w)), t_mv(R_pl, t_vec(w, 3)))
    else:
        f, m = t_wrench_to_sensor(Rs, r, t_vec(w), t_vec(w, 3))
        f, m = t_mtv(R_pl, f), t_mtv(R_pl, m)
    out = np.empty(6)
    for i in range(3):
        out[i] = f[i]
        out[3 + i] = m[i]
    return out
