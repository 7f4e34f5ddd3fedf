"""Simulated users: a user who has arrived lets go of the stick, whatever their impairment."""

from __future__ import annotations

import numpy as np
import pytest

from sim.users import ARRIVED, DriftUser, IdealUser, JerkyUser

GOAL = np.array([28.0, 0.0])


@pytest.mark.parametrize("make", [lambda b: DriftUser(b, -0.3),
                                  lambda b: JerkyUser(b, np.array([0.0]), np.array([100.0]), np.array([1.0]), 0.6)])
def test_an_arrived_user_releases_the_stick(make):
    """After the goal of assisted_corridor_drift the drift was still added to the released
    stick: the raw command flipped between -0.3 and 0.7 rad/s and the chair crept about."""
    user = make(IdealUser(GOAL))
    for offset in (0.0, 0.1, ARRIVED * 0.99):
        pose = np.array([GOAL[0] - offset, 0.0, 0.2])
        np.testing.assert_array_equal(user.intended(10.0, pose), [0.0, 0.0])


def test_a_driving_user_keeps_the_drift():
    base = IdealUser(GOAL)
    pose = np.array([5.0, 0.1, 0.0])
    np.testing.assert_allclose(DriftUser(base, -0.3).intended(0.0, pose), base.intended(0.0, pose) + [0.0, -0.3])
