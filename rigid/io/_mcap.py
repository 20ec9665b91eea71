"""MCAP logs with JSON or binary float64 messages (package ``mcap``).

Reading
    Every channel with ``message_encoding == "json"`` or ``"rigid-f64le"`` is read.  A message is either one sample
    (``{"t": 0.001, "z_left": 1.2, ...}``) or a block of samples (``{"t": [...], "z_left":
    [...]}``).  Time is the ``t`` field when present, else the message log time (ns, shifted
    so that the first sample is at ``t = 0``; within a block without ``t`` the samples are
    spaced by the median block period / block length).  Units come from the channel metadata
    entry ``units`` (JSON text, ``{"z_left": "mm"}``) or from bracketed field names.  The rig
    description is the TOML text of the metadata record named ``rig`` (key ``toml``).
    Messages are taken in log-time order (stable).  Several JSON topics are merged when they
    share the same time stamps.

Binary messages (``rigid-f64le``)
    The channel metadata entry ``fields`` lists the field names (JSON text, ``["t", "z_left
    [mm]", ...]``, bracket units allowed as in JSON messages); a message is a block of ``m``
    samples: the ``m`` little-endian IEEE-754 float64 values of the first field, then those of
    the second, and so on (``8 * m * len(fields)`` bytes, no header; ``m`` may differ from
    message to message).  NaN marks a missing sample, as ``null`` in JSON.  A payload whose
    length is not a whole number of samples is a SweepFormatError naming topic and message.
    No schema record is used (``schema_id`` 0).  Decoding is a copy per message (written in
    LZ4-compressed chunks): about the speed of reading Parquet, ten times that of JSON.

Writing
    One topic (``/sweep``), blocks of ``block_size`` samples per message (``t`` included, so the
    round trip is bit-exact: JSON floats use Python's shortest round-trip ``repr``), or one
    message per sample with ``block_size=1``.  NaN is written as ``null``.  ``encoding="binary"``
    writes ``rigid-f64le`` messages instead (what ``save_sweep`` writes unless told
    ``mcap_encoding="json"``).
"""

from __future__ import annotations

import json
import os
import struct
import zlib
from collections.abc import Callable, Iterator, KeysView
from typing import Any

import numpy as np

from rigid.exceptions import SweepFormatError
from rigid.io._table import RawTable, Selector
from rigid.units import split_unit

__all__ = ["read_mcap", "write_mcap", "TOPIC", "BINARY_ENCODING", "ENCODINGS", "declared_chunks"]

TOPIC = "/sweep"
#: the message encoding of binary blocks (little-endian float64, field after field)
BINARY_ENCODING = "rigid-f64le"
#: ``write_mcap(encoding=...)`` -> MCAP message encoding
ENCODINGS = {"json": "json", "binary": BINARY_ENCODING}
_F64 = np.dtype("<f8")

try:  # optional accelerator: about 4x faster than json for long float arrays
    import orjson as _orjson

    _loads = _orjson.loads
    _JSONError: tuple[type[Exception], ...] = (ValueError, _orjson.JSONDecodeError)
except ImportError:  # pragma: no cover - depends on the environment
    _loads = json.loads
    _JSONError = (ValueError,)


def _mcap_errors() -> tuple[type[Exception], ...]:
    from mcap.exceptions import McapError

    errs: list[type[Exception]] = [McapError, EOFError, OSError, struct.error, zlib.error, KeyError]
    try:
        import zstandard

        errs.append(zstandard.ZstdError)
    except ImportError:  # pragma: no cover
        pass
    return tuple(errs)


_MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER, _OP_CHUNK, _OP_DATA_END = 0x02, 0x06, 0x0F
#: records walked before an unchunked file is left to the file-size bound
_WALK_LIMIT = 100_000


