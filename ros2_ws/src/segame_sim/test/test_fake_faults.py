"""The fake cameras' fault hook: a reboot ends by time or when another mode is set, the camera re-homed."""

import time

from segame_sim.fakes.faults import Faults


def recorder():
    events = []
    return events, Faults(on_reboot_start=lambda: events.append("down"), on_reboot_end=lambda: events.append("up"))


def test_an_untimed_reboot_lasts_until_another_mode_is_set():
    events, faults = recorder()
    faults.set("reboot", 0.0)
    time.sleep(0.05)
    assert faults.active() == "reboot" and events == ["down"]
    faults.set("none")
    assert faults.active() == "none" and events == ["down", "up"] and faults.reboots == 1


def test_a_timed_reboot_ends_once_and_a_later_mode_does_not_end_it_again():
    events, faults = recorder()
    faults.set("reboot", 0.01)
    time.sleep(0.05)
    assert faults.active() == "none" and events == ["down", "up"]
    faults.set("slow", 0.0, 0.5)
    assert events == ["down", "up"] and faults.respond_delay() == 0.5 and faults.reboots == 1
