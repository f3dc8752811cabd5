"""rosbags' rosbag2 writer, its MCAP storage extended for a long stream (used by
:mod:`scaractl.output.rosbag`; imported only there, inside the writer).

rosbags writes everything that makes the file a rosbag2 bag: the header (profile ``ros2``),
the schemas (ros2msg) and channels (CDR, QoS offers), the summary, the statistics and the
``rosbag2`` metadata record. Its storage handles one message per Python call (some 8 us a
message); this one compresses the chunks with zstd at level 1 and adds

* :meth:`write_rows`: rows of complete MCAP message records (one row per cycle, all of the
  same size), written into the chunks a batch at a time, their message indexes kept as arrays;
* :meth:`write_file`: one message whose bytes are a file, copied into a chunk of its own,
  uncompressed, block by block (a message as long as the stream is never in memory).

Chunks, message indexes and chunk indexes are laid out as the MCAP specification says
(https://mcap.dev/spec) and as rosbags' own storage writes them; each chunk carries the CRC-32
of its records. Tied to rosbags' storage internals: pinned to its minor version
(pyproject.toml); tests/test_ros.py reads the result with rosbags and the mcap package.
"""

from __future__ import annotations

import itertools
import zlib
from collections import defaultdict
from io import BytesIO
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import StoragePlugin
from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk, zstd

#: A chunk is closed once its records pass this many bytes (rosbags' own threshold).
CHUNK_BYTES = 1 << 20
#: zstd's level for the chunks: 1 compresses the stream's records 8.4:1 at 1.5 ns a byte,
#: rosbags' default (3) 8.8:1 at 3.1 ns (pick_12's bag, measured on this machine).
ZSTD_LEVEL = 1
#: Bytes copied at a time from a message's file.
COPY_BLOCK = 1 << 20
#: An MCAP message record's header: opcode, length, channel, sequence, log and publish time.
RECORD_HEADER = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"),
                          ("sequence", "<u4"), ("log_time", "<u8"), ("publish_time", "<u8")])
END = 2**63 - 1


def _u(value: int, size: int) -> bytes:
    return int(value).to_bytes(size, "little")


def _string(text: str) -> bytes:
    data = text.encode()
    return _u(len(data), 4) + data