def _frame_content_size(compression: str, head: bytes) -> int:
    """The decompressed size a zstd or LZ4 frame header declares (0 when it declares none)."""
    try:
        if compression == "zstd":
            import zstandard

            n = zstandard.frame_content_size(head)
            return n if n > 0 else 0
        if compression == "lz4":
            import lz4.frame

            return int(lz4.frame.get_frame_info(head).get("content_size") or 0)
    except Exception:  # noqa: BLE001 - a damaged frame header: the reader reports it
        return 0
    return 0


def _lz4_frame_size(f: Any, offset: int, length: int, stop_at: float | None) -> int:
    """The decompressed size of the LZ4 frame of ``length`` bytes at ``offset`` of ``f``,
    counted by decompressing it in pieces of at most 4 MiB (constant memory), stopping once
    the count passes ``stop_at``: a frame header that declares no content size hides nothing."""
    import lz4.frame

    d = lz4.frame.LZ4FrameDecompressor()
    f.seek(offset)
    left, total = length, 0
    while left > 0 and not d.eof:
        data = f.read(min(left, 1 << 20))
        if not data:
            break
        left -= len(data)
        while True:
            total += len(d.decompress(data, max_length=1 << 22))
            if stop_at is not None and total > stop_at:
                return total
            if d.eof or d.needs_input:
                break
            data = b""
    return total


def declared_chunks(path: str, stop_at: float | None = None) -> tuple[float, float, int] | None:
    """``(total, largest, count)`` of the decompressed sizes the chunk records of an MCAP file
    declare, read from the record headers alone: each chunk's ``uncompressed_size``, or the
    larger size its zstd/LZ4 frame header declares.  An LZ4 frame that declares no content size
    is counted by decompressing it in bounded pieces (:func:`_lz4_frame_size`), up to
    ``stop_at`` bytes in all (the memory budget: past it the count is enough to refuse).  None
    when the file is not MCAP or has no chunk among its first records (its messages are in the
    file itself: the file size bounds them)."""
    total = largest = 0.0
    count = walked = 0
    with open(path, "rb") as f:
        if f.read(len(_MAGIC)) != _MAGIC:
            return None
        size = os.fstat(f.fileno()).st_size
        pos = len(_MAGIC)
        while pos + 9 <= size and walked < (_WALK_LIMIT if not count else 1 << 62):
            head = f.read(9)
            if len(head) < 9:
                break
            op, length = struct.unpack("<BQ", head)
            walked += 1
            if op in (_OP_FOOTER, _OP_DATA_END):
                break
            if op == _OP_CHUNK:
                body = f.read(min(length, 36 + 255 + 8 + 32))
                if len(body) < 36:
                    break
                usize = struct.unpack_from("<Q", body, 16)[0]
                n = struct.unpack_from("<I", body, 28)[0]
                compression = body[32 : 32 + n].decode("ascii", "replace") if n < 256 else ""
                frame = body[32 + n + 8 :] if n < 256 else b""
                declared = float(max(usize, _frame_content_size(compression, frame)))
                if compression == "lz4" and not _frame_content_size(compression, frame) and len(body) >= 32 + n + 8:
                    records = min(struct.unpack_from("<Q", body, 32 + n)[0], max(size - (pos + 9 + 32 + n + 8), 0))
                    room = None if stop_at is None else max(stop_at - total, 0.0)
                    declared = max(declared, float(_lz4_frame_size(f, pos + 9 + 32 + n + 8, records, room)))
                total += declared
                largest = max(largest, declared)
                count += 1
                if stop_at is not None and total > stop_at:
                    break
            pos += 9 + length
            f.seek(pos)
    return (total, largest, count) if count else None


def _to_array(values: object) -> np.ndarray:
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        if isinstance(values, list):
            return np.array([np.nan if v is None else v for v in values], dtype=object)
        return np.array(np.nan if values is None else values, dtype=object)


