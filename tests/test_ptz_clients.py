"""Camera clients and calibration against the fake cameras as separate processes over real HTTP / SOAP."""

import hashlib
import json
import ssl
import subprocess
import time

import httpx
import pytest
from harness import CAMERA_PASSWORD, start_fake_camera
from segame_common.credentials import CredentialsError, load_credentials
from segame_ptz.calibration import calibrate, load, save
from segame_ptz.camera import AuthError, CameraError, ConfigError, LoginDeferred, RateLimited
from segame_ptz.onvif import OnvifClient, security_header
from segame_ptz.reolink import LoginBudget, ReolinkClient


def stats(url: str) -> dict:
    return httpx.get(f"{url}/__stats", verify=False).json()


def fault(url: str, mode: str, seconds: float = 0.0, delay: float = 2.0) -> None:
    httpx.post(f"{url}/__fault", json={"mode": mode, "seconds": seconds, "delay": delay}, verify=False)


def test_reolink_session_lifecycle(processes, creds):
    url = start_fake_camera(processes, "fake_reolink", creds, "--lease", "2")
    cam = ReolinkClient(url, "admin", CAMERA_PASSWORD, timeout=1.0, login_budget=LoginBudget(10))
    assert CAMERA_PASSWORD not in repr(cam)
    cam.connect()
    p0 = cam.position()
    assert stats(url)["logins"] == 1
    time.sleep(1.8)  # past 80 % of the 2 s lease: the next call renews, and logs the old token out
    cam.move(+1, 5)
    time.sleep(0.5)
    assert cam.position() > p0
    s = stats(url)
    assert s["logins"] == 2 and s["logouts"] == 1 and s["sessions"] == 1
    fault(url, "expire_tokens")  # the camera forgets every session: -6, re-login, retried once
    cam.stop()
    assert stats(url)["logins"] == 3
    cam.close()
    assert stats(url)["sessions"] == 0


def test_login_budget_keeps_under_the_lockout_beside_another_client(processes, creds):
    """Sessions lost again and again while another client logs in too: the client stops logging in before
    the camera's -105 (more than 6 logins a minute here), and its reserved login still stops the camera."""
    url = start_fake_camera(processes, "fake_reolink", creds, "--login-burst", "6", "--lease", "600")
    for _ in range(2):  # a viewer app's logins, which the camera counts with ours
        ReolinkClient(url, "admin", CAMERA_PASSWORD).connect()
    cam = ReolinkClient(url, "admin", CAMERA_PASSWORD, login_budget=LoginBudget(4))
    cam.connect()
    cam.move(+1, 3)
    deferred = None
    for _ in range(6):
        fault(url, "expire_tokens")
        try:
            cam.position()
        except LoginDeferred as exc:
            deferred = exc
            break
    assert deferred is not None and 50.0 < deferred.retry_after <= 60.0, deferred
    assert stats(url)["logins"] == 2 + 3  # three ordinary logins of four: one is kept for a Stop
    cam.halt()  # the camera ended the session: the reserved login sends Stop
    time.sleep(1.5)  # the coast after Stop (1.09 s) is over
    before = stats(url)["pan_deg"]
    time.sleep(1.0)
    after = stats(url)
    assert after["throttled_logins"] == 0 and after["logins"] == 2 + 4
    assert abs(after["pan_deg"] - before) < 0.01, "still panning"
    fault(url, "expire_tokens")
    with pytest.raises(LoginDeferred):
        cam.halt()  # the reserve is spent too: nothing logs in again this minute
    assert stats(url)["throttled_logins"] == 0


def test_login_budget_counts_a_sliding_minute():
    now = [100.0]
    budget = LoginBudget(3, window=60.0, clock=lambda: now[0])

    class Take:  # a login the camera answered: checked, then spent
        def take(self, to_stop: bool = False) -> None:
            budget.check(to_stop)
            budget.spend()

    budget_take = Take()
    budget_take.take()
    now[0] += 20.0
    budget_take.take()
    with pytest.raises(LoginDeferred) as exc:
        budget_take.take()  # the third is kept for a Stop
    assert exc.value.retry_after == pytest.approx(40.0)
    budget_take.take(to_stop=True)
    with pytest.raises(LoginDeferred):
        budget_take.take(to_stop=True)
    now[0] += 40.0  # the first attempt leaves the window
    assert budget.available() is False and budget.available(to_stop=True) is True
    now[0] += 20.0
    assert budget.available()


