"""`ptz_driver` processes against fake camera processes: schedule from the plan, faults, re-phasing, secrets."""

import math
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from harness import CAMERA_PASSWORD, start_fake_camera
from segame_common.pan_schedule import pan_angle
from segame_common.qos import PLAN_QOS, STATE_QOS
from segame_msgs.msg import PanSchedule, PtzState, SensorMount, SensorMountArray

PSI0, HALF, PERIOD = math.radians(90.0), math.radians(40.0), 32.0  # 5 deg/s sweep
HOME = math.radians(270.0)  # camera pan 0 looks along -y; the sweep centre is at camera pan 180 deg






def driver_params(tmp_path: Path, url: str, creds: Path, camera="cam1", backend="reolink", **extra) -> Path:
    params = {"camera_id": camera, "backend": backend, "address": url, "credentials_file": str(creds),
              "home_heading": HOME, "request_timeout": 0.4, "backoff_base": 0.3, "backoff_max": 2.0,
              "auth_retry": 60.0, **extra}
    path = tmp_path / f"{camera}.yaml"
    path.write_text(yaml.safe_dump({"ptz_driver": {"ros__parameters": params}}))
    return path


def wrap_deg(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def collect_for(ros, box, seconds):
    start = len(box)
    ros.spin_until(lambda: False, timeout=seconds)
    return box[start:]


def fault(url, mode, seconds=0.0, delay=2.0):
    httpx.post(f"{url}/__fault", json={"mode": mode, "seconds": seconds, "delay": delay})


def settled(ros, box, timeout=25.0, within_deg=3.0, hold=2.0):
    """Wait until the link is up and |tracking error| < within_deg for `hold` seconds; return the wait."""
    t0 = time.monotonic()
    good_since = None
    while time.monotonic() - t0 < timeout:
        ros.spin_until(lambda: False, timeout=0.1)
        m = box[-1] if box else None
        ok = m is not None and m.link_status == PtzState.LINK_UP and m.measured_valid and \
            abs(math.degrees(m.tracking_error)) < within_deg
        good_since = (good_since or time.monotonic()) if ok else None
        if good_since and time.monotonic() - good_since >= hold:
            return time.monotonic() - t0
    raise AssertionError(f"not back on schedule within {timeout} s; last state: {box[-1] if box else None}")


def stamp_rate(messages) -> float:
    """Messages per second by their own header stamps (the driver's clock when it published them)."""
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in messages])
    return (len(stamps) - 1) / max(np.ptp(stamps), 1e-9) if len(stamps) > 1 else 0.0


def outage(ros, states, url: str, mode: str, delay: float = 0.0, after: float = 1.5,
           deadline: float = 120.0) -> list:
    """The camera in fault `mode` until the driver's state says the link is not up, then `after` s more, then
    back; the states published meanwhile. The fault lasts as long as the driver takes to see it: a loaded host
    makes it longer, not missed; only a driver that never sees it reaches `deadline`."""
    before = len(states)
    fault(url, mode, 0.0, delay)  # until ended below
    seen = ros.spin_until(lambda: any(m.link_status != PtzState.LINK_UP for m in states[before:]), timeout=deadline)
    if seen:
        collect_for(ros, states, after)
    fault(url, "none")
    assert seen, f"{mode} went unnoticed in {deadline:.0f} s"
    return states[before:]


def survive_faults(ros, states, url, seconds, within_deg):
    """Each fault mode in turn: state keeps flowing as fast as with the link up (a camera that fails or hangs
    does not hold up publishing), the link is seen down, then the camera is back on the schedule (re-phased)
    within 30 s. The faults are timed: a slow fault ended as soon as the driver sees it can leave the camera
    stopped while the driver believes its last move in force (a late command executed after a newer one); the
    driver's resend of that move (stall.py) is judged by test_driver_core.py, not here."""
    for mode, delay in (("http500", 0.0), ("drop", 0.0), ("slow", 1.0), ("reboot", 0.0)):
        healthy = stamp_rate(states[-int(seconds * 10):])  # the last few seconds, link up, under the same load
        before = len(states)
        fault(url, mode, seconds, delay)
        during = collect_for(ros, states, seconds)
        assert stamp_rate(during) >= 0.9 * min(healthy, 10.0), f"state slowed during {mode}: {stamp_rate(during)} Hz"
        assert any(m.link_status != PtzState.LINK_UP for m in states[before:]), f"{mode} went unnoticed"
        assert all(not m.measured_valid for m in states[before:] if m.link_status != PtzState.LINK_UP)
        assert settled(ros, states, timeout=30, within_deg=within_deg) < 30, mode


