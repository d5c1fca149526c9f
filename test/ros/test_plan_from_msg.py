"""Excitation plans survive their message: multisine, stepped sine and chirp (ros/topics.py)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

from fracmon_ros.core.errors import InputDataError  # noqa: E402
from fracmon_ros.core.measurement.excitation import (  # noqa: E402
    LogChirp,
    SteppedSine,
    design_multisine,
)
from fracmon_ros.ros.topics import plan_from_msg, plan_msg  # noqa: E402

LINES = 10 ** (np.arange(13) / 5 - 0.8)


@pytest.mark.parametrize(("plan", "kind"), [
    (design_multisine(LINES, 0.01), "multisine"),
    (SteppedSine(LINES, np.ones(13), np.full(13, 4.0), np.full(13, 2.0), 0.01), "stepped_sine"),
    (SteppedSine(LINES, np.ones(13), np.full(13, 2.5), np.full(13, 0.75), 0.002),
     "stepped_sine"),
    (LogChirp(0.158, 39.8, 400.0, 1.5, 0.01), "chirp"),
])
def test_round_trip(plan, kind):
    assert plan_from_msg(plan_msg(plan, kind, 7)) == plan


def test_refusals_name_the_problem():
    msg = plan_msg(LogChirp(0.158, 39.8, 400.0, 1.5, 0.01), "chirp")
    msg.samples_per_period += 1
    with pytest.raises(InputDataError, match="samples per period"):
        plan_from_msg(msg)
    msg = plan_msg(design_multisine(LINES, 0.01), "multisine")
    msg.kind = 9
    with pytest.raises(InputDataError, match="plan kind 9"):
        plan_from_msg(msg)
    msg = plan_msg(design_multisine(LINES, 0.01), "multisine")
    msg.sample_period = -1.0
    with pytest.raises(InputDataError, match="sample period"):
        plan_from_msg(msg)