def _decode_topic(path: str, topic: str, payloads: list[bytes], log_times: np.ndarray) -> dict[str, np.ndarray]:
    """Decode the JSON payloads of one topic into columns (field name -> array)."""
    try:
        first = _loads(payloads[0])
    except _JSONError as e:
        raise SweepFormatError(path, f"topic {topic}, message 1 is not JSON ({e})") from None
    if not isinstance(first, dict):
        raise SweepFormatError(path, f"topic {topic}: messages must be JSON objects of channel values")
    block = any(isinstance(v, list) for v in first.values())
    parts: dict[str, list] = {k: [] for k in first}
    lengths = np.ones(len(payloads), dtype=np.int64)
    keys = first.keys()
    for i, p in enumerate(payloads):
        try:
            d = first if i == 0 else _loads(p)
        except _JSONError as e:
            raise SweepFormatError(path, f"topic {topic}, message {i + 1} is not JSON ({e})") from None
        if not isinstance(d, dict) or d.keys() != keys:
            raise SweepFormatError(path, f"topic {topic}, message {i + 1} has other fields than message 1",
                                   "every message must carry the same channels")
        if not block:
            for k, v in d.items():
                parts[k].append(v)
            continue
        n = -1
        for k, v in d.items():
            a = _to_array(v)
            if a.ndim != 1 or (n >= 0 and a.size != n):
                raise SweepFormatError(path, f"topic {topic}, message {i + 1}: field {k!r} has "
                                       "another length or shape than the others")
            n = a.size
            parts[k].append(a)
        lengths[i] = n
    cols: dict[str, np.ndarray] = {}
    for k in list(parts):
        chunks = parts.pop(k)
        if block:
            cols[k] = np.concatenate(chunks) if chunks else np.empty(0)
        else:
            cols[k] = _to_array(chunks)
            if cols[k].ndim != 1:
                raise SweepFormatError(path, f"topic {topic}: field {k!r} mixes arrays and numbers")
        del chunks
    return _with_time(path, topic, cols, block, lengths, log_times)


def _with_time(path: str, topic: str, cols: dict[str, np.ndarray], block: bool, lengths: np.ndarray,
               log_times: np.ndarray) -> dict[str, np.ndarray]:
    """Add ``t [ns]`` from the log times when the messages carry no ``t`` field."""
    has_t = any(split_unit(k)[0] == "t" for k in cols)
    if not has_t:
        t_ns = log_times - log_times[0]
        if block:
            if len(lengths) < 2:
                raise SweepFormatError(path, f"topic {topic}: one block without a t field; cannot tell the sample times",
                                       "add a t field to the messages")
            dt = float(np.median(np.diff(t_ns) / lengths[:-1]))
            t = np.repeat(t_ns.astype(np.float64), lengths) + dt * (
                np.arange(int(lengths.sum())) - np.repeat(np.cumsum(lengths) - lengths, lengths))
            cols = {"t [ns]": t, **cols}
        else:
            cols = {"t [ns]": t_ns.astype(np.float64), **cols}
    return cols


