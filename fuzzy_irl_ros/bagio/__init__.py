"""rosbag2-compatible (ROS 2 Jazzy, mcap storage) bag I/O in pure Python.

Importing this package does not import rclpy; ``write_message`` and
``read_messages`` import ``rclpy.serialization`` when called.

    from fuzzy_irl_ros.bagio import BagWriter, BagReader

    with BagWriter("runs/demo") as bag:
        bag.add_topic("/robot_pose", "geometry_msgs/msg/PoseStamped")
        bag.write_message("/robot_pose", pose_msg, log_time_ns)

    reader = BagReader("runs/demo").require({"/robot_pose": "geometry_msgs/msg/PoseStamped"})
    for m in reader.read_messages(["/robot_pose"]):
        m.topic, m.log_time_ns, m.msg

    recover("runs/killed", "runs/killed_recovered")  # a closed copy of what survives in a damaged bag
"""

from .errors import (
    BagDeserializeError,
    BagEmptyError,
    BagError,
    BagFormatError,
    BagNotFoundError,
    BagProfileError,
    BagSchemaError,
    BagTypeNotFoundError,
    BagWriteError,
)
from .qos import default_qos, normalize_qos
from .reader import BagMessage, BagReader, DecodedMessage
from .recover import RecoverReport, recover
from .schema import message_class, normalize_type_name, schema_text, type_hash, type_name_of
from .writer import BagWriter

__all__ = [
    "BagWriter",
    "BagReader",
    "BagMessage",
    "DecodedMessage",
    "recover",
    "RecoverReport",
    "BagError",
    "BagNotFoundError",
    "BagEmptyError",
    "BagFormatError",
    "BagProfileError",
    "BagSchemaError",
    "BagTypeNotFoundError",
    "BagDeserializeError",
    "BagWriteError",
    "schema_text",
    "type_hash",
    "message_class",
    "normalize_type_name",
    "type_name_of",
    "default_qos",
    "normalize_qos",
]
