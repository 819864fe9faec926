"""Read recordings back: topic, type, log and publish time and the decoded message.

Files are read sequentially with the mcap library's :class:`~mcap.stream_reader.StreamReader`
(the record stream, no summary or index needed), which is what makes a file
cut short by a killed recorder readable: every complete chunk before the cut is
decoded, the partial one is dropped, and :attr:`Recording.truncated` says so.
Messages come in file order (arrival order for our recorder). Decoding uses
mcap-ros2-support's decoder, built from each file's ``ros2msg`` schemas, so
neither rclpy nor our interfaces are needed to read a file.
"""

from __future__ import annotations

import re
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import Any, Callable, Collection, Iterable, Iterator, Sequence

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2._dynamic import generate_dynamic
from mcap_ros2.decoder import DecoderFactory

__all__ = ["NotMcap", "RecordedMessage", "Recording", "bag_files", "read_messages"]

MAGIC = b"\x89MCAP0\r\n"
_SPLIT_INDEX = re.compile(r"_(\d+)\.mcap$")


class NotMcap(ValueError):
    """A path that is not an MCAP file or a bag of them; ``str(err)`` names it and says why."""


def _check_mcap(path: Path) -> None:
    with open(path, "rb") as f:
        head = f.read(len(MAGIC))
    if head != MAGIC:
        raise NotMcap(f"{path}: not an MCAP file (it starts with {head[:8]!r}, an MCAP file with {MAGIC!r})")


def bag_files(directory: Path) -> list[Path]:
    """The MCAP files of a bag directory (what ``ros2 bag record`` writes), in recording order.

    With ``metadata.yaml``: its ``relative_file_paths`` (storage ``mcap`` only). Without (a recorder
    that was killed): every ``*.mcap`` in the directory, ordered by the split index ``_<n>``.
    """
    meta = directory / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            storage, names = info["storage_identifier"], info["relative_file_paths"]
        except (yaml.YAMLError, KeyError, TypeError) as err:
            raise NotMcap(f"{meta}: not rosbag2 bag metadata ({type(err).__name__}: {err})") from None
        if storage != "mcap":
            raise NotMcap(
                f"{directory}: storage {storage!r} is not supported (only MCAP bags: "
                f"ros2 bag record -s mcap, the default since Iron)"
            )
        if info.get("compression_mode"):
            raise NotMcap(
                f"{directory}: compression_mode {info['compression_mode']!r} (whole-file compression) "
                "is not supported; decompress the files or record with chunk compression"
            )
        files = [directory / PurePath(n).name for n in names]  # older rosbag2 wrote "bag/bag_0.mcap"
        missing = [str(p) for p in files if not p.is_file()]
        if missing:
            raise FileNotFoundError(f"{meta} lists files that are not there: {', '.join(missing)}")
        return files
    files = sorted(
        directory.glob("*.mcap"),
        key=lambda p: (int(m.group(1)) if (m := _SPLIT_INDEX.search(p.name)) else -1, p.name),
    )
    if not files:
        raise NotMcap(f"{directory}: a directory without metadata.yaml or *.mcap files")
    return files


_CUT = (
    McapError,
    struct.error,
    EOFError,
    zlib.error,
    ValueError,
    RuntimeError,
)  # what a cut-off record raises