class _Stream:
    """Decodes one topic's messages as they are read (no list of payloads): block fields go
    straight into preallocated float64 arrays (sized from the file's message count), per-sample
    fields into lists of numbers.  Anything out of the plain layouts (a message that is not a
    JSON object, other fields, unequal lengths, text or nested values, messages out of log-time
    order) marks the stream ``ok = False``; the caller then decodes the topic the exact old way,
    which raises the documented errors.
    """

    __slots__ = ("ok", "keys", "block", "cols", "lists", "n", "cap", "lengths", "log_times", "expect")

    def __init__(self, expect: int) -> None:
        self.ok = True
        self.keys: KeysView[str] | None = None
        self.block = False
        self.cols: dict[str, np.ndarray] = {}
        self.lists: dict[str, list] = {}
        self.n = 0
        self.cap = 0
        self.lengths: list[int] = []
        self.log_times: list[int] = []
        self.expect = max(int(expect), 1)

    def _grow(self, need: int) -> None:
        cap = max(need, 2 * self.cap)
        for k, a in self.cols.items():
            b = np.empty(cap)
            b[: self.n] = a[: self.n]
            self.cols[k] = b
        self.cap = cap

    def add(self, data: bytes, log_time: int) -> None:
        if not self.ok:
            return
        if self.log_times and log_time < self.log_times[-1]:
            self.ok = False
            return
        try:
            d = _loads(data)
        except Exception:  # noqa: BLE001 - the exact decoder reports it
            self.ok = False
            return
        if self.keys is None:
            if not isinstance(d, dict) or not d:
                self.ok = False
                return
            self.keys = d.keys()
            self.block = any(isinstance(v, list) for v in d.values())
            if not self.block:
                self.lists = {k: [] for k in d}
        elif not isinstance(d, dict) or d.keys() != self.keys:
            self.ok = False
            return
        self.log_times.append(log_time)
        if not self.block:
            for k, v in d.items():
                self.lists[k].append(v)
            self.lengths.append(1)
            return
        m = -1
        arrays = []
        for k, v in d.items():
            if not isinstance(v, list):
                self.ok = False
                return
            try:
                a = np.asarray(v, dtype=np.float64)
            except Exception:  # noqa: BLE001 - text, nested or huge values: the exact decoder
                self.ok = False
                return
            if a.ndim != 1 or (m >= 0 and a.size != m):
                self.ok = False
                return
            m = a.size
            arrays.append((k, a))
        if not self.cols:
            self.cap = m * self.expect
            self.cols = {k: np.empty(self.cap) for k in self.keys}
        if self.n + m > self.cap:
            self._grow(self.n + m)
        for k, a in arrays:
            self.cols[k][self.n : self.n + m] = a
        self.n += m
        self.lengths.append(m)

    def finish(self, path: str, topic: str) -> dict[str, np.ndarray] | None:
        lengths = np.asarray(self.lengths, dtype=np.int64)
        log_times = np.asarray(self.log_times, dtype=np.int64)
        cols: dict[str, np.ndarray] = {}
        if self.block:
            for k in list(self.cols):
                a = self.cols.pop(k)
                if a.size != self.n:
                    a.resize(self.n, refcheck=False)  # in place: no second copy
                cols[k] = a
        else:
            for k in list(self.lists):
                a = _to_array(self.lists.pop(k))
                if a.ndim != 1 or a.dtype != np.float64:
                    return None
                cols[k] = a
        return _with_time(path, topic, cols, self.block, lengths, log_times)


def binary_fields(path: str, topic: str, metadata: dict[str, str]) -> list[str]:
    """The field names of a ``rigid-f64le`` channel (its ``fields`` metadata entry)."""
    text = metadata.get("fields")
    try:
        fields = json.loads(text) if text is not None else None
    except ValueError:
        fields = None
    if (not isinstance(fields, list) or not fields or not all(isinstance(f, str) and f for f in fields)
            or len(set(fields)) != len(fields)):
        raise SweepFormatError(path, f"topic {topic}: a {BINARY_ENCODING} channel needs the metadata entry 'fields' "
                               "(JSON text: a list of distinct field names)", "re-export the log")
    return fields