def true_pan_samples(ros, url: str, seconds: float) -> np.ndarray:
    """(wall time [s], the fake camera's true pan [deg]) at about 10 Hz, read from its test hook, each timed by
    the camera when it read its axis: how late the test's own requests are served does not enter the truth."""
    rows = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        stats = httpx.get(f"{url}/__stats", timeout=2.0).json()
        rows.append((stats["pan_time"], stats["pan_deg"]))
        ros.spin_until(lambda: False, timeout=0.1)
    return np.array(rows)


# A truth sample judges the tracker only where the camera saw the driver's control loop live before it: position
# reads never further apart than LIVE_GAP (three 20 Hz ticks) over the LIVE_LOOKBACK before the sample (time for a
# tick that came late to be made good). A loaded host delays the driver's ticks; that is not a tracking fault, and
# the camera's own request log tells the two apart.
LIVE_GAP, LIVE_LOOKBACK = 0.15, 3.0  # [s]


def driver_live(times: np.ndarray, request_log: Path) -> np.ndarray:
    """Which of `times` [s, wall] had the driver reading the camera's position at least every LIVE_GAP over the
    LIVE_LOOKBACK before, by the fake's --request-log (the camera's clock, not the test's)."""
    reads = np.array([float(line.split()[0]) for line in request_log.read_text().splitlines()
                      if line.endswith(" GetPtzCurPos")])
    if len(reads) < 2:
        return np.zeros(len(times), dtype=bool)
    long_gap = np.diff(reads) > LIVE_GAP
    gap_from, gap_to = reads[:-1][long_gap], reads[1:][long_gap]
    live = (times - LIVE_LOOKBACK >= reads[0]) & (times - reads[np.clip(np.searchsorted(reads, times) - 1, 0, None)]
                                                  <= LIVE_GAP)
    for a, b in zip(gap_from, gap_to, strict=True):  # a gap anywhere inside the lookback
        live &= ~((times - LIVE_LOOKBACK < b) & (times > a))
    return live


def live_truth(ros, trace: Path, request_log: Path, epoch: float, least: float = 8.0, step: float = 2.0,
               deadline: float = 300.0):
    """True aim error [deg] (the fake's own pan against the schedule, converted here: the driver's estimate is not
    trusted) at the trace samples where the driver was live, gathered `step` s at a time from now until they cover
    `least` seconds, span 30 deg and reach a planned extreme; (errors, planned angles, seconds gathered). A loaded
    host that keeps the driver from being live makes this take longer, not fail: only a driver never live in
    `deadline` s gets there."""
    start = time.time()
    while True:
        ros.spin_until(lambda: False, timeout=step)
        gathered = time.time() - start
        complete = trace.read_text().split("\n")[:-1]  # the last piece may be a row still being written
        truth = np.array([[float(x) for x in line.split()] for line in complete]).reshape(-1, 2)
        truth = truth[truth[:, 0] >= start]
        planned = np.degrees(pan_angle(truth[:, 0] - epoch, PSI0, HALF, PERIOD))
        live = driver_live(truth[:, 0], request_log)
        planned_live = planned[live]
        covered = len(planned_live) / 50.0  # [s] at the trace's 50 Hz
        across = len(planned_live) and np.ptp(planned_live) > 30.0 and \
            np.any(np.abs(planned_live - np.degrees(PSI0)) > np.degrees(HALF) - 2.0)
        if (covered >= least and across) or gathered >= deadline:
            errors = wrap_deg(np.degrees(HOME - np.radians(truth[live, 1])) - planned_live)
            return errors, planned_live, gathered


