"""Stop is the last command a `ptz_driver` process sends, whenever and however it is stopped.

The driver and the fake camera run as processes; the fake writes every pan command it receives, with
its time, to a log (`--command-log`). Each trial starts a driver, stops it with SIGINT or SIGTERM at a
random instant of its life (inside a login, a position read, a move, a token renewal, or right after the
camera ended the session), and reads the log: once the driver has exited, the last command it sent must
be a Stop. Every exchange is made slow (the fake's `slow` fault), so at almost any instant the control
tick is inside one: the instants where a Stop sent at shutdown can be overtaken. The trials run LANES at a
time, each lane a camera of its own (its own log) that its trials share one after the other; a trial's
instants count from the driver's own log line saying it is up, so a host slow to start processes shifts
nothing.
"""

import random
import re
import time

import httpx
from harness import start_fake_camera
from test_ptz_driver_node import HALF, PERIOD, PSI0, driver_params

TRIALS = 12
LANES = 3  # trials at once, each against its own camera
EXCHANGE_DELAY = 0.2  # [s] every reply of the fake comes this late
LIFE = 3.0  # [s] a trial's stop comes this long at most after the node is up


def commands_since(log_path, since: float) -> list[tuple[float, str]]:
    rows = []
    for line in log_path.read_text().splitlines():
        stamp, op, _level = line.split()
        if float(stamp) >= since:
            rows.append((float(stamp), op))
    return rows


def slow(url: str) -> None:
    httpx.post(f"{url}/__fault", json={"mode": "slow", "seconds": 0.0, "delay": EXCHANGE_DELAY})


def up_at(driver, camera: str) -> float:
    """Wall time [s] the driver logged that it is up (the log line's own stamp, else when it was seen)."""
    line = driver.wait_for_output(rf".*camera {camera}: reolink at.*", timeout=60).group(0)
    stamp = re.search(r"\[(\d{9,}\.\d+)\]", line)
    return float(stamp.group(1)) if stamp else time.time()


def plan_trial(trial: int, rng: random.Random) -> dict:
    """When, after the node is up, this trial's stop comes, how, and whether the camera ends the session first."""
    # half the stops fall around the first login, where the camera object does not exist yet
    stop_after = rng.uniform(0.0, 0.6) if trial % 4 < 2 else rng.uniform(0.0, LIFE)
    end_session = rng.random() < 0.4  # the camera ends the login session shortly before the stop
    return {"trial": trial, "signal": ("SIGINT", "SIGTERM")[trial % 2], "stop_after": stop_after,
            "expire_after": max(0.0, stop_after - rng.uniform(0.0, 0.5)) if end_session else None}


def run_round(processes, lanes, trials) -> list[dict]:
    """Start one driver per lane, then send each its session end and its signal at its instants."""
    running = []
    for (url, log, camera, params), plan in zip(lanes, trials, strict=False):
        started = time.time()
        driver = processes.start("segame_ptz", "ptz_driver", params_file=params, log_name=f"driver-{plan['trial']}")
        running.append({**plan, "url": url, "log": log, "driver": driver, "started": started, "camera": camera})
    events = []
    for run in running:
        up = up_at(run["driver"], run["camera"])
        if run["expire_after"] is not None:
            events.append((up + run["expire_after"], "expire", run))
        events.append((up + run["stop_after"], "signal", run))
    for when, what, run in sorted(events, key=lambda e: e[0]):
        time.sleep(max(0.0, when - time.time()))
        if what == "expire":  # which ends the camera's fault mode too: its exchanges are made slow again
            httpx.post(f"{run['url']}/__fault", json={"mode": "expire_tokens"})
            slow(run["url"])
        else:
            run["driver"].signal(run["signal"])
    for run in running:
        run["code"] = run["driver"].wait(timeout=20.0)
    return running


def test_stop_is_the_last_command_whatever_instant_the_driver_is_stopped(processes, tmp_path, creds):
    lanes = []
    for lane in range(LANES):
        log, camera = tmp_path / f"commands-{lane}.log", f"cam{lane + 1}"
        url = start_fake_camera(processes, "fake_reolink", creds, "--command-log", str(log), "--lease", "2",
                                "--login-burst", "10000", "--max-sessions", "10000", "--latency", "0.1",
                                "--counts-per-degree", "17")
        slow(url)
        folder = tmp_path / camera
        folder.mkdir()
        params = driver_params(folder, url, creds, camera=camera, request_timeout=1.0, schedule_source="parameters",
                               **{"schedule.psi0": PSI0, "schedule.half_sweep": HALF, "schedule.period": PERIOD,
                                  "schedule.epoch": float(int(time.time()))})
        lanes.append((url, log, camera, params))
    seed = random.randrange(1 << 30)
    rng = random.Random(seed)
    plans = [plan_trial(trial, rng) for trial in range(TRIALS)]
    missing, unclean, moved = [], [], 0
    for first in range(0, TRIALS, LANES):
        for run in run_round(processes, lanes, plans[first:first + LANES]):
            sent = commands_since(run["log"], run["started"])
            moved += any(op != "Stop" for _, op in sent)
            if sent and sent[-1][1] != "Stop":
                missing.append((run["trial"], run["signal"], round(run["stop_after"], 2),
                                run["expire_after"] is not None, sent[-3:]))
            output = run["driver"].output
            if run["code"] != 0 or "never retrieved" in output or "Traceback" in output:
                unclean.append(f"trial {run['trial']}: exit code {run['code']}\n{output}")
    assert not missing, f"seed {seed}: the last command was not a Stop in {len(missing)} of {TRIALS}: {missing}"
    assert not unclean, "\n".join(unclean)
    assert moved >= TRIALS // 2, f"only {moved} of {TRIALS} trials panned the camera: the stops came too early"
