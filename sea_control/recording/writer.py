"""MCAP writer for already-serialized ROS 2 messages: chunked, indexed, compressed, split.

The hot path is :meth:`RecordingWriter.write`: CDR bytes in, one
``mcap.Writer.add_message`` call, nothing decoded. Files follow the rosbag2
conventions of :mod:`.rosbag2`, so ``ros2 bag info/play`` and any MCAP reader
open them.

Crash safety: the mcap library builds each chunk in memory and writes it in one
piece when it reaches ``chunk_size``; the stream below hands every write straight
to the kernel (no user-space buffer), so after a SIGKILL the file holds every
completed chunk and loses at most the chunk being built (``chunk_size`` bytes of
uncompressed messages). Such a file has no summary; read it with
:func:`sea_control.recording.reader.read_messages` (sequential, stops cleanly at
the cut) or repair it with ``mcap recover`` from the MCAP CLI.

Write errors (unwritable path, full disk) raise :class:`RecordingError` whose
message names the file and the OS reason.
"""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from mcap.writer import CompressionType, IndexType, Writer

from . import rosbag2
from .schema import message_definition, type_hash

__all__ = ["SEA_METADATA", "RecordingError", "RecordingWriter", "split_path"]

SEA_METADATA = "sea_control"
"""Name of the metadata record with the suite's own facts (source, scenario, plant and impedance
parameters)."""

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class RecordingError(OSError):
    """The recording cannot be written; ``str(err)`` names the file and the reason."""


