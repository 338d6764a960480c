"""Shared helpers of the bag reader scripts: decoded messages as JSON-able values."""

import dataclasses


def to_jsonable(value):
    """A decoded ROS message (mcap_ros2 or rosbags object) as plain JSON values."""
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, (bytes, bytearray, memoryview)):
        return list(bytes(value))
    if hasattr(value, "tolist"):  # numpy arrays and scalars (rosbags)
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if dataclasses.is_dataclass(value):  # rosbags messages
        return {
            f.name: to_jsonable(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.name != "__msgtype__"
        }
    slots = getattr(type(value), "__slots__", None)  # mcap_ros2 messages
    if slots:
        return {name: to_jsonable(getattr(value, name)) for name in slots}
    raise TypeError(f"cannot convert {type(value)!r}")


def header_stamp_ns(message):
    """The header stamp (ns) of a message with a header, or of the first element of a TFMessage or a
    MarkerArray; None for a message without one."""
    header = getattr(message, "header", None)
    for array in ("transforms", "markers"):
        elements = getattr(message, array, None)
        if header is None and elements is not None and len(elements) > 0:
            header = elements[0].header
    if header is None:
        return None
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


class TopicLog:
    """Per-topic record of what a reader decoded."""

    def __init__(self):
        self.topics = {}

    def add(self, topic, log_time, message):
        entry = self.topics.setdefault(
            topic, {"count": 0, "log_times": [], "stamps": [], "first": None, "last": None}
        )
        entry["count"] += 1
        entry["log_times"].append(int(log_time))
        entry["stamps"].append(header_stamp_ns(message))
        decoded = to_jsonable(message)
        if entry["first"] is None:
            entry["first"] = decoded
        entry["last"] = decoded
