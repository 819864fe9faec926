"""Recordings of the suite: MCAP files with ROS 2 conventions, written from serialized messages.

ROS-free: the schema text, the writer, the reader (tolerant of a file cut
short), :func:`repair`, the exact CDR encoders and fast decoders and the gap
accounting need neither rclpy nor a ROS graph (only the installed ``.msg``
files), so the offline simulator, the live recorder and the analysis share
them. The simulator's recordings (:mod:`.simulated`, not imported here) take
their topic table from the contract, :mod:`sea_msgs_py`, and so import rclpy's
QoS types, though they too need no ROS graph.
"""

from .gaps import StampGaps, header_stamp_ns
from .reader import NotMcap, RecordedMessage, Recording, bag_files, read_messages
from .repair import repair
from .schema import DefinitionNotFound, message_definition, type_hash
from .writer import SEA_METADATA, RecordingError, RecordingWriter, split_path

__all__ = [
    "SEA_METADATA",
    "DefinitionNotFound",
    "NotMcap",
    "RecordedMessage",
    "Recording",
    "RecordingError",
    "RecordingWriter",
    "bag_files",
    "StampGaps",
    "header_stamp_ns",
    "message_definition",
    "read_messages",
    "repair",
    "split_path",
    "type_hash",
]