def ptz_calibrate(tmp_path: Path, url: str, creds: Path) -> Path:
    """The real ptz_calibrate process against the camera; the calibration file it writes."""
    import subprocess

    from harness import executable

    out = tmp_path / "measured.json"
    run = subprocess.run([str(executable("segame_ptz", "ptz_calibrate")), "--camera-id", "cam1", "--address", url,
                          "--credentials-file", str(creds), "--run-seconds", "1.5", "--levels", "3",
                          "--up-to-speed", "6.5",
                          "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    return out


def test_driver_follows_the_plan_and_survives_faults(processes, ros, tmp_path, creds):
    # a camera unlike the driver's nominal figures (20 counts/deg, 1.5-7.8 deg/s, 50 ms, 1.09 s coast), measured
    # by ptz_calibrate over HTTP: the driver only aims right with what calibration found
    trace, requests = tmp_path / "pan-trace.txt", tmp_path / "requests.log"
    url = start_fake_camera(processes, "fake_reolink", creds, "--latency", "0.08", "--counts-per-degree", "16",
                            "--speed-per-level", "1.55", "--coast-time", "0.3", "--pan-trace", str(trace),
                            "--request-log", str(requests))
    measured = ptz_calibrate(tmp_path, url, creds)  # levels 3-5 (4.65-7.75 deg/s): one each side of the sweep's
    # calibration leaves the camera far out on its range: a reboot re-homes it near the sweep's centre, where the
    # sweep passes a few seconds on, once the driver is up
    fault(url, "reboot", 0.1)
    epoch = float(int(time.time()) + 4)
    plan = SensorMountArray(plan_id="plan-7", mounts=[SensorMount(
        sensor_id="cam1", schedule=PanSchedule(psi0=PSI0, half_sweep=HALF, period=PERIOD, epoch=Time(sec=int(epoch))))])
    pub = ros.node.create_publisher(SensorMountArray, "/segame/plan/mounts", PLAN_QOS)
    pub.publish(plan)  # latched: the driver starting later still gets it
    driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, url, creds, calibration_file=str(measured)))
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    driver.wait_for_output(r"plan plan-7: psi0", timeout=120)  # deadlines for a hang, not for a loaded host
    settled(ros, states, timeout=120)

    before = len(states)
    aim, planned, gathered = live_truth(ros, trace, requests, epoch)  # the states keep coming meanwhile
    window = states[before:]
    assert stamp_rate(window) >= 10.0
    assert all(m.plan_id == "plan-7" for m in window)
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in window])
    expected = np.degrees(pan_angle(stamps - epoch, PSI0, HALF, PERIOD))
    np.testing.assert_allclose(wrap_deg(np.degrees([m.commanded_pan for m in window]) - expected), 0.0, atol=1e-4)
    assert len(planned), f"the driver was never live (a position read every 0.15 s for 3 s) in {gathered:.0f} s"
    assert np.ptp(planned) > 30.0 and np.any(np.abs(planned - np.degrees(PSI0)) > np.degrees(HALF) - 2.0), \
        f"the driver was live for {len(planned) / 50.0:.1f} s of {gathered:.0f} s, not across a turn"
    rms = float(np.sqrt(np.mean(aim ** 2)))
    print(f"true aim {rms:.3f} deg RMS, {np.max(np.abs(aim)):.3f} deg max over {len(aim)} samples (driver live) of "
          f"{gathered:.0f} s")
    assert rms < 1.0 and np.max(np.abs(aim)) < 3.0, f"true aim {rms:.2f} deg RMS, {np.max(np.abs(aim)):.2f} max"

    survive_faults(ros, states, url, seconds=3.0, within_deg=3.0)
    assert "re-phasing onto the schedule" in driver.output

    logins = httpx.get(f"{url}/__stats").json()["logins"]
    fault(url, "expire_tokens")  # silent session loss: the client logs in again, tracking continues
    settled(ros, states, timeout=10)
    assert httpx.get(f"{url}/__stats").json()["logins"] > logins

    assert CAMERA_PASSWORD not in driver.output
    assert driver.stop() == 0
    stats = httpx.get(f"{url}/__stats").json()
    assert stats["sessions"] == 0 and stats["logouts"] >= 1  # logged out on shutdown