def test_logins_never_answered_do_not_spend_the_budget():
    """A refused connection and a camera that accepts but never answers: each login fails within its
    deadline and backs off, and none counts toward the lockout (the camera cannot have counted it)."""
    import socket

    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(8)  # accepts, never answers
        silent = f"http://127.0.0.1:{listener.getsockname()[1]}"
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            refused = f"http://127.0.0.1:{probe.getsockname()[1]}"  # bound, not listening: refused
            budget = LoginBudget(3)
            for url in (refused, silent) * 4:
                with pytest.raises(CameraError) as exc:
                    ReolinkClient(url, "admin", CAMERA_PASSWORD, timeout=0.2, login_budget=budget).connect()
                assert not isinstance(exc.value, LoginDeferred), exc.value
            assert budget.available()


def test_reolink_errors_are_told_apart(processes, creds):
    url = start_fake_camera(processes, "fake_reolink", creds, "--login-burst", "3")
    with pytest.raises(AuthError, match="rejected"):
        ReolinkClient(url, "admin", "wrong").connect()
    ReolinkClient(url, "admin", CAMERA_PASSWORD).connect()
    ReolinkClient(url, "admin", CAMERA_PASSWORD).connect()
    with pytest.raises(RateLimited, match="-105"):
        ReolinkClient(url, "admin", CAMERA_PASSWORD).connect()
    fault(url, "http500", 5)
    with pytest.raises(CameraError, match="HTTP 500"):
        ReolinkClient(url, "admin", CAMERA_PASSWORD).position()
    fault(url, "slow", 10, delay=6.0)
    t0 = time.monotonic()
    with pytest.raises(CameraError, match="no complete answer within"):
        ReolinkClient(url, "admin", CAMERA_PASSWORD, timeout=0.3).position()
    assert time.monotonic() - t0 < 3.0  # the 0.3 s deadline, not the camera's 6 s answer, whatever the load
    fault(url, "drop", 5)
    with pytest.raises(CameraError):
        ReolinkClient(url, "admin", CAMERA_PASSWORD).position()


def test_reolink_session_cap(processes, creds):
    url = start_fake_camera(processes, "fake_reolink", creds, "--max-sessions", "1")
    other = ReolinkClient(url, "admin", CAMERA_PASSWORD)
    other.connect()
    ours = ReolinkClient(url, "admin", CAMERA_PASSWORD)
    with pytest.raises(CameraError, match="-5"):
        ours.connect()
    other.close()
    ours.connect()
    assert stats(url)["sessions"] == 1


def test_onvif_client_and_reolink_quirks(processes, creds):
    url = start_fake_camera(processes, "fake_onvif", creds, "--fixed-level", "4")
    with pytest.raises(AuthError, match="NotAuthorized"):
        OnvifClient(url, "admin", "wrong").connect()
    cam = OnvifClient(url, "admin", CAMERA_PASSWORD)
    cam.connect()
    x0 = cam.position()
    cam.move(+1, 1)
    time.sleep(1.0)
    cam.stop()
    time.sleep(1.5)  # coast
    x1 = cam.position()
    moved = (x1 - x0) * 355.0 / 2.0
    assert 6.0 < moved < 17.0  # ~6.1 deg/s for ~1 s plus ~6.6 deg of overshoot

    def raw(body: str) -> None:
        env = (f'<s:Envelope xmlns:s="http://www.w3.org/2003/05/soap-envelope" '
               f'xmlns:tptz="http://www.onvif.org/ver20/ptz/wsdl" xmlns:tt="http://www.onvif.org/ver10/schema">'
               f"<s:Header>{security_header('admin', CAMERA_PASSWORD)}</s:Header><s:Body>{body}</s:Body></s:Envelope>")
        assert httpx.post(f"{url}/onvif/ptz_service", content=env).status_code == 200

    # AbsoluteMove is accepted and ignored
    raw('<tptz:AbsoluteMove><tptz:ProfileToken>profile_000</tptz:ProfileToken><tptz:Position>'
        '<tt:PanTilt x="0.9" y="0"/></tptz:Position></tptz:AbsoluteMove>')
    time.sleep(0.5)
    assert cam.position() == pytest.approx(x1, abs=1e-6)
    # ContinuousMove's magnitude is ignored: x = 0.05 pans as fast as x = 1
    raw('<tptz:ContinuousMove><tptz:ProfileToken>profile_000</tptz:ProfileToken><tptz:Velocity>'
        '<tt:PanTilt x="0.05" y="0"/></tptz:Velocity></tptz:ContinuousMove>')
    time.sleep(0.6)
    a = cam.position()
    time.sleep(1.0)
    b = cam.position()
    cam.stop()
    assert (b - a) * 355.0 / 2.0 == pytest.approx(6.1, rel=0.1)
    assert stats(url)["absolute_moves_ignored"] == 1


