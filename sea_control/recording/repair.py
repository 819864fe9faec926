"""Copy a recording cut short (a killed recorder) into a complete, indexed MCAP file.

A file without its summary is readable sequentially (:class:`.reader.Recording`),
but tools that seek (``ros2 bag info``/``play``, Foxglove) want the summary, the
indexes and the ``rosbag2`` metadata record. :func:`repair` reads every complete
chunk and writes the messages again, with the original schemas, channel
metadata (offered QoS, type hash) and metadata records; the result is what the
recorder would have written had it stopped at the cut. The MCAP CLI's
``mcap recover IN -o OUT`` does the same without this package.

Usage: ``python -m sea_control.recording.repair IN.mcap OUT.mcap``
"""

from __future__ import annotations

import sys
from pathlib import Path

from .reader import Recording
from .rosbag2 import METADATA_NAME, parse_qos_yaml
from .writer import RecordingWriter

__all__ = ["repair", "main"]


def repair(source: str | Path, target: str | Path, compression: str = "zstd") -> dict[str, int]:
    """Write the complete part of ``source`` to ``target``; returns the messages copied per topic."""
    rec = Recording.open(source)
    topics = rec.scan_channels()
    meta = {name: data for name, data in rec.metadata.items() if name != METADATA_NAME}
    writer = RecordingWriter(target, compression=compression, metadata=meta)
    try:
        for topic, type_name in topics.items():
            channel = rec.channel_metadata.get(topic, {})
            writer.add_topic(
                topic,
                type_name,
                parse_qos_yaml(channel.get("offered_qos_profiles", "")),
                definition=rec.schema_text(type_name),
                description_hash=channel.get("topic_type_hash", ""),
            )
        for m in rec.messages(decode=False):
            writer.write(m.topic, m.data, m.log_time, m.publish_time)
    finally:
        writer.close()
    return writer.counts()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    try:
        counts = repair(args[0], args[1])
    except (OSError, ValueError) as err:
        print(f"repair: error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {args[1]}: " + ", ".join(f"{t} {n}" for t, n in counts.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