def test_onvif_driver_with_parameter_schedule(processes, ros, tmp_path, creds):
    url = start_fake_camera(processes, "fake_onvif", creds, "--fixed-level", "4")
    epoch = float(int(time.time()))
    # a 20 deg half-sweep at 2.5 deg/s: after the reboot fault re-homes the camera, its one speed (6.1 deg/s) catches
    # the sweep up within seconds (on the 40 deg, 5 deg/s sweep the catch-up took up to half a minute)
    params = driver_params(tmp_path, url, creds, camera="cam2", backend="onvif", schedule_source="parameters",
                           **{"schedule.psi0": PSI0, "schedule.half_sweep": HALF / 2, "schedule.period": PERIOD,
                              "schedule.epoch": epoch})
    processes.start("segame_ptz", "ptz_driver", params_file=params)
    states = ros.collect(PtzState, "/segame/ptz/cam2/state", STATE_QOS)
    settled(ros, states, timeout=40, within_deg=6.0)
    window = collect_for(ros, states, 8.0)
    errors = np.degrees([m.tracking_error for m in window if m.measured_valid])
    # one speed only (ONVIF on Reolink ignores the velocity): bang-bang tracking, looser than HTTP
    assert np.sqrt(np.mean(errors ** 2)) < 6.0
    survive_faults(ros, states, url, seconds=2.0, within_deg=6.0)


def test_session_cap_is_waited_out(processes, ros, tmp_path, creds):
    """Another client holds the camera's only session: the driver backs off (-5) and connects once it is free."""
    from segame_ptz.reolink import ReolinkClient

    url = start_fake_camera(processes, "fake_reolink", creds, "--max-sessions", "1")
    other = ReolinkClient(url, "admin", CAMERA_PASSWORD)
    other.connect()
    epoch = float(int(time.time()))
    params = driver_params(tmp_path, url, creds, schedule_source="parameters", session_retry=5.0,
                           **{"schedule.psi0": PSI0, "schedule.half_sweep": HALF, "schedule.period": PERIOD,
                              "schedule.epoch": epoch})
    driver = processes.start("segame_ptz", "ptz_driver", params_file=params)
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    driver.wait_for_output(r"session limit is reached \(-5\)", timeout=20)
    assert ros.spin_until(lambda: bool(states) and states[-1].link_status == PtzState.LINK_SESSIONS_FULL, timeout=5)
    assert "-5" in states[-1].link_detail
    other.close()
    settled(ros, states, timeout=30)
    assert httpx.get(f"{url}/__stats").json()["throttled_logins"] == 0


def test_wrong_password_is_one_error_not_a_login_storm(processes, ros, tmp_path, creds):
    url = start_fake_camera(processes, "fake_reolink", creds)
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("username: admin\npassword: 'not-the-password'\n")
    wrong.chmod(0o600)
    driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(tmp_path, url, wrong))
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    driver.wait_for_output(r"rejected the user name or password", timeout=20)
    ros.spin_until(lambda: False, timeout=6.0)
    assert states and states[-1].link_status == PtzState.LINK_AUTH_FAILED
    assert "retrying in" in states[-1].link_detail
    stats = httpx.get(f"{url}/__stats").json()
    assert stats["failed_logins"] == 1 and stats["throttled_logins"] == 0
    assert driver.output.count("rejected the user name or password") == 1
    assert driver.running()
    # the password is in no log, no argv and no environment of the driver process
    pid = driver.popen.pid
    for secret in (CAMERA_PASSWORD, "not-the-password"):
        assert secret not in driver.output
        assert secret.encode() not in Path(f"/proc/{pid}/cmdline").read_bytes()
        assert secret.encode() not in Path(f"/proc/{pid}/environ").read_bytes()


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return 0.0


