"""GIVEN random attitudes THEN quadlib.frames, the only place the paper's z-up frames meet
MAVLink's NED/FRD, agrees with scipy.spatial.transform.Rotation (an independent
implementation): the quaternion conversions are R_NED_ENU · R · R_FLU_FRD, the ZYX Euler
angles and the rotation matrix are scipy's, and vectors map as the README says."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadlib import frames

R_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])   # ENU vector → NED
R_FLU_FRD = np.diag([1.0, -1.0, -1.0])                                        # FRD vector → FLU

rng = np.random.default_rng(2017)
ATTITUDES = [Rotation.random(random_state=rng) for _ in range(200)]


def wxyz(r: Rotation) -> tuple:
    x, y, z, w = r.as_quat()
    return (w, x, y, z)


def scipy_rotation(q_wxyz) -> Rotation:
    w, x, y, z = q_wxyz
    return Rotation.from_quat([x, y, z, w])


@pytest.mark.parametrize("k", range(0, 200, 7))
def test_enu_flu_quaternion_to_ned_frd_is_the_two_frame_changes(k):
    r = ATTITUDES[k]
    got = scipy_rotation(frames.quat_enu_flu_to_ned_frd(*wxyz(r))).as_matrix()
    want = R_NED_ENU @ r.as_matrix() @ R_FLU_FRD
    assert got == pytest.approx(want, abs=1e-12)
    back = frames.quat_ned_frd_to_enu_flu(*frames.quat_enu_flu_to_ned_frd(*wxyz(r)))
    assert scipy_rotation(back).as_matrix() == pytest.approx(r.as_matrix(), abs=1e-12)
    assert sum(c * c for c in back) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("k", range(0, 200, 7))
def test_euler_zyx_and_rotation_matrix_are_scipys(k):
    r = ATTITUDES[k]
    yaw, pitch, roll = r.as_euler("ZYX")
    assert frames.euler_zyx_from_quat(*wxyz(r)) == pytest.approx((roll, pitch, yaw), abs=1e-9)
    assert np.reshape(frames.rotation_from_quat(*wxyz(r)), (3, 3)) == pytest.approx(r.as_matrix(), abs=1e-12)
    q = frames.quat_from_euler_zyx(roll, pitch, yaw)
    assert scipy_rotation(q).as_matrix() == pytest.approx(r.as_matrix(), abs=1e-12)


def test_a_yaw_of_90_degrees_points_the_nose_north_in_both_frames():
    q_enu = frames.quat_from_euler_zyx(0.0, 0.0, np.pi / 2)   # z-up yaw: from East towards North
    nose_enu = scipy_rotation(q_enu).apply([1.0, 0.0, 0.0])
    assert nose_enu == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    nose_ned = scipy_rotation(frames.quat_enu_flu_to_ned_frd(*q_enu)).apply([1.0, 0.0, 0.0])
    assert nose_ned == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)   # North


def test_vectors_and_rates_map_axis_by_axis():
    assert frames.pos_enu_to_ned(1.0, 2.0, 3.0) == (2.0, 1.0, -3.0)
    assert frames.pos_ned_to_enu(2.0, 1.0, -3.0) == (1.0, 2.0, 3.0)
    assert frames.rates_flu_to_frd(0.1, 0.2, 0.3) == (0.1, -0.2, -0.3)
    assert frames.rates_frd_to_flu(0.1, -0.2, -0.3) == (0.1, 0.2, 0.3)
    v = rng.normal(size=3)
    assert frames.pos_enu_to_ned(*v) == pytest.approx(R_NED_ENU @ v, abs=0)
    assert frames.rates_flu_to_frd(*v) == pytest.approx(R_FLU_FRD @ v, abs=0)
