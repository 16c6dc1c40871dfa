"""Faults of the radio link (dropped, corrupted and delayed frames), seeded, per direction."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class LinkFaults:
    """Faults of the radio link, per frame and per direction, seeded.

    - drop: the frame vanishes (a radio packet lost after its retries);
    - corrupt: one random bit of the frame flips;
    - delay: the frame and everything behind it in that direction wait `delay_s` (a radio
      stall: XBee transparent mode does not reorder);
    - silence_after_s: from this time on the robot sends nothing (the PC sees no reports);
    - deaf_after_s: from this time on the robot hears nothing (its watchdog fires)."""

    drop: float = 0.0
    corrupt: float = 0.0
    delay: float = 0.0
    delay_s: float = 0.2
    seed: int = 0
    silence_after_s: float | None = None
    deaf_after_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("drop", "corrupt", "delay"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"link fault {name}: a probability in [0, 1], got {value}")
        if self.delay_s < 0:
            raise ValueError(f"link fault delay_s: must be >= 0, got {self.delay_s}")


@dataclass
class FaultyChannel:
    """One direction of the link: frames in, frames out when due, with the faults applied."""

    faults: LinkFaults
    rng: np.random.Generator
    frames: int = 0
    dropped: int = 0
    corrupted: int = 0
    delayed: int = 0
    _partial: bytearray = field(default_factory=bytearray)
    _queue: deque[bytes] = field(default_factory=deque)
    _stall_until: float = -math.inf

    def push(self, data: bytes, t: float) -> None:
        """Bytes into the channel; complete frames (ended by 0x00) meet the faults."""
        self._partial += data
        while (end := self._partial.find(0)) >= 0:
            frame = bytes(self._partial[:end + 1])
            del self._partial[:end + 1]
            self._one(frame, t)

    def _one(self, frame: bytes, t: float) -> None:
        self.frames += 1
        f = self.faults
        if f.drop and self.rng.random() < f.drop:
            self.dropped += 1
            return
        if f.corrupt and len(frame) > 1 and self.rng.random() < f.corrupt:
            data = bytearray(frame)
            i = int(self.rng.integers(0, len(data) - 1))  # not the delimiter
            data[i] ^= 1 << int(self.rng.integers(0, 8))
            frame = bytes(data)
            self.corrupted += 1
        if f.delay and self.rng.random() < f.delay and t >= self._stall_until:
            self._stall_until = t + f.delay_s
            self.delayed += 1
        self._queue.append(frame)

    def pull(self, t: float) -> bytes:
        if t < self._stall_until or not self._queue:
            return b""
        out = b"".join(self._queue)
        self._queue.clear()
        return out

    def as_dict(self) -> dict[str, int]:
        return {"frames": self.frames, "dropped": self.dropped, "corrupted": self.corrupted,
                "delayed": self.delayed}