def test_hostile_camera_costs_the_driver_a_backoff_not_the_process(processes, ros, tmp_path, creds):
    url = start_fake_camera(processes, "fake_reolink", creds, "--latency", "0.05")
    stop_deadline = 1.0  # [s] the Stop is tried again while the dribbling camera never answers it, this long
    driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, url, creds, schedule_source="parameters", stop_deadline=stop_deadline,
        **{"schedule.psi0": PSI0, "schedule.half_sweep": HALF, "schedule.period": PERIOD}))
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    settled(ros, states, timeout=40, within_deg=10.0, hold=1.0)
    for mode in ("bad_shape", "dribble", "huge"):
        healthy = stamp_rate(states[-20:])
        during = outage(ros, states, url, mode, delay=0.05, after=2.0)
        assert stamp_rate(during) >= 0.9 * min(healthy, 10.0), f"state slowed during {mode}: {stamp_rate(during)} Hz"
        assert any(m.link_status == PtzState.LINK_DOWN for m in during), f"{mode}: not link down"
        assert driver.running() and rss_mib(driver.popen.pid) < 400, (mode, rss_mib(driver.popen.pid))
        settled(ros, states, timeout=30, within_deg=10.0, hold=1.0)
    fault(url, "dribble", 30.0, delay=0.05)  # the driver must stop promptly even mid-exchange
    collect_for(ros, states, 1.0)
    t0 = time.monotonic()
    assert driver.stop() == 0
    # the tick in flight (one request_timeout, 0.4 s), then Stops until the deadline (the last one 0.4 s more), then
    # the process' exit: far less than the 30 s one exchange would take without its deadline, at any load
    assert time.monotonic() - t0 < stop_deadline + 5.0
    assert "Stop could not be sent in" in driver.output and "Traceback" not in driver.output


def test_unpinned_https_is_a_config_error_and_the_driver_stays_up(processes, ros, tmp_path, creds):
    driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, "https://127.0.0.1:9", creds))
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    driver.wait_for_output(r"tls_fingerprint", timeout=20)
    assert ros.spin_until(lambda: len(states) >= 10, timeout=10)
    assert states[-1].link_status == PtzState.LINK_CONFIG_ERROR and "tls_fingerprint" in states[-1].link_detail
    assert driver.running() and "Traceback" not in driver.output


@pytest.mark.parametrize("cause", ["lockout", "password_changed"])
def test_control_lost_at_token_renewal_stops_the_camera_first(processes, ros, tmp_path, creds, cause):
    """The camera refuses the renewal of a still-valid token: logins locked out (-105), or the password changed
    mid-run (-7). The driver sends Stop on the token it still holds before backing off, so the camera does
    not run on into its end stop (the fake's own pan, sampled for 4 s)."""
    burst = ("--login-burst", "1", "--login-cooldown", "120") if cause == "lockout" else ()
    url = start_fake_camera(processes, "fake_reolink", creds, "--lease", "4", *burst)
    driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, url, creds, schedule_source="parameters", **{"schedule.psi0": PSI0, "schedule.half_sweep": HALF,
                                                              "schedule.period": PERIOD}))
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    expected = PtzState.LINK_LOCKED_OUT if cause == "lockout" else PtzState.LINK_AUTH_FAILED
    if cause == "password_changed":
        driver.wait_for_output(r"link up", timeout=30)
        httpx.post(f"{url}/__password", json={"password": "changed-by-the-admin"})
    driver.wait_for_output(r"link (locked_out|auth_failed)", timeout=30)
    assert ros.spin_until(lambda: bool(states) and states[-1].link_status == expected, timeout=5)
    # (if the tracker's last command was already Stop, there was nothing to halt: the camera must be still anyway)
    time.sleep(2.0)  # the coast after Stop is over
    trace = true_pan_samples(ros, url, seconds=4.0)  # a camera left panning moves >= 6 deg in it
    after = httpx.get(f"{url}/__stats").json()
    assert np.ptp(trace[:, 1]) < 0.01, "the camera kept panning after control was lost"
    assert 1.0 < np.min(trace[:, 1]) and np.max(trace[:, 1]) < 354.0  # nowhere near an end stop
    refused = after["throttled_logins"] if cause == "lockout" else after["failed_logins"]
    assert refused == 1  # one refused renewal, no retry storm