@dataclass(frozen=True)
class RecordedMessage:
    """One message of a recording; ``message`` is the decoded object (``None`` when not decoded)."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    message: Any
    data: bytes


@dataclass
class Recording:
    """One recording: one file or the files of a split recording, read in the order given.

    ``metadata`` (``{record name: {key: value}}``), ``topics`` (``{topic: type}``)
    and ``truncated`` are filled as :meth:`messages` reads.
    """

    paths: Sequence[Path]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    topics: dict[str, str] = field(default_factory=dict)
    truncated: list[str] = field(default_factory=list)
    channel_metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    bytes_read: int = 0
    _schema_text: dict[str, bytes] = field(default_factory=dict, repr=False)
    _decoders: dict[str, Callable[[bytes], Any]] = field(default_factory=dict, repr=False)

    @classmethod
    def open(cls, paths: str | Path | Iterable[str | Path]) -> "Recording":
        """Files in the order given; a directory is a bag (:func:`bag_files`).

        Raises
        ------
        FileNotFoundError
            A path does not exist.
        NotMcap
            A file is not MCAP, or a directory is not a bag of MCAP files.
        """
        if isinstance(paths, (str, Path)):
            paths = [paths]
        out: list[Path] = []
        for p in map(Path, paths):
            if p.is_dir():
                out.extend(bag_files(p))
            elif p.is_file():
                out.append(p)
            else:
                raise FileNotFoundError(f"no recording at {p}")
        for p in out:
            _check_mcap(p)
        return cls(out)

    def messages(
        self, topics: Iterable[str] | None = None, decode: bool | Collection[str] = True
    ) -> Iterator[RecordedMessage]:
        """Every message (of ``topics``, if given) in file order.

        ``decode``: ``True`` decodes every message, ``False`` none (``message`` is
        ``None``; :meth:`decode` does it later), a collection of topics only those.
        """
        wanted = set(topics) if topics is not None else None
        self.bytes_read = 0
        for path in self.paths:
            yield from self._read_file(path, wanted, decode)
            self.bytes_read += path.stat().st_size

    @property
    def size(self) -> int:
        """Bytes in all files (with :attr:`bytes_read`, a measure of progress)."""
        return sum(p.stat().st_size for p in self.paths)

    def schema_text(self, type_name: str) -> str:
        """The ``ros2msg`` schema text this recording stores for ``type_name`` (after a read)."""
        return self._schema_text[type_name].decode()

    def decode(self, m: RecordedMessage) -> Any:
        """Decode a message read with ``decode=False`` (generic decoder, from the file's schema)."""
        fn = self._decoders.get(m.type)
        if fn is None:
            fn = generate_dynamic(m.type, self._schema_text[m.type].decode())[m.type]
            self._decoders[m.type] = fn
        return fn(m.data)

    def _read_file(
        self, path: Path, wanted: set[str] | None, decode: bool | Collection[str]
    ) -> Iterator[RecordedMessage]:
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        decoders: dict[int, Callable[[bytes], Any] | None] = {}
        factory = DecoderFactory()
        before = self.bytes_read
        with open(path, "rb") as f:
            records = StreamReader(f, skip_magic=False).records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    self.bytes_read = before
                    return
                except _CUT as err:
                    self.truncated.append(
                        f"{path}: stopped at byte {f.tell()}: {type(err).__name__} {err}".strip()
                    )
                    self.bytes_read = before
                    return
                if isinstance(record, Message):
                    channel = channels[record.channel_id]
                    if wanted is not None and channel.topic not in wanted:
                        continue
                    msg = None
                    if decode is True or (decode is not False and channel.topic in decode):
                        if record.channel_id not in decoders:
                            schema = schemas.get(channel.schema_id)
                            decoders[record.channel_id] = factory.decoder_for(
                                channel.message_encoding, schema
                            )
                        fn = decoders[record.channel_id]
                        msg = fn(record.data) if fn is not None else None
                    type_name = schemas[channel.schema_id].name if channel.schema_id in schemas else ""
                    self.bytes_read = before + f.tell()
                    yield RecordedMessage(
                        channel.topic, type_name, record.log_time, record.publish_time, msg, record.data
                    )
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                    self._schema_text[record.name] = record.data
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    self.topics[record.topic] = (
                        schemas[record.schema_id].name if record.schema_id in schemas else ""
                    )
                    self.channel_metadata[record.topic] = dict(record.metadata)
                elif isinstance(record, Metadata):
                    self.metadata.setdefault(record.name, {}).update(record.metadata)

    def scan_channels(self) -> dict[str, str]:
        """Fill :attr:`topics` and :attr:`channel_metadata` without decoding: from the summary of
        finished files, by reading the record stream of a file without one (cut short)."""
        for path in self.paths:
            try:
                with open(path, "rb") as f:
                    summary = make_reader(f).get_summary()
            except _CUT:
                summary = None
            if summary is None:
                for _ in self._read_file(path, set(), decode=False):
                    pass
                continue
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                if schema is not None:
                    self._schema_text[schema.name] = schema.data
                self.topics[channel.topic] = schema.name if schema else ""
                self.channel_metadata[channel.topic] = dict(channel.metadata)
        return dict(self.topics)


def read_messages(
    paths: str | Path | Iterable[str | Path], topics: Iterable[str] | None = None, decode: bool = True
) -> Iterator[RecordedMessage]:
    """Shorthand for ``Recording.open(paths).messages(topics, decode)``."""
    return Recording.open(paths).messages(topics, decode)
