"""The plan's camera views as the tracker reads them (a cued track is coasted while its bearing fits in one)."""

import math

import pytest
from segame_msgs.msg import SensorMount, SensorMountArray, SensorSpec
from segame_tracker.conversions import views_from_plan
from segame_tracker.tracker import FULL_VIEW


def test_a_directional_mount_gives_its_fov_and_an_omni_or_unstated_one_bounds_nothing():
    plan = SensorMountArray(mounts=[SensorMount(sensor_id="ptz", spec=SensorSpec(fov=math.radians(30.0))),
                                    SensorMount(sensor_id="radar", spec=SensorSpec(kind=SensorSpec.KIND_OMNI)),
                                    SensorMount(sensor_id="bare")])
    assert views_from_plan(plan) == {"ptz": pytest.approx(math.radians(30.0)), "radar": FULL_VIEW,
                                     "bare": FULL_VIEW}


@pytest.mark.parametrize("fov", [math.nan, -0.1, 7.0])
def test_a_view_that_is_no_angle_is_refused_naming_the_field(fov):
    plan = SensorMountArray(mounts=[SensorMount(sensor_id="ptz", spec=SensorSpec(fov=fov))])
    with pytest.raises(ValueError, match=r"mounts\[0\]\.spec\.fov"):
        views_from_plan(plan)
