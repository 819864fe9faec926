"""Received-vs-expected accounting for periodic, stamped topics (e.g. 1 kHz ``joint_states``).

The driver stamps every sample with its tick time, so the stamps alone say how
many samples a topic should have carried between the first and the last one
seen: ``expected = round((last - first) / period) + 1``. Anything missing was
lost on the way (DDS, a full queue, a slow recorder) or never published (a
driver overrun; its ``skipped_ticks`` in /diagnostics tells which). A *gap* is a
step between consecutive stamps of more than 1.8 periods, so a sample that is
late by less than 0.8 of a period (wake-up jitter) is not taken for a missing
one; ``lost`` does not depend on that threshold. The stamp is
read from the serialized message itself (a standard header is the first field,
right after the 4-byte CDR encapsulation), so nothing is deserialized.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

__all__ = ["header_stamp_ns", "StampGaps"]

_STAMP = struct.Struct("<iI")


def header_stamp_ns(cdr: bytes) -> int:
    """Stamp [ns] of a little-endian CDR message whose first field is a ``std_msgs/Header``."""
    sec, nanosec = _STAMP.unpack_from(cdr, 4)
    return sec * 1_000_000_000 + nanosec


@dataclass
class StampGaps:
    """Gap counter of one topic with nominal period ``period_ns``."""

    period_ns: int
    received: int = 0
    first_ns: int = 0
    last_ns: int = 0
    gaps: int = 0
    missing_in_gaps: int = 0
    out_of_order: int = 0

    def add(self, stamp_ns: int) -> None:
        """Account one received sample."""
        if self.received == 0:
            self.first_ns = self.last_ns = stamp_ns
        elif stamp_ns <= self.last_ns:
            self.out_of_order += 1
        else:
            step = stamp_ns - self.last_ns
            if step * 5 > 9 * self.period_ns:
                self.gaps += 1
                self.missing_in_gaps += max(0, round(step / self.period_ns) - 1)
            self.last_ns = stamp_ns
        self.received += 1

    @property
    def expected(self) -> int:
        """Samples the stamps say were due from the first to the last one received."""
        if self.received == 0:
            return 0
        return int(round((self.last_ns - self.first_ns) / self.period_ns)) + 1

    @property
    def lost(self) -> int:
        return max(0, self.expected - self.received)

    def summary(self) -> dict[str, int]:
        return {
            "received": self.received,
            "expected": self.expected,
            "lost": self.lost,
            "gaps": self.gaps,
            "out_of_order": self.out_of_order,
        }
