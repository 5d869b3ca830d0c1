"""MavlinkVehicle's side of the command and mission protocols against a socket of the test's own on 127.0.0.1
(mavlink.io/en/services/command.html, mavlink.io/en/services/mission.html)."""

from __future__ import annotations

import os
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mav  # noqa: E402
from segame_redteam.frames import LocalFrame  # noqa: E402
from segame_redteam.mavlink_vehicle import MavlinkVehicle, MissionError  # noqa: E402
from segame_redteam.vehicle import ARM, IN_PROGRESS, MODE, REFUSED, UNSUPPORTED  # noqa: E402

SYSTEM, COMPONENT = 42, 1
GCS_SYSTEM, GCS_COMPONENT = 247, 191  # not pymavlink's nor the client's defaults


@pytest.fixture
def link():
    """(the test's end, a MavlinkVehicle talking to it) over UDP on 127.0.0.1."""
    peer = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=SYSTEM, source_component=COMPONENT,
                                      dialect="common")
    port = peer.port.getsockname()[1]
    vehicle = MavlinkVehicle(f"udpout:127.0.0.1:{port}", "px4", LocalFrame((0.0, 0.0, 0.0)),
                             target_system=SYSTEM, target_component=COMPONENT, system=GCS_SYSTEM,
                             component=GCS_COMPONENT)
    beat = peer.recv_match(type="HEARTBEAT", blocking=True, timeout=5)  # and now the peer knows its address
    assert (beat.get_srcSystem(), beat.get_srcComponent()) == (GCS_SYSTEM, GCS_COMPONENT)
    try:
        yield peer, vehicle
    finally:
        vehicle.close()
        peer.close()


def commands(peer, n: int) -> list:
    got = []
    while len(got) < n:
        msg = peer.recv_match(type="COMMAND_LONG", blocking=True, timeout=5)
        assert msg is not None, got
        if msg.command != mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            got.append(msg)
    return got


def test_a_resent_command_counts_its_confirmation_up_and_a_new_one_starts_at_zero(link):
    peer, vehicle = link
    vehicle.request_mode("follow")
    vehicle.arm()  # another command between the repeats
    vehicle.request_mode("follow")
    vehicle.request_mode("follow")
    vehicle.request_mode("hold")  # other params: a command of its own
    sent = commands(peer, 5)
    assert [(m.command, m.confirmation) for m in sent] == [(176, 0), (400, 0), (176, 1), (176, 2), (176, 0)]
    assert (sent[0].param2, sent[4].param2, sent[4].param3) == (6.0, 4.0, 3.0)


def test_command_acks_become_the_cores_answers_and_others_are_left_out(link):
    peer, vehicle = link
    for command, result in ((mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_DENIED),
                            (mav.MAV_CMD_DO_SET_MODE, mav.MAV_RESULT_IN_PROGRESS),
                            (mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_RESULT_UNSUPPORTED)):
        peer.mav.command_ack_send(command, result, 0, 0, GCS_SYSTEM, GCS_COMPONENT)
    deadline = time.monotonic() + 5.0
    while len(vehicle.telemetry().answers) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    answers = vehicle.telemetry().answers
    assert set(answers) == {ARM, MODE}
    assert (answers[ARM].outcome, answers[ARM].name) == (REFUSED, "MAV_RESULT_DENIED")
    assert answers[MODE].outcome == IN_PROGRESS
    peer.mav.command_ack_send(mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_UNSUPPORTED, 0, 0, GCS_SYSTEM,
                              GCS_COMPONENT)
    while vehicle.telemetry().answers[ARM].outcome != UNSUPPORTED and time.monotonic() < deadline:
        time.sleep(0.02)
    assert vehicle.telemetry().answers[ARM].outcome == UNSUPPORTED


def serve_download(peer, first_reply, items: int) -> threading.Thread:
    """The vehicle's side of a download: `first_reply` to MISSION_REQUEST_LIST before the count, then items."""
    def run():
        msg = peer.recv_match(type="MISSION_REQUEST_LIST", blocking=True, timeout=5)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        peer.mav.send(first_reply)
        if first_reply.type != mav.MAV_MISSION_ACCEPTED:
            return
        peer.mav.mission_count_send(*src, items, 0)
        for _ in range(items):
            ask = peer.recv_match(type="MISSION_REQUEST_INT", blocking=True, timeout=5)
            peer.mav.mission_item_int_send(*src, ask.seq, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 16, 0, 1, 0, 0, 0,
                                           0, 473978079 + ask.seq, 85457325, 3.0, 0)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def test_a_stray_accepted_ack_does_not_end_a_read_back_and_an_error_code_does(link):
    peer, vehicle = link
    # MAV_MISSION_ACCEPTED is not an error code: the upload's last ACK repeated (its last item came twice)
    server = serve_download(peer, mav.MAVLink_mission_ack_message(255, 0, mav.MAV_MISSION_ACCEPTED, 0), 3)
    items = vehicle.download_mission()
    server.join(5)
    assert [i.seq for i in items] == [0, 1, 2] and items[2].x == 473978081
    assert peer.recv_match(type="MISSION_ACK", blocking=True, timeout=5).type == mav.MAV_MISSION_ACCEPTED
    server = serve_download(peer, mav.MAVLink_mission_ack_message(255, 0, mav.MAV_MISSION_DENIED, 0), 0)
    with pytest.raises(MissionError, match="refused: MAV_MISSION_DENIED"):
        vehicle.download_mission()
    server.join(5)