def test_uncalibrated_driver_says_so_and_sees_the_camera_differ(processes, ros, tmp_path, creds):
    """No calibration file on a camera of 16 counts/deg (nominal: 20): the observed speed shows the picture is
    wrong (ERROR, speed ratio near 16/20). (The WARN for nominal figures lasts only the ~3 s of motion before
    this verdict, shorter than a loaded host's discovery: a driver that never sees a mismatch shows it, in
    test_commissioned_params_block_is_loaded_as_is.)"""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    url = start_fake_camera(processes, "fake_reolink", creds, "--counts-per-degree", "16")
    diags = ros.collect(DiagnosticArray, "/diagnostics", 10)
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, url, creds, schedule_source="parameters", **{"schedule.psi0": PSI0, "schedule.half_sweep": HALF,
                                                              "schedule.period": PERIOD}))

    def said(level: int, words: str) -> bool:
        return any(s.level == level and words in s.message for d in diags for s in d.status)

    # deadlines for a hang, not for a loaded host: the driver's start (its first state) is the host's
    assert ros.spin_until(lambda: len(states) > 0, timeout=60.0)
    assert ros.spin_until(lambda: said(DiagnosticStatus.ERROR, "observed pan speed"), timeout=30.0)
    # the state and the diagnostics are separate topics: the first state that says so may still be on its way
    assert ros.spin_until(lambda: states[-1].calibration_status == PtzState.CALIBRATION_MISMATCH, timeout=2.0)
    last = states[-1]
    assert last.speed_ratio == pytest.approx(16.0 / 20.0, abs=0.08)
    # the uncertainty it publishes covers the pan it gets wrong (the fake's true pan, converted here)
    true = HOME - math.radians(httpx.get(f"{url}/__stats").json()["pan_deg"])
    state = states[-1]
    error = abs((state.measured_pan - true + math.pi) % (2 * math.pi) - math.pi)
    assert math.radians(5.0) < 3.0 * state.measured_pan_stddev and error <= 3.0 * state.measured_pan_stddev, \
        (math.degrees(error), math.degrees(state.measured_pan_stddev))


def test_one_file_holds_several_cameras_keyed_by_node_name(processes, ros, tmp_path, creds):
    urls = [start_fake_camera(processes, "fake_reolink", creds) for _ in range(2)]
    shared = {"credentials_file": str(creds), "schedule_source": "parameters", "schedule.psi0": PSI0,
              "schedule.half_sweep": HALF, "schedule.period": PERIOD, "home_heading": HOME}
    doc = {"/**": {"ros__parameters": shared},
           "camA": {"ros__parameters": {"address": urls[0]}}, "camB": {"ros__parameters": {"address": urls[1]}}}
    path = tmp_path / "cameras.yaml"
    path.write_text(yaml.safe_dump(doc))
    boxes = {}
    for name in ("camA", "camB"):
        processes.start("segame_ptz", "ptz_driver", "--ros-args", "-r", f"__node:={name}", params_file=path,
                        log_name=name)
        boxes[name] = ros.collect(PtzState, f"/segame/ptz/{name}/state", STATE_QOS)
    assert ros.spin_until(lambda: all(b and b[-1].link_status == PtzState.LINK_UP for b in boxes.values()), 30)
    assert [boxes[n][-1].camera_id for n in ("camA", "camB")] == ["camA", "camB"]
    assert all(httpx.get(f"{u}/__stats").json()["logins"] == 1 for u in urls)  # each driver its own camera


