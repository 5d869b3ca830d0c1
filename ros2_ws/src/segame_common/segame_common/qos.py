"""Named QoS profiles shared by every segame node, so publishers and subscribers match."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Plans (mounts, paths, summaries, markers): latched so a late subscriber still gets the last plan.
PLAN_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# High-rate state streams (PTZ state >= 10 Hz): newest sample wins, no history for late joiners.
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Sightings: events, keep a short queue so bursts are not dropped.
EVENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=50,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Camera frames: the newest frame wins (a tracker is better served by a skipped frame than a stale one),
# and a slow subscriber must never hold the publisher back. Reliable, because Fast DDS sends a raw frame
# (0.7-2.8 MB) as many fragments and best effort drops the whole frame when one fragment is lost: 15 fps
# published, 6-10 fps arrived on an idle host whichever builtin transport; reliable delivers all 15.
# KEEP_LAST 1 still never blocks the writer, which replaces an unacknowledged frame (a subscriber
# sleeping 0.5 s per frame left the publisher at 15 fps, its slowest publish call 6 ms at 1280x720).
IMAGE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