class _Binary:
    """Decodes one ``rigid-f64le`` topic as it is read: each message's values are copied straight
    into preallocated float64 columns (sized from the file's message count, grown when short).
    Messages out of log-time order are put in order (stable) at the end."""

    __slots__ = ("path", "topic", "fields", "cols", "n", "cap", "lengths", "log_times", "expect")

    def __init__(self, path: str, topic: str, fields: list[str], expect: int) -> None:
        self.path, self.topic, self.fields = path, topic, fields
        self.cols: dict[str, np.ndarray] = {}
        self.n = 0
        self.cap = 0
        self.lengths: list[int] = []
        self.log_times: list[int] = []
        self.expect = max(int(expect), 1)

    def add(self, data: bytes, log_time: int) -> None:
        k = len(self.fields)
        if len(data) % (8 * k):
            raise SweepFormatError(self.path, f"topic {self.topic}, message {len(self.lengths) + 1}: {len(data)} bytes are "
                                   f"not a whole number of samples of {k} float64 fields ({8 * k} bytes each)",
                                   "re-export the log")
        m = len(data) // (8 * k)
        block = np.frombuffer(data, dtype=_F64).reshape(k, m)
        if not self.cols:
            self.cap = max(m, 1) * self.expect
            self.cols = {f: np.empty(self.cap) for f in self.fields}
        if self.n + m > self.cap:
            cap = max(self.n + m, 2 * self.cap)
            for f, a in self.cols.items():
                b = np.empty(cap)
                b[: self.n] = a[: self.n]
                self.cols[f] = b
            self.cap = cap
        for j, f in enumerate(self.fields):
            self.cols[f][self.n : self.n + m] = block[j]
        self.n += m
        self.lengths.append(m)
        self.log_times.append(log_time)

    def finish(self) -> dict[str, np.ndarray]:
        lengths = np.asarray(self.lengths, dtype=np.int64)
        log_times = np.asarray(self.log_times, dtype=np.int64)
        order = None
        if log_times.size > 1 and np.any(np.diff(log_times) < 0):
            order = np.argsort(log_times, kind="stable")
            starts = np.cumsum(lengths) - lengths
            new_len = lengths[order]
            # sample index of each output sample: its block's old start + its place in the block
            idx = np.repeat(starts[order] - (np.cumsum(new_len) - new_len), new_len) + np.arange(int(new_len.sum()))
            lengths, log_times = new_len, log_times[order]
        cols: dict[str, np.ndarray] = {}
        for f in self.fields:
            a = self.cols.pop(f, None)
            if a is None:
                a = np.empty(0)
            elif order is not None:
                a = a[idx]
            elif a.size != self.n:
                a.resize(self.n, refcheck=False)  # in place: no second copy
            cols[f] = a
        if log_times.size == 0:
            raise SweepFormatError(self.path, f"topic {self.topic} has no messages")
        return _with_time(self.path, self.topic, cols, True, lengths, log_times)


def _scan(path: str, sink: Callable[[str, Any, int, int], None], errors: tuple[type[Exception], ...],
          binary: Callable[[str, dict[str, str], Any, int, int], None] | None = None
          ) -> tuple[list[str], dict[str, str], str | None]:
    """Read every JSON message in file order into ``sink(topic, data, log_time, expected count)``
    (and, when ``binary`` is given, every ``rigid-f64le`` message into ``binary(topic, channel
    metadata, data, log_time, expected count)``); returns the topics (first-seen order), the
    units and the embedded rig text."""
    from mcap.reader import make_reader

    seen: list[str] = []
    units: dict[str, str] = {}
    rig_text = None
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            counts: dict[str, int] = {}
            try:  # message counts from the summary, to preallocate (optional in MCAP)
                summary = reader.get_summary()
                if summary is not None and summary.statistics is not None:
                    for cid, c in summary.statistics.channel_message_counts.items():
                        ch = summary.channels.get(cid)
                        if ch is not None:
                            counts[ch.topic] = counts.get(ch.topic, 0) + c
            except errors:
                counts = {}
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                encoding = channel.message_encoding.lower()
                is_binary = encoding == BINARY_ENCODING and binary is not None
                if encoding != "json" and not is_binary:
                    continue
                topic = channel.topic
                if topic not in seen:
                    seen.append(topic)
                    if "units" in channel.metadata:
                        try:
                            units.update(json.loads(channel.metadata["units"]))
                        except ValueError:
                            raise SweepFormatError(path, f"topic {channel.topic}: the 'units' channel metadata is not JSON") from None
                if is_binary and binary is not None:
                    binary(topic, channel.metadata, message.data, message.log_time, counts.get(topic, 1))
                else:
                    sink(topic, message.data, message.log_time, counts.get(topic, 1))
            for md in reader.iter_metadata():
                if md.name == "rig":
                    rig_text = md.metadata.get("toml", next(iter(md.metadata.values()), None))
    except SweepFormatError:
        raise
    except errors as e:
        raise SweepFormatError(path, f"corrupt or truncated MCAP file ({type(e).__name__}: {e})",
                               "re-export the log") from None
    return seen, units, rig_text