def test_commissioned_params_block_is_loaded_as_is(processes, ros, tmp_path, creds):
    """ptz_calibrate turns two landmark sightings into the camera's params block; a driver started on it
    reports the fake camera's true pan in the map frame, and says on /diagnostics (WARN) that it runs on the
    camera model's nominal figures, for as long as it does."""
    import subprocess

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from harness import executable

    true_home = math.radians(205.0)  # this camera's pan 0 looks 205 deg CCW from +x; pans clockwise
    camera_xy, marks = (10.0, 5.0), [(60.0, 20.0), (-20.0, 40.0)]
    sightings = []
    for lx, ly in marks:
        b = math.atan2(ly - camera_xy[1], lx - camera_xy[0])
        sightings.append(f"{lx},{ly},{math.degrees(true_home - b) % 360.0:.3f}")
    params = tmp_path / "camC-params.yaml"
    run = subprocess.run([str(executable("segame_ptz", "ptz_calibrate")), "--camera-id", "camC", "--position",
                          f"{camera_xy[0]},{camera_xy[1]}", f"--landmark={sightings[0]}", f"--landmark={sightings[1]}",
                          "--params-out", str(params)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    doc = yaml.safe_load(params.read_text())
    doc["camC"]["ros__parameters"].pop("calibration_file")  # "" here: this fake has the nominal figures
    params.write_text(yaml.safe_dump(doc))
    url = start_fake_camera(processes, "fake_reolink", creds)
    shared = tmp_path / "shared.yaml"
    shared.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"address": url, "credentials_file": str(creds)}}}))
    processes.start("segame_ptz", "ptz_driver", "--ros-args", "-r", "__node:=camC", "--params-file", str(shared),
                    params_file=params, log_name="camC")
    states = ros.collect(PtzState, "/segame/ptz/camC/state", STATE_QOS)
    diags = ros.collect(DiagnosticArray, "/diagnostics", 10)
    assert ros.spin_until(lambda: bool(states) and states[-1].measured_valid, timeout=30)
    truth = true_home - math.radians(httpx.get(f"{url}/__stats").json()["pan_deg"])
    assert abs(wrap_deg(math.degrees(states[-1].measured_pan - truth))) < 0.5
    assert ros.spin_until(lambda: any(s.level == DiagnosticStatus.WARN and "nominal figures" in s.message
                                      for d in diags for s in d.status), timeout=20.0)
    assert states[-1].calibration_status == PtzState.CALIBRATION_NOMINAL


