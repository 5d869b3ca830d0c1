"""The fake Reolink checked against Reolink's HTTP API documentation, not against the project's client.

Everything the requests and the checks below assume comes from the Reolink Camera API User Guide (V8, as
the public summaries of it give it), never from segame_ptz.reolink or segame_sim.fakes.reolink:
- every command is a POST to /cgi-bin/api.cgi?cmd=NAME[&token=TOKEN] whose body is a JSON array of
  {"cmd", "action", "param"}; the reply is an array with one result per command, in order: {"cmd", "code": 0,
  "value"} or {"cmd", "code": 1, "error": {"rspCode", "detail"}};
- Login's param is {"User": {"userName", "password"}}, its value {"Token": {"name", "leaseTime" [s]}};
- PtzCtrl's param is {"channel", "op" (Left | Right | Stop | ...), "speed" 1 (slowest) .. 64 (fastest)};
- GetPtzCurPos's param is {"PtzCurPos": {"channel"}}, its value {"PtzCurPos": {"channel", "Ppos", "Tpos"}};
- a token logged out, or never issued, is refused (rspCode -6, "please login first"); a wrong password is -7.
The axis is given numbers unlike the project's fakes and bench (11.5 counts/deg, 0.85 deg/s per speed level,
170 ms latency, 0.33 s coast), and its speed is measured back through the documented calls alone, each reading
timed at its exchange's midpoint by this test's clock: the tolerance is what those exchanges' own durations
allow, so a slow host widens it rather than failing it.
"""

import time

import httpx
from harness import CAMERA_PASSWORD, start_fake_camera

COUNTS_PER_DEG, DEG_PER_S_PER_LEVEL, LATENCY, COAST = 11.5, 0.85, 0.17, 0.33


class GuideClient:
    """The calls as the guide writes them, on plain httpx."""

    def __init__(self, url: str) -> None:
        self.http = httpx.Client(base_url=url, timeout=5.0)
        self.token: str | None = None

    def post(self, cmd: str, items: list[dict], token: str | None = None) -> list[dict]:
        params = {"cmd": cmd} | ({"token": token} if token else {})
        reply = self.http.post("/cgi-bin/api.cgi", params=params, json=items)
        assert reply.status_code == 200, reply.status_code
        results = reply.json()
        assert isinstance(results, list) and len(results) == len(items), results
        return results

    def one(self, cmd: str, param: dict, token: str | None = None) -> dict:
        return self.post(cmd, [{"cmd": cmd, "action": 0, "param": param}], token or self.token)[0]

    def login(self, password: str = CAMERA_PASSWORD) -> dict:
        return self.post("Login", [{"cmd": "Login", "action": 0, "param": {
            "User": {"userName": "admin", "password": password}}}])[0]

    def ppos(self) -> tuple[float, int]:
        """(the reading's time [s, this test's clock], Ppos), timed at the exchange's midpoint; and the half width."""
        asked = time.monotonic()
        result = self.one("GetPtzCurPos", {"PtzCurPos": {"channel": 0}})
        answered = time.monotonic()
        assert result["code"] == 0 and result["value"]["PtzCurPos"]["channel"] == 0, result
        position = result["value"]["PtzCurPos"]
        assert isinstance(position["Ppos"], int) and "Tpos" in position, position
        self.half_exchange = 0.5 * (answered - asked)
        return 0.5 * (asked + answered), position["Ppos"]

    def ptz(self, op: str, speed: int = 1) -> dict:
        return self.one("PtzCtrl", {"channel": 0, "op": op, "speed": speed})


def measured_speed(cam: GuideClient, seconds: float) -> tuple[float, float]:
    """Counts per second over `seconds`, and the most that timing can have put it off by (counts/s)."""
    t0, p0 = cam.ppos()
    h0 = cam.half_exchange
    time.sleep(seconds)
    t1, p1 = cam.ppos()
    slack = (h0 + cam.half_exchange) / (t1 - t0)  # a reading lies within its exchange
    return (p1 - p0) / (t1 - t0), slack


def test_the_fake_reolink_answers_as_the_api_guide_says(processes, creds):
    url = start_fake_camera(processes, "fake_reolink", creds, "--counts-per-degree", str(COUNTS_PER_DEG),
                            "--speed-per-level", str(DEG_PER_S_PER_LEVEL), "--latency", str(LATENCY),
                            "--coast-time", str(COAST))
    cam = GuideClient(url)
    wrong = cam.login("not-the-password")
    assert wrong["code"] == 1 and wrong["error"]["rspCode"] == -7, wrong
    login = cam.login()
    assert login["code"] == 0, login
    token = login["value"]["Token"]
    assert isinstance(token["name"], str) and token["name"] and isinstance(token["leaseTime"], int), token
    assert token["leaseTime"] > 0
    cam.token = token["name"]
    unknown = cam.one("GetPtzCurPos", {"PtzCurPos": {"channel": 0}}, token="0123456789abcdef")
    assert unknown["code"] == 1 and unknown["error"]["rspCode"] == -6, unknown

    # several commands in one request: one result each, in order
    both = cam.post("GetPtzCurPos", [{"cmd": "GetPtzCurPos", "action": 0, "param": {"PtzCurPos": {"channel": 0}}},
                                     {"cmd": "PtzCtrl", "action": 0, "param": {"channel": 0, "op": "Stop"}}],
                    cam.token)
    assert [r["cmd"] for r in both] == ["GetPtzCurPos", "PtzCtrl"] and all(r["code"] == 0 for r in both), both
    for speed in (0, 65):  # outside the documented 1..64
        assert cam.ptz("Right", speed)["code"] == 1

    # the speed a level gives, measured back: the number the fake was started with, whichever direction
    for op, level in (("Right", 7), ("Left", 4)):
        assert cam.ptz(op, level)["code"] == 0
        time.sleep(LATENCY + COAST + 0.2)  # the command acts, and a reversal's coast is over
        rate, slack = measured_speed(cam, 1.2)
        expected = DEG_PER_S_PER_LEVEL * level * COUNTS_PER_DEG  # [counts/s]
        print(f"{op} at speed {level}: {rate:.1f} counts/s, expected {expected:.1f} (timing allows {slack:.1%})")
        assert abs(abs(rate) - expected) <= expected * slack + 2.0 / 1.2, (op, rate, expected, slack)
        if op == "Right":
            right = rate
    assert rate * right < 0, "Left and Right pan the same way"

    assert cam.ptz("Stop")["code"] == 0
    time.sleep(LATENCY + COAST + 0.2)
    (_, still), (_, later) = cam.ppos(), (time.sleep(0.5), cam.ppos())[1]
    assert still == later, "the axis still moves after Stop and its coast"

    assert cam.one("Logout", {})["code"] == 0
    after = cam.one("GetPtzCurPos", {"PtzCurPos": {"channel": 0}})
    assert after["code"] == 1 and after["error"]["rspCode"] == -6, after
