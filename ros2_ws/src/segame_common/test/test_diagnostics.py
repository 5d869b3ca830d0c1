"""The diagnostics helper builds the status a monitor reads, and refuses a level that is not one."""

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from segame_common.diagnostics import WARN, diagnostic_status


def test_status_carries_level_message_and_values_in_order():
    s = diagnostic_status("segame/x", "cam1", WARN, "slow", {"fps": 12.5, "state": "up"})
    assert s.level == DiagnosticStatus.WARN and s.name == "segame/x" and s.hardware_id == "cam1"
    assert [(v.key, v.value) for v in s.values] == [("fps", "12.5"), ("state", "up")]


def test_bad_level_is_refused():
    with pytest.raises(ValueError, match="level"):
        diagnostic_status("segame/x", "", 7, "?")
