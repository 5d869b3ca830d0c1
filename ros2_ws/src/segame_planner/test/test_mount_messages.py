"""The evaluate service's site comes from the mounts it is given: their specs and pan schedules, checked by field."""

import math

import numpy as np
import pytest
from segame_common.time_conversions import time_from_seconds
from segame_msgs.msg import AttackerPath
from segame_planner.bilevel import straight_path
from segame_planner.conversions import mounts_message, same_detection, site_for_mounts
from segame_planner.defender import random_placement
from segame_planner.model import cumulative_hazard
from segame_planner.site import bundled_site, load_site
from std_msgs.msg import Header

EPOCH = 1_800_000_000.0  # [s] UTC


@pytest.fixture(scope="module")
def plan():
    site = load_site(bundled_site("case_study"))
    positions = random_placement(site, np.random.default_rng(3))
    mounts = list(mounts_message(site, positions, EPOCH, Header(frame_id="map"), "p").mounts)
    path = AttackerPath(launch_time=time_from_seconds(EPOCH + site.mission.launch_offset))
    return site, positions, mounts, path


def test_the_plans_own_mounts_describe_the_plans_site(plan):
    site, _, mounts, path = plan
    assert same_detection(site_for_mounts(site, mounts, path, EPOCH), site)


def test_a_mounts_schedule_and_spec_are_the_ones_evaluated(plan):
    """A slower sweep on one camera and a later launch change J as the model says, sensor by sensor."""
    site, positions, mounts, path = plan
    j = next(i for i, s in enumerate(site.sensors) if s.directional)
    mounts[j].schedule.period *= 2.0
    late = AttackerPath(launch_time=time_from_seconds(EPOCH + site.mission.launch_offset + 7.0))
    described = site_for_mounts(site, mounts, late, EPOCH)
    mounts[j].schedule.period /= 2.0
    assert described.sensors[j].period == 2.0 * site.sensors[j].period
    assert described.mission.launch_offset == pytest.approx(site.mission.launch_offset + 7.0, abs=1e-6)
    line = straight_path(site)
    assert cumulative_hazard(line, positions, described) != pytest.approx(cumulative_hazard(line, positions, site))


@pytest.mark.parametrize("field,value,words", [
    ("schedule.period", math.nan, "schedule.period: must be a finite number"),
    ("schedule.period", 0.0, "schedule.period: must be > 0"),
    ("spec.range", -1.0, "spec.range: must be > 0"),
    ("spec.peak_detection", 2.0, "spec.peak_detection: must be <= 0.999"),
    ("spec.sigma", 0.5, "spec.sigma: 0.5 differs from mounts[0]"),
])
def test_a_bad_mount_field_is_named(plan, field, value, words):
    site, _, mounts, path = plan
    j = next(i for i, s in enumerate(site.sensors) if s.directional and i > 0)
    part, name = field.split(".")
    holder = getattr(mounts[j], part)
    before = getattr(holder, name)
    setattr(holder, name, value)
    try:
        with pytest.raises(ValueError, match=f"mounts\\[{j}\\]") as err:
            site_for_mounts(site, mounts, path, EPOCH)
    finally:
        setattr(holder, name, before)
    assert words in str(err.value)
