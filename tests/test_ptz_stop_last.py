"""Stop is the last command a `ptz_driver` process sends, whenever and however it is stopped.

The driver and the fake camera run as processes; the fake writes every pan command it receives, with
its time, to a log (`--command-log`). Each trial starts a driver, stops it with SIGINT or SIGTERM at a
random instant of its life (inside a login, a position read, a move, a token renewal, or right after the
camera ended the session), and reads the log: once the driver has exited, the last command it sent must
be a Stop. Every exchange is made slow (the fake's `slow` fault), so at almost any instant the control
tick is inside one: the instants where a Stop sent at shutdown can be overtaken.
"""

import random
import time

import httpx
from harness import start_fake_camera
from test_ptz_driver_node import HALF, PERIOD, PSI0, driver_params

TRIALS = 12
EXCHANGE_DELAY = 0.2  # [s] every reply of the fake comes this late
LIFE = 3.0  # [s] a trial's stop comes this long at most after the node is up


def commands_since(log_path, since: float) -> list[tuple[float, str]]:
    rows = []
    for line in log_path.read_text().splitlines():
        stamp, op, _level = line.split()
        if float(stamp) >= since:
            rows.append((float(stamp), op))
    return rows


def test_stop_is_the_last_command_whatever_instant_the_driver_is_stopped(processes, tmp_path, creds):
    log = tmp_path / "commands.log"
    url = start_fake_camera(processes, "fake_reolink", creds, "--command-log", str(log), "--lease", "2",
                            "--login-burst", "10000", "--max-sessions", "10000", "--latency", "0.1",
                            "--counts-per-degree", "17")
    httpx.post(f"{url}/__fault", json={"mode": "slow", "seconds": 0.0, "delay": EXCHANGE_DELAY})
    params = driver_params(tmp_path, url, creds, request_timeout=1.0, schedule_source="parameters",
                           **{"schedule.psi0": PSI0, "schedule.half_sweep": HALF, "schedule.period": PERIOD,
                              "schedule.epoch": float(int(time.time()))})
    seed = random.randrange(1 << 30)
    rng = random.Random(seed)
    missing, unclean, moved = [], [], 0
    for trial in range(TRIALS):
        signal_name = ("SIGINT", "SIGTERM")[trial % 2]
        started = time.time()
        driver = processes.start("segame_ptz", "ptz_driver", params_file=params, log_name=f"driver-{trial}")
        driver.wait_for_output(r"camera cam1: reolink at", timeout=60)
        # half the stops fall around the first login, where the camera object does not exist yet
        stop_after = rng.uniform(0.0, 0.6) if trial % 4 < 2 else rng.uniform(0.0, LIFE)
        end_session = rng.random() < 0.4  # the camera ends the login session shortly before the stop
        if end_session:
            expire_after = max(0.0, stop_after - rng.uniform(0.0, 0.5))
            time.sleep(expire_after)
            httpx.post(f"{url}/__fault", json={"mode": "expire_tokens"})
            time.sleep(stop_after - expire_after)
        else:
            time.sleep(stop_after)
        driver.signal(signal_name)
        code = driver.wait(timeout=20.0)
        sent = commands_since(log, started)
        moved += any(op != "Stop" for _, op in sent)
        if sent and sent[-1][1] != "Stop":
            missing.append((trial, signal_name, round(stop_after, 2), end_session, sent[-3:]))
        if code != 0 or "never retrieved" in driver.output or "Traceback" in driver.output:
            unclean.append(f"trial {trial}: exit code {code}\n{driver.output}")
    assert not missing, f"seed {seed}: the last command was not a Stop in {len(missing)} of {TRIALS}: {missing}"
    assert not unclean, "\n".join(unclean)
    assert moved >= TRIALS // 2, f"only {moved} of {TRIALS} trials panned the camera: the stops came too early"