class _DirectFile:
    """Write-only file whose writes go straight to the kernel (no buffer lost on SIGKILL)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        except OSError as err:
            raise RecordingError(err.errno, f"cannot create recording {path}: {err.strerror}") from None
        self._pos = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            try:
                n = os.write(self._fd, view)
            except OSError as err:
                raise RecordingError(
                    err.errno, f"cannot write recording {self.path}: {err.strerror}"
                ) from None
            view = view[n:]
            self._pos += n
        return len(data)

    def tell(self) -> int:
        return self._pos

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def split_path(path: Path, index: int) -> Path:
    """File ``index`` of a split recording: the path itself, then ``<stem>_<index>.mcap``."""
    return path if index == 0 else path.with_name(f"{path.stem}_{index}{path.suffix or '.mcap'}")


@dataclass
class _Topic:
    info: rosbag2.TopicInfo
    channel_id: int = 0
    total: int = 0


@dataclass
class _File:
    path: Path
    stream: _DirectFile
    writer: Writer
    start_ns: int = -1
    end_ns: int = 0
    count: int = 0


class RecordingWriter:
    """Serialized ROS 2 messages -> one MCAP file, or several when split by size or duration.

    Parameters
    ----------
    path
        The (first) file; split files follow :func:`split_path`.
    compression
        ``"zstd"`` (default), ``"lz4"`` or ``"none"`` (chunk compression).
    chunk_size
        Uncompressed chunk size [bytes]; also the most a SIGKILL can lose.
    split_size
        Start a new file once this many bytes are written (0: never).
    split_duration_ns
        Start a new file once a file spans this much log time (0: never).
    metadata
        Extra metadata records ``{name: {key: value}}`` written at the start of every file.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        compression: str = "zstd",
        chunk_size: int = 256 * 1024,
        split_size: int = 0,
        split_duration_ns: int = 0,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
    ) -> None:
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {', '.join(_COMPRESSION)}, got {compression!r}")
        self._base = Path(path)
        self._compression = _COMPRESSION[compression]
        self._chunk_size = int(chunk_size)
        self._split_size = int(split_size)
        self._split_ns = int(split_duration_ns)
        self._metadata = {k: dict(v) for k, v in (metadata or {}).items()}
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._definitions: dict[str, str] = {}
        self._done: list[rosbag2.FileInfo] = []
        self.paths: list[Path] = []
        self._file: _File | None = None
        self._open(0)

    # ------------------------------------------------------------------ files
    def _open(self, index: int) -> None:
        path = split_path(self._base, index)
        stream = _DirectFile(path)
        # mcap's hint names file types only; it uses write() and tell(), which _DirectFile has.
        writer = Writer(
            stream,  # type: ignore[arg-type]
            chunk_size=self._chunk_size,
            compression=self._compression,  # type: ignore[arg-type]
            index_types=IndexType.ALL,
            use_chunking=True,
        )
        self._file = _File(path, stream, writer)
        self.paths.append(path)
        self._schemas = {}
        writer.start(profile=rosbag2.PROFILE, library="sea_control recorder (mcap python)")
        for name, data in self._metadata.items():
            writer.add_metadata(name, data)
        for topic in self._topics.values():
            self._register(topic)

    def _register(self, topic: _Topic) -> None:
        f = self._file
        assert f is not None
        type_name = topic.info.type
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            text = self._definitions.get(type_name) or message_definition(type_name)
            schema_id = f.writer.register_schema(type_name, rosbag2.SCHEMA_ENCODING, text.encode())
            self._schemas[type_name] = schema_id
        meta = {
            "offered_qos_profiles": rosbag2.qos_yaml(topic.info.offered_qos_profiles),
            "topic_type_hash": topic.info.type_description_hash,
        }
        topic.channel_id = f.writer.register_channel(
            topic.info.name, rosbag2.MESSAGE_ENCODING, schema_id, meta
        )

    def _finish_file(self) -> None:
        f = self._file
        if f is None:
            return
        self._file = None
        try:
            # As rosbag2 does: every file so far, and the counts over all of them.
            topics = [
                rosbag2.TopicInfo(
                    t.info.name,
                    t.info.type,
                    t.info.offered_qos_profiles,
                    t.info.type_description_hash,
                    t.total,
                )
                for t in self._topics.values()
            ]
            start = max(f.start_ns, 0)
            self._done.append(rosbag2.FileInfo(f.path.name, start, max(f.end_ns, start), f.count))
            text = rosbag2.bag_metadata_yaml(topics, self._done)
            f.writer.add_metadata(rosbag2.METADATA_NAME, {"serialized_metadata": text})
            f.writer.finish()
        finally:
            f.stream.close()

    # ------------------------------------------------------------------ API
    def add_topic(
        self,
        name: str,
        type_name: str,
        offered_qos_profiles: Sequence[Mapping[str, Any]] = (),
        *,
        definition: str | None = None,
        description_hash: str | None = None,
    ) -> None:
        """Declare a topic (``type_name`` like ``sensor_msgs/msg/JointState``); idempotent.

        ``offered_qos_profiles`` are the publishers' QoS in the layout of :func:`.rosbag2.qos_profile`.

        ``definition`` and ``description_hash`` default to the installed ones
        (:func:`.schema.message_definition`, :func:`.schema.type_hash`); a copy of
        another recording passes that recording's own.
        """
        if name in self._topics:
            return
        if definition is not None:
            self._definitions[type_name] = definition
        digest = type_hash(type_name) if description_hash is None else description_hash
        topic = _Topic(rosbag2.TopicInfo(name, type_name, [dict(p) for p in offered_qos_profiles], digest))
        self._topics[name] = topic
        self._register(topic)

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int, sequence: int = 0) -> None:
        """Append one serialized message (times in ns since the epoch).

        Raises
        ------
        RecordingError
            The file cannot be written (e.g. ENOSPC); the writer is closed.
        KeyError
            ``topic`` was not declared with :meth:`add_topic`.
        """
        f = self._file
        if f is None:
            raise RecordingError(errno.EBADF, f"recording {self._base} is closed")
        t = self._topics[topic]
        if self._split_ns and f.start_ns >= 0 and log_time - f.start_ns >= self._split_ns:
            self._rotate()
            f = self._file
            assert f is not None
        if f.start_ns < 0:
            f.start_ns = log_time
        f.start_ns = min(f.start_ns, log_time)
        f.end_ns = max(f.end_ns, log_time)
        try:
            f.writer.add_message(t.channel_id, log_time, data, publish_time, sequence)
        except RecordingError:
            self._abandon()
            raise
        f.count += 1
        t.total += 1
        if self._split_size and f.stream.tell() >= self._split_size:
            self._rotate()

    def _rotate(self) -> None:
        index = len(self.paths)
        try:
            self._finish_file()
            self._open(index)
        except RecordingError:
            self._abandon()
            raise

    def _abandon(self) -> None:
        """After a write error: close the descriptor, keep what reached the disk."""
        if self._file is not None:
            self._file.stream.close()
            self._file = None

    @property
    def bytes_written(self) -> int:
        """Bytes on disk in all files so far (completed chunks)."""
        done = sum(p.stat().st_size for p in self.paths[:-1] if p.exists())
        return done + (self._file.stream.tell() if self._file else 0)

    def counts(self) -> dict[str, int]:
        """Messages written per topic, over all files."""
        return {name: t.total for name, t in self._topics.items()}

    @property
    def closed(self) -> bool:
        return self._file is None

    def close(self) -> list[Path]:
        """Write the last chunk, the summary and the ``rosbag2`` metadata; return the file paths."""
        if self._file is not None:
            try:
                self._finish_file()
            except RecordingError:
                self._abandon()
                raise
        return list(self.paths)

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
