"""Every link state of PtzState has exactly one name, and the names are distinct."""

from segame_common.link_status import LINK_NAMES, link_name
from segame_msgs.msg import PtzState


def test_every_message_constant_has_one_distinct_name():
    constants = {getattr(PtzState, n) for n in dir(PtzState) if n.startswith("LINK_") and n.isupper()}
    assert constants == set(LINK_NAMES)
    assert len(set(LINK_NAMES.values())) == len(LINK_NAMES)


def test_unknown_value_is_named_not_raised():
    assert link_name(PtzState.LINK_UP) == "up"
    assert link_name(200) == "unknown(200)"
