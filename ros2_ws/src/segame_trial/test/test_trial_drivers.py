"""The trial's drivers can pan as fast as the bundled sites' sweeps: their calibration is the sim camera's, whose
top speed level covers every directional camera's sweep rate 4 |half_sweep| / period (the case study's reach
10 deg/s; the RLC-823A defaults a driver falls back to without a calibration file stop at 7.8)."""

import json
import math

import pytest
import yaml
from segame_planner.site import bundled_site, load_site
from segame_trial.run import FlightSettings, camera_templates


def driver_template(tmp_path) -> dict:
    credentials = tmp_path / "camera.yaml"
    credentials.write_text("username: admin\npassword: x\n")
    ptz, _ = camera_templates(tmp_path, credentials, FlightSettings())
    return yaml.safe_load(ptz.read_text())["/**"]["ros__parameters"]


@pytest.mark.parametrize("site_name", ["case_study", "airfield"])
def test_the_drivers_top_speed_covers_every_sweep(tmp_path, site_name):
    params = driver_template(tmp_path)
    calibration = json.loads(open(params["calibration_file"]).read())
    top = max(calibration["speeds"])  # [deg/s]
    site = load_site(bundled_site(site_name))
    rates = {s.id: math.degrees(4.0 * abs(s.half_sweep) / s.period) for s in site.sensors if s.directional}
    assert rates and max(rates.values()) <= top, (rates, top)
    assert params["pan_clockwise"] is True