def _decoded_topics(path: str, errors: tuple[type[Exception], ...]
                    ) -> tuple[list[str], dict[str, str], str | None, Iterator[tuple[str, dict]]]:
    """Yield ``(topic, columns)``; columns decoded while reading, or by the exact decoder."""
    streams: dict[str, _Stream] = {}

    def stream_sink(topic: str, data: bytes, log_time: int, expect: int) -> None:
        st = streams.get(topic)
        if st is None:
            st = streams[topic] = _Stream(expect)
        st.add(data, log_time)

    binaries: dict[str, _Binary] = {}

    def binary_sink(topic: str, metadata: dict[str, str], data: bytes, log_time: int, expect: int) -> None:
        b = binaries.get(topic)
        if b is None:
            b = binaries[topic] = _Binary(path, topic, binary_fields(path, topic, metadata), expect)
        b.add(data, log_time)

    seen, units, rig_text = _scan(path, stream_sink, errors, binary_sink)
    binary_cols = {topic: b.finish() for topic, b in binaries.items()}
    binaries.clear()
    done: dict[str, dict[str, np.ndarray]] = {}
    if all(st.ok for st in streams.values()):
        for topic in seen:
            if topic in binary_cols:
                done[topic] = binary_cols[topic]
                continue
            cols = streams.pop(topic).finish(path, topic)
            if cols is None:
                break
            done[topic] = cols
    streams.clear()
    if len(done) != len(seen):  # the exact (slow) way: all payloads, sorted, then decoded
        done.clear()
        collected: dict[str, tuple[list[bytes], list[int]]] = {}

        def list_sink(topic: str, data: bytes, log_time: int, expect: int) -> None:
            pl, lt = collected.setdefault(topic, ([], []))
            pl.append(data)
            lt.append(log_time)

        _scan(path, list_sink, errors)  # the JSON topics again (the binary ones are decoded)

        def slow() -> Iterator[tuple[str, dict]]:
            for topic in seen:
                if topic in binary_cols:
                    yield topic, binary_cols.pop(topic)
                    continue
                pl, lt = collected.pop(topic)
                lt_arr = np.asarray(lt, dtype=np.int64)
                if lt_arr.size > 1 and np.any(np.diff(lt_arr) < 0):
                    order = np.argsort(lt_arr, kind="stable")
                    pl = [pl[i] for i in order]
                    lt_arr = lt_arr[order]
                yield topic, _decode_topic(path, topic, pl, lt_arr)

        return seen, units, rig_text, slow()
    return seen, units, rig_text, ((topic, done.pop(topic)) for topic in seen)


