"""Property-based fuzzing of what a camera can send: Reolink JSON replies, ONVIF SOAP envelopes and the
credentials file. The only exceptions that may leave are the documented ones (CameraError and its
subclasses, CredentialsError), each one line; a well-formed reply still parses."""

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from segame_common.credentials import CredentialsError, load_credentials
from segame_ptz.camera import CameraError
from segame_ptz.onvif import pan_position, parse_envelope
from segame_ptz.reolink import LoginValue, PositionValue, parse_reply, reply_value

FUZZ = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
scalars = st.one_of(st.none(), st.booleans(), st.integers(min_value=-10**30, max_value=10**30),
                    st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=10))
json_values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(["cmd", "code", "value", "error", "rspCode",
                                                                  "Token", "name", "leaseTime", "PtzCurPos",
                                                                  "Ppos", "detail", "x"]), inner, max_size=4)),
    max_leaves=15)


def only_camera_errors(call) -> None:
    try:
        call()
    except CameraError as exc:
        assert "\n" not in str(exc)


def read_reply(cmd: str, body: bytes) -> None:
    reply = parse_reply(cmd, 200, body)
    reply_value(cmd, LoginValue if cmd == "Login" else PositionValue, reply.value)


@FUZZ
@given(data=json_values, cmd=st.sampled_from(["Login", "GetPtzCurPos"]))
def test_reolink_reply_of_any_json_shape(data, cmd):
    only_camera_errors(lambda: read_reply(cmd, json.dumps(data).encode()))


@FUZZ
@given(body=st.binary(max_size=200), status=st.sampled_from([200, 401, 500]))
def test_reolink_reply_of_any_bytes(body, status):
    only_camera_errors(lambda: parse_reply("Login", status, body))


ENVELOPE = ('<s:Envelope xmlns:s="http://www.w3.org/2003/05/soap-envelope" xmlns:tt="http://www.onvif.org/ver10/schema">'
            '<s:Body><tt:Position><tt:PanTilt x="{x}" y="0"/></tt:Position></s:Body></s:Envelope>')


@FUZZ
@given(x=st.one_of(st.text(max_size=12), st.floats().map(repr)))
def test_onvif_position_of_any_attribute(x):
    body = ENVELOPE.replace("{x}", x.replace('"', "&quot;").replace("<", "&lt;").replace("&", "&amp;"))
    only_camera_errors(lambda: pan_position(parse_envelope("GetStatus", 200, body.encode("utf-8", "replace"))))


@FUZZ
@given(body=st.binary(max_size=300))
def test_onvif_envelope_of_any_bytes(body):
    only_camera_errors(lambda: pan_position(parse_envelope("GetStatus", 200, body)))


@FUZZ
@given(text=st.text(max_size=120))
def test_credentials_file_of_any_text(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "camera.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogateescape")
    path.chmod(0o600)
    try:
        load_credentials(str(path))
    except CredentialsError as exc:
        assert "\n" not in str(exc)


def test_well_formed_replies_parse():
    login = b'[{"cmd": "Login", "code": 0, "value": {"Token": {"name": "abc", "leaseTime": 3600}}}]'
    assert reply_value("Login", LoginValue, parse_reply("Login", 200, login).value).Token.name == "abc"
    assert pan_position(parse_envelope("GetStatus", 200, ENVELOPE.replace("{x}", "0.25").encode())) == 0.25


def test_xml_with_a_dtd_is_refused_before_any_entity_expands():
    import pytest

    bomb = (b'<?xml version="1.0"?><!DOCTYPE l [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]>'
            + ENVELOPE.replace("{x}", "0.1").replace("<s:Body>", "<s:Body>&b;").encode())
    with pytest.raises(CameraError, match="refused"):
        parse_envelope("GetStatus", 200, bomb)
    external = (b'<?xml version="1.0"?><!DOCTYPE x [<!ENTITY e SYSTEM "file:///etc/hostname">]>'
                + ENVELOPE.replace("{x}", "0.1").replace("<s:Body>", "<s:Body>&e;").encode())
    with pytest.raises(CameraError, match="refused"):
        parse_envelope("GetStatus", 200, external)


@FUZZ
@given(data=json_values)
def test_calibration_file_of_any_json(tmp_path_factory, data):
    from segame_ptz.calibration import load

    path = tmp_path_factory.mktemp("fuzz") / "cal.json"
    path.write_text(json.dumps(data))
    try:
        load(path)
    except ValueError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("calibration file")
