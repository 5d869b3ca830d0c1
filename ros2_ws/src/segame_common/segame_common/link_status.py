"""PTZ link states: the values are PtzState's constants, the names are the one spelling used in logs and
diagnostics, so a state reads the same everywhere."""

from __future__ import annotations

from segame_msgs.msg import PtzState

LINK_UP = PtzState.LINK_UP
LINK_CONNECTING = PtzState.LINK_CONNECTING
LINK_DOWN = PtzState.LINK_DOWN
LINK_AUTH_FAILED = PtzState.LINK_AUTH_FAILED
LINK_CONFIG_ERROR = PtzState.LINK_CONFIG_ERROR
LINK_LOCKED_OUT = PtzState.LINK_LOCKED_OUT
LINK_SESSIONS_FULL = PtzState.LINK_SESSIONS_FULL

LINK_NAMES = {
    LINK_UP: "up",
    LINK_CONNECTING: "connecting",
    LINK_DOWN: "down",
    LINK_AUTH_FAILED: "auth_failed",
    LINK_CONFIG_ERROR: "config_error",
    LINK_LOCKED_OUT: "locked_out",
    LINK_SESSIONS_FULL: "sessions_full",
}


def link_name(status: int) -> str:
    """The name of a link status value; an unknown value names itself rather than raising."""
    return LINK_NAMES.get(status, f"unknown({status})")