def read_mcap(path: str, select: Selector | None = None) -> RawTable:
    """Read an MCAP log (see the module docstring for the layout)."""
    if os.path.getsize(path) == 0:
        raise SweepFormatError(path, "file is empty")
    errors = _mcap_errors()
    seen, units, rig_text, decoded = _decoded_topics(path, errors)
    if not seen:
        raise SweepFormatError(path, "no JSON messages found",
                               f"rigid reads MCAP channels with JSON or {BINARY_ENCODING} encoding")
    merged: dict[str, np.ndarray] = {}
    t_ref = None
    for topic, cols in decoded:
        tkey = next(k for k in cols if split_unit(k)[0] == "t")
        if t_ref is not None:
            if cols[tkey].shape != t_ref.shape or not np.array_equal(cols[tkey], t_ref):
                raise SweepFormatError(path, f"topic {topic} has other time stamps than the first topic",
                                       "write all channels of a sweep on one topic")
            cols.pop(tkey)
        else:
            t_ref = cols[tkey]
        for k, v in cols.items():
            if k in merged:
                raise SweepFormatError(path, f"field {k!r} appears on several topics")
            merged[k] = v
    out = RawTable(rig_text=rig_text)
    for header, arr in merged.items():
        name, unit = split_unit(header)
        if select is not None and not select(name):
            continue
        if name in out.columns:
            raise SweepFormatError(path, f"field {name!r} appears twice")
        out.columns[name] = arr
        out.units[name] = unit or units.get(name) or units.get(header)
        out.headers[name] = header
    return out


def _jsonable(a: np.ndarray) -> list:
    lst = a.tolist()
    if np.isnan(a).any():
        lst = [None if v != v else v for v in lst]
    return lst


def write_mcap(path: str, columns: dict[str, np.ndarray], units: dict[str, str | None],
               rig_text: str | None, *, block_size: int = 1000, encoding: str = "json") -> None:
    """Write columns (file units) as JSON or ``rigid-f64le`` messages (``encoding``: ``"json"`` or
    ``"binary"``); ``columns`` must contain ``t``."""
    from mcap.writer import CompressionType, Writer

    if encoding not in ENCODINGS:
        raise ValueError(f"`encoding` must be one of {', '.join(map(repr, ENCODINGS))}, not {encoding!r}")
    t_si = columns["t"] * _time_factor(units.get("t"))
    t0 = min(float(t_si[0]), 0.0) if t_si.size else 0.0
    log_ns = np.round((t_si - t0) * 1e9).astype(np.int64)
    n = t_si.size
    names = list(columns)
    step = max(block_size, 1)
    with open(path, "wb") as f:
        # binary: LZ4 chunks (float64 samples barely shrink under zstd, which decodes ~2x slower)
        w = Writer(f, compression=CompressionType.LZ4) if encoding == "binary" else Writer(f)
        w.start(profile="", library="rigid")
        meta = {"units": json.dumps({k: u for k, u in units.items() if u})}
        if encoding == "binary":
            meta["fields"] = json.dumps(names)
        ch = w.register_channel(topic=TOPIC, message_encoding=ENCODINGS[encoding], schema_id=0, metadata=meta)
        if encoding == "binary":
            block = np.empty((len(names), step), dtype=_F64)
            for seq, i0 in enumerate(range(0, n, step)):
                i1 = min(i0 + step, n)
                for j, k in enumerate(names):
                    block[j, : i1 - i0] = columns[k][i0:i1]
                w.add_message(ch, log_time=int(log_ns[i0]), publish_time=int(log_ns[i0]),
                              data=block[:, : i1 - i0].tobytes(), sequence=seq)
        elif block_size <= 1:
            lists = {k: _jsonable(columns[k]) for k in names}
            for i in range(n):
                msg = {k: lists[k][i] for k in names}
                w.add_message(ch, log_time=int(log_ns[i]), publish_time=int(log_ns[i]),
                              data=json.dumps(msg, separators=(",", ":")).encode(), sequence=i)
        else:
            for seq, i0 in enumerate(range(0, n, block_size)):
                i1 = min(i0 + block_size, n)
                msg = {k: _jsonable(columns[k][i0:i1]) for k in names}
                w.add_message(ch, log_time=int(log_ns[i0]), publish_time=int(log_ns[i0]),
                              data=json.dumps(msg, separators=(",", ":")).encode(), sequence=seq)
        if rig_text is not None:
            w.add_metadata("rig", {"toml": rig_text})
        w.finish()


def _time_factor(unit: str | None) -> float:
    from rigid.units import unit_factor

    return unit_factor(unit, quantity="time")