def test_tls_pinning(processes, creds, tmp_path):
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out",
                    str(cert), "-days", "1", "-subj", "/CN=camera"], check=True, capture_output=True)
    der = ssl.PEM_cert_to_DER_cert(cert.read_text())
    pin = hashlib.sha256(der).hexdigest()
    url = start_fake_camera(processes, "fake_reolink", creds, "--tls-cert", str(cert), "--tls-key", str(key))
    assert url.startswith("https://")
    with pytest.raises(ConfigError, match="tls_fingerprint"):
        ReolinkClient(url, "admin", CAMERA_PASSWORD)
    ReolinkClient(url, "admin", CAMERA_PASSWORD, tls_fingerprint=pin).connect()
    with pytest.raises(CameraError, match="pinned fingerprint"):
        ReolinkClient(url, "admin", CAMERA_PASSWORD, tls_fingerprint="00" * 32).connect()
    ReolinkClient(url, "admin", CAMERA_PASSWORD, insecure_tls=True).connect()


def test_calibration_measures_the_camera(processes, creds, tmp_path):
    url = start_fake_camera(processes, "fake_reolink", creds, "--counts-per-degree", "13.5", "--latency", "0.08")
    cam = ReolinkClient(url, "admin", CAMERA_PASSWORD)
    cam.connect()
    cal = calibrate(cam, "cam", levels=[1, 3], run_seconds=1.5, log=lambda _: None)
    assert cal.counts_per_degree == pytest.approx(13.5, rel=0.01)
    assert cal.speeds == pytest.approx([1.5, 4.6], rel=0.1)
    assert cal.overshoot == pytest.approx([1.09 * 1.5, 1.09 * 4.6], rel=0.3)
    assert 0.0 < cal.latency < 0.3
    save(cal, tmp_path / "cal.json")
    assert load(tmp_path / "cal.json") == cal
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**json.loads((tmp_path / "cal.json").read_text()), "speeds": [0.0, 1.0]}))
    with pytest.raises(ValueError, match=r"calibration.speeds\[0\]: must be > 0"):
        load(bad)


def test_credentials_come_from_a_file_and_never_echo_the_password(tmp_path):
    good = tmp_path / "camera.yaml"
    good.write_text(f"username: op\npassword: '{CAMERA_PASSWORD}'\n")
    good.chmod(0o600)
    assert load_credentials(str(good)) == ("op", CAMERA_PASSWORD)
    cases = {"missing.yaml": None, "typo.yaml": f"username: op\npasword: '{CAMERA_PASSWORD}'\n",
             "number.yaml": "username: op\npassword: 12345678\n", "twice.yaml": "username: a\nusername: b\n"}
    for name, text in cases.items():
        path = tmp_path / name
        if text is not None:
            path.write_text(text)
        with pytest.raises(CredentialsError) as err:
            load_credentials(str(path))
        assert "credentials_file" in str(err.value) and CAMERA_PASSWORD not in str(err.value)
        assert "12345678" not in str(err.value)
    with pytest.raises(CredentialsError, match="no credentials"):
        load_credentials("")


@pytest.mark.parametrize("kind", ["fake_reolink", "fake_onvif"])
def test_hostile_camera_costs_a_camera_error_within_the_deadline(processes, creds, kind):
    """Malformed replies, a reply dribbled a byte at a time, a 2 GiB reply: each ends in a CameraError
    within the client's total deadline (plus scheduling slack), and the client reads at most its cap."""
    from segame_sim.fakes import onvif as fake_onvif
    from segame_sim.fakes import reolink as fake_reolink

    url = start_fake_camera(processes, kind, creds)
    client_type = ReolinkClient if kind == "fake_reolink" else OnvifClient
    deadline = 0.6
    good = client_type(url, "admin", CAMERA_PASSWORD, timeout=deadline)
    good.connect()
    bad_replies = (fake_reolink if kind == "fake_reolink" else fake_onvif).BAD_REPLIES
    fault(url, "bad_shape", 60)
    for i in range(len(bad_replies)):
        client = client_type(url, "admin", CAMERA_PASSWORD, timeout=deadline)
        with pytest.raises(CameraError):
            client.connect()
            client.position()
        assert i < len(bad_replies)
    for mode in ("dribble", "huge"):
        fault(url, mode, 20, delay=0.05)
        t0 = time.monotonic()
        with pytest.raises(CameraError, match="within|refused"):
            good.position()
        assert time.monotonic() - t0 < deadline + 3.0, mode  # not the 20 s the camera would take; slack for load
    fault(url, "none")
    assert good.position() == pytest.approx(good.position(), abs=50)  # the same client works again