def records(times: np.ndarray, messages: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """One row of MCAP message records per cycle: for each (channel id, (n, size) uint8
    messages), its record at ``times`` [ns] (log and publish time), in that order."""
    n = len(times)
    parts = []
    for channel, data in messages:
        head = np.zeros(n, RECORD_HEADER)
        head["op"] = 0x05
        head["length"] = RECORD_HEADER.itemsize - 9 + data.shape[1]
        head["channel"] = channel
        head["log_time"] = head["publish_time"] = times
        parts += [head.view(np.uint8).reshape(n, -1), data]
    return np.concatenate(parts, axis=1)


class StreamingMcapWriter(McapWriter):
    """rosbags' MCAP storage with :meth:`write_rows` and :meth:`write_file`."""

    def __init__(self, path: Path, compression) -> None:
        super().__init__(path, compression)
        if self.compression == "zstd":
            self.compressor = lambda data: zstd.compress(data, level=ZSTD_LEVEL)
        self.rows: dict[int, list[np.ndarray]] = defaultdict(list)   # (log time, offset) blocks

    def write_rows(self, block: np.ndarray, times: np.ndarray, channels: list[tuple[int, int]]) -> None:
        """``block`` (n, width) uint8: rows of message records (:func:`records`) at ``times``
        [ns, non-decreasing]; ``channels``: each record's (channel id, offset in a row)."""
        n, width = block.shape
        i = 0
        while i < n:
            at = self.chunk.bio.tell()
            j = min(n, i + max(1, (CHUNK_BYTES - at) // width + 1))
            self.chunk.bio.write(np.ascontiguousarray(block[i:j]).data)
            offsets = at + np.arange(j - i, dtype=np.uint64) * np.uint64(width)
            for channel, offset in channels:
                self.rows[channel].append(np.stack([times[i:j].astype(np.uint64),
                                                    offsets + np.uint64(offset)], axis=1))
                self.channel_stats[channel] += j - i
            first, last = int(times[i]), int(times[j - 1])
            self.chunk.message_start_time = min(first, self.chunk.message_start_time)
            self.chunk.message_end_time = max(last, self.chunk.message_end_time)
            self.message_start_time = min(first, self.message_start_time)
            self.message_end_time = max(last, self.message_end_time)
            if self.chunk.bio.tell() > CHUNK_BYTES:
                self.close_chunk()
            i = j

    def close_chunk(self) -> None:
        """The pending chunk, compressed, its message indexes written from arrays."""
        data = self.chunk.bio.getbuffer()
        index = {channel: np.array(entries, dtype=np.uint64).reshape(-1, 2)
                 for channel, entries in self.chunk.msgs.items()}
        for channel, blocks in self.rows.items():
            both = np.concatenate([index.get(channel, np.zeros((0, 2), np.uint64)), *blocks])
            index[channel] = both[np.argsort(both[:, 1], kind="stable")]
        compressed = self.compressor(data)
        self._chunk(self.chunk.message_start_time, self.chunk.message_end_time, [compressed],
                    len(data), zlib.crc32(data), self.compression, len(compressed), index)
        del data
        self.chunk = PendingChunk(END, 0, BytesIO(), defaultdict(list))
        self.rows = defaultdict(list)

    def write_file(self, connection, timestamp: int, path: Path) -> None:
        """One message on ``connection`` at ``timestamp`` [ns] whose bytes are the file ``path``,
        in a chunk of its own (uncompressed)."""
        if self.chunk.bio.tell():
            self.close_chunk()
        size = path.stat().st_size
        head = (b"\x05" + _u(RECORD_HEADER.itemsize - 9 + size, 8) + _u(connection.id, 2)
                + bytes(4) + _u(timestamp, 8) * 2)
        crc = zlib.crc32(head)
        for block in _blocks(path):
            crc = zlib.crc32(block, crc)
        total = len(head) + size
        self._chunk(timestamp, timestamp, itertools.chain([head], _blocks(path)), total, crc, "", total,
                    {connection.id: np.array([[timestamp, 0]], dtype=np.uint64)})
        self.channel_stats[connection.id] += 1
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)

    def _chunk(self, start: int, end: int, parts, size: int, crc: int, compression: str,
               stored: int, index: dict[int, np.ndarray]) -> None:
        """A chunk record of ``parts`` (``stored`` bytes; ``size`` uncompressed, of CRC-32
        ``crc``), then its message indexes; its chunk index kept for the summary."""
        fields = (_u(start, 8) + _u(end, 8) + _u(size, 8) + _u(crc, 4) + _string(compression)
                  + _u(stored, 8))
        chunk_start = self.bio.tell()
        self.bio.write(b"\x06" + _u(len(fields) + stored, 8) + fields)
        for part in parts:
            self.bio.write(part)
        chunk_end = self.bio.tell()
        offsets = b""
        for channel, entries in index.items():
            offsets += _u(channel, 2) + _u(self.bio.tell(), 8)
            body = entries.astype("<u8").tobytes()
            self.bio.write(b"\x07" + _u(6 + len(body), 8) + _u(channel, 2) + _u(len(body), 4) + body)
        rec = BytesIO()
        rec.write(_u(start, 8) + _u(end, 8) + _u(chunk_start, 8) + _u(chunk_end - chunk_start, 8)
                  + _u(len(offsets), 4) + offsets + _u(self.bio.tell() - chunk_end, 8)
                  + _string(compression) + _u(stored, 8) + _u(size, 8))
        self.chunks.append(rec)


def _blocks(path: Path):
    with open(path, "rb") as f:
        while block := f.read(COPY_BLOCK):
            yield block


class BagWriter(Writer):
    """rosbags' rosbag2 writer over :class:`StreamingMcapWriter`."""

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: StreamingMcapWriter}

    def write_rows(self, block: np.ndarray, times: np.ndarray, connections: list) -> None:
        """Rows of message records (:func:`records`, one record per connection, in that
        order, ``width`` bytes each row) at ``times`` [ns]."""
        offsets, at = [], 0
        for connection, width in connections:
            offsets.append((connection.id, at))
            at += width
        self.storage.write_rows(block, times, offsets)
        for connection, _ in connections:
            self.counts[connection.id] += len(times)
        self.min_timestamp = min(int(times[0]), self.min_timestamp)
        self.max_timestamp = max(int(times[-1]), self.max_timestamp)

    def write_file(self, connection, timestamp: int, path: Path) -> None:
        """One message whose serialized bytes are the file ``path``."""
        self.storage.write_file(connection, timestamp, path)
        self.counts[connection.id] += 1
        self.min_timestamp = min(timestamp, self.min_timestamp)
        self.max_timestamp = max(timestamp, self.max_timestamp)