def first_command_after(log: Path, since: float, timeout: float) -> float:
    """Wall time of the first pan command the fake logged after `since`, waiting up to `timeout` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        stamps = [float(line.split()[0]) for line in log.read_text().splitlines()] if log.exists() else []
        later = [s for s in stamps if s >= since]
        if later:
            return later[0]
        time.sleep(0.05)
    return math.inf


OUTAGE = 6.0  # [s] the camera is away this long, twice


def test_a_camera_back_on_its_port_is_driven_again_within_backoff_max(processes, tmp_path, creds):
    """The camera is not there when the driver starts (connections refused for 6 s), then vanishes mid-run
    for 6 s: each time it is driven again within backoff_max of coming back on its port (6 s is past the
    backoff's climb to its cap: 0.3 s doubling to 4 s). Refused logins must not spend the login budget (four a
    minute, one kept for a Stop): the five or so refused in 6 s would spend it, and the driver wait out the minute."""
    import socket

    backoff_max = 4.0
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log = tmp_path / "commands.log"
    url = f"http://127.0.0.1:{port}"
    driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, url, creds, backoff_base=0.3, backoff_max=backoff_max, schedule_source="parameters",
        **{"schedule.psi0": PSI0, "schedule.half_sweep": HALF, "schedule.period": PERIOD}))
    driver.wait_for_output(r"link down", timeout=60)
    time.sleep(OUTAGE)
    waits = []
    for outage in range(2):
        camera = processes.start("segame_sim", "fake_reolink", "--credentials-file", str(creds), "--port", str(port),
                                 "--command-log", str(log), log_name=f"fake-{outage}")
        camera.wait_for_output(r"listening on", timeout=30)
        back = time.time()
        waits.append(first_command_after(log, back, timeout=70.0) - back)
        if outage == 0:
            time.sleep(3.0)
            camera.popen.kill()  # the camera vanishes mid-run (power cut)
            camera.popen.wait(5)
            time.sleep(OUTAGE)
    print(f"driven again {waits} s after the camera came back")
    assert max(waits) < backoff_max + 3.0, f"driven again {waits} s after the camera came back\n{driver.output}"


def test_a_fifo_as_credentials_file_is_one_line_and_the_driver_stays_stoppable(processes, ros, tmp_path):
    """Opening a FIFO blocks until a writer comes: the driver would never publish and never see SIGINT. It is
    refused as not a regular file, named in one line; the driver publishes config_error and stops on SIGINT."""
    import os

    fifo = tmp_path / "creds-fifo.yaml"
    os.mkfifo(fifo)
    driver = processes.start("segame_ptz", "ptz_driver", params_file=driver_params(
        tmp_path, "http://127.0.0.1:9", fifo))
    states = ros.collect(PtzState, "/segame/ptz/cam1/state", STATE_QOS)
    driver.wait_for_output(r"not a regular file", timeout=60)
    assert ros.spin_until(lambda: len(states) >= 5, timeout=20)
    assert states[-1].link_status == PtzState.LINK_CONFIG_ERROR and str(fifo) in states[-1].link_detail
    assert driver.stop(timeout=10.0) == 0 and "Traceback" not in driver.output
    assert [line for line in driver.output.splitlines() if "not a regular file" in line][0].count(str(fifo)) == 1


def test_a_timed_stop_reaches_the_camera_after_its_planned_instant_and_before_the_next_tick(processes, ros, tmp_path,
                                                                                            creds):
    """The turn's Stop between two ticks goes through the node's one-shot timer (driver.stop_at). The driver
    reports each one it sent with the instant it planned; the fake's own logs show that Stop arriving at or after
    that instant, before the next tick's position read, with no command between the tick that planned it and it.
    Only the order of events is judged: a loaded host delays them all, and a timer that fires at once (before its
    instant), late (the next tick cancels it) or never sends no such Stop."""
    from diagnostic_msgs.msg import DiagnosticArray

    commands, requests = tmp_path / "commands.log", tmp_path / "requests.log"
    url = start_fake_camera(processes, "fake_reolink", creds, "--command-log", str(commands), "--request-log",
                            str(requests))
    diags = ros.collect(DiagnosticArray, "/diagnostics", 10)
    processes.start("segame_ptz", "ptz_driver", params_file=driver_params(  # 5 deg/s, a turn every 4 s
        tmp_path, url, creds, schedule_source="parameters", **{"schedule.psi0": PSI0, "schedule.half_sweep":
                                                              math.radians(10.0), "schedule.period": 8.0}))

    def planned() -> list[float]:
        return sorted({float(v.value) for d in diags for s in d.status if s.name == "segame/ptz/cam1"
                       for v in s.values if v.key == "last_timed_stop" and v.value})

    assert ros.spin_until(lambda: len(planned()) >= 3, timeout=240.0), f"timed Stops reported: {planned()}"
    reads = np.array([float(line.split()[0]) for line in requests.read_text().splitlines()
                      if line.endswith(" GetPtzCurPos")])
    sent = [line.split() for line in commands.read_text().splitlines()]
    for at in planned()[:-1]:  # the last may not have its next tick logged yet
        tick, next_tick = reads[reads < at].max(), reads[reads > at].min()
        between = [(float(t), op) for t, op, _ in sent if tick < float(t) < next_tick]
        assert between and between[0][1] == "Stop" and between[0][0] >= at and len(between) == 1, \
            f"planned {at:.3f}: the tick read at {tick:.3f}, the next at {next_tick:.3f}; commands between {between}"
