"""Memory budget: a log's declared size is checked before it is read.

An analysis holds each channel as float64 several times over (raw, smoothed, states,
regressors, residuals): about :data:`ANALYSIS_FACTOR` times the log's float64 size at its peak.
Before a log is read, its size is taken from what the file declares, cheaply:

=============  ===================================================================
format         declared size
=============  ===================================================================
CSV            file size / length of the first rows x columns read
.csv.gz        at most 1032 x the file size (deflate's largest ratio); when that could
               exceed the budget (:func:`gzip_csv_source`): the size the gzip trailer
               declares (refused at once when beyond the budget), then the lines are
               counted *while the reader decompresses* (one decompression, not a counting
               pass and a reading pass) and reading stops as soon as the budget is
               exceeded; a file that decompresses more than 50:1 over its first 8 MB (a
               "gzip bomb") is counted first, in constant memory, and fails at once
Parquet        row count of the footer x columns read
MCAP           uncompressed bytes of every chunk: the larger of what the summary and the chunk
               records declare (and a compressed frame's own content size), the largest chunk
               held while its messages are decoded; without chunks the file size
TDMS           channel lengths of the segment index, summed over every group
MDF4           record counts of the channel groups x channels read, and the original (declared
               decompressed) size of every data block, a deflate block's included (block
               headers only: :func:`rigid.io._mdf.read_mdf` checks them before it reads a sample)
=============  ===================================================================

The budget is :envvar:`RIGID_MEMORY_LIMIT` when set (bytes, or with a unit: ``8G``, ``512MB``;
``0``, ``none`` or ``off`` turns the check off), else half of the memory available now: the
least of ``MemAvailable`` (``/proc/meminfo``), what the cgroup memory limit leaves
(``memory.max`` - ``memory.current`` less its page cache) and what the address-space limit
leaves (``ulimit -v``, RLIMIT_AS, less the process's virtual size now); without any of them: no
check.  A file within the budget so does not fail at such a cap as "damaged".
"""

from __future__ import annotations

import io
import os
import re
import zlib

from rigid.exceptions import DataQualityError

__all__ = ["memory_limit_bytes", "check_budget", "check_log_budget", "ANALYSIS_FACTOR", "ENV_VAR",
           "gzip_text_stats", "gzip_csv_source", "CappedGzip"]

ENV_VAR = "RIGID_MEMORY_LIMIT"
#: peak memory of an analysis / float64 size of the channels it reads, with a margin (measured
#: peak RSS of ``rigid analyze``: 2.84-2.87 on a 1-h, 2 kHz, 2-DoF log, 2.57 on 2 h, 2.44 on 4 h)
ANALYSIS_FACTOR = 4.0
#: fraction of the available memory an analysis may use when RIGID_MEMORY_LIMIT is not set
DEFAULT_FRACTION = 0.5

#: deflate expands at most ~1032:1, and a CSV value takes at least 2 characters ("0,")
_DEFLATE_MAX_RATIO = 1032.0

_UNITS = {"": 1, "b": 1, "k": 1 << 10, "kb": 1 << 10, "m": 1 << 20, "mb": 1 << 20, "g": 1 << 30, "gb": 1 << 30,
          "t": 1 << 40, "tb": 1 << 40, "kib": 1 << 10, "mib": 1 << 20, "gib": 1 << 30, "tib": 1 << 40}


def _parse_limit(text: str) -> float | None:
    t = text.strip().lower()
    if t in ("0", "none", "off", "no", "unlimited"):
        return None
    m = re.fullmatch(r"([0-9]*\.?[0-9]+(?:e[0-9]+)?)\s*([a-z]*)", t)
    if not m or m.group(2) not in _UNITS:
        raise DataQualityError(f"${ENV_VAR}", f"cannot read the memory limit {text!r}",
                               "write bytes or a size such as 8G or 512MB (0 turns the check off)")
    return float(m.group(1)) * _UNITS[m.group(2)]


def _meminfo_available() -> float | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def _read_number(path: str) -> float | None:
    """A number of bytes from a cgroup file; None when absent, unreadable or ``max``."""
    try:
        with open(path, encoding="ascii") as f:
            raw = f.read().strip()
    except OSError:
        return None
    return float(raw) if raw.isdigit() and int(raw) < (1 << 60) else None


#: (limit, usage, statistics, the page-cache entry of the statistics) of the cgroup memory
#: controller: v2, then v1
_CGROUP_FILES = (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current", "/sys/fs/cgroup/memory.stat", "file"),
                 ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes",
                  "/sys/fs/cgroup/memory/memory.stat", "total_cache"))


def _stat_entry(path: str, key: str) -> float:
    try:
        with open(path, encoding="ascii") as f:
            for line in f:
                name, _, value = line.partition(" ")
                if name == key and value.strip().isdigit():
                    return float(value)
    except OSError:
        pass
    return 0.0


def _cgroup_room() -> float | None:
    """What the cgroup memory limit leaves: the limit - the usage that is not page cache (the
    kernel reclaims that); None without a limit."""
    for limit_file, usage_file, stat_file, cache_key in _CGROUP_FILES:
        limit = _read_number(limit_file)
        if limit is not None:
            usage = max((_read_number(usage_file) or 0.0) - _stat_entry(stat_file, cache_key), 0.0)
            return max(limit - usage, 0.0)
    return None


def _address_space_room() -> float | None:
    """What the address-space limit (``ulimit -v``, RLIMIT_AS) leaves this process: the soft
    limit - the virtual size now (None without a limit)."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):  # not on this platform
        return None
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    size = 0.0
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    size = float(line.split()[1]) * 1024
                    break
    except OSError:
        pass
    return max(float(soft) - size, 0.0)


def _available_bytes() -> float | None:
    """The memory an analysis can get now: the smallest of MemAvailable, the room the cgroup
    memory limit leaves and the room the address-space limit (``ulimit -v``) leaves; None when
    none of them is known."""
    found = [x for x in (_meminfo_available(), _cgroup_room(), _address_space_room()) if x is not None]
    return min(found) if found else None


def memory_limit_bytes() -> float | None:
    """The memory an analysis may use [bytes], or None for no limit (see the module docstring)."""
    env = os.environ.get(ENV_VAR)
    if env is not None and env.strip():
        return _parse_limit(env)
    avail = _available_bytes()
    return None if avail is None else DEFAULT_FRACTION * avail


def _gb(x: float) -> str:
    """A size in GB (MB, kB below 1 GB, 1 MB)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6)):
        if x >= scale:
            return f"{x / scale:.3g} {unit}"
    return f"{x / 1e3:.3g} kB"


def check_budget(path: str, n_values: float, *, extra_bytes: float = 0.0, what: str = "",
                 limit: float | None = None) -> None:
    """DataQualityError when ``n_values`` float64 values (plus ``extra_bytes`` held while
    reading) would need more memory than the budget.

    Parameters
    ----------
    path : str
        The log, for the message.
    n_values : float
        Samples x channels to be read (declared by the file).
    extra_bytes : float
        Memory the reader needs besides the values (e.g. the decoded text of an MCAP file).
    what : str
        Where the size came from, for the message (e.g. ``"Parquet footer: 7.2e6 rows x 11"``).
    limit : float, optional
        The budget [bytes] the size was measured against (default: :func:`memory_limit_bytes`
        now; pass the one used for an early stop, as the available memory changes).
    """
    limit = memory_limit_bytes() if limit is None else limit
    if limit is None:
        return
    need = n_values * 8.0 * ANALYSIS_FACTOR + extra_bytes
    if need > limit:
        src = f" ({what})" if what else ""
        more = "more than " if "more than" in what else ""  # a count stopped at the budget
        raise DataQualityError(path, f"this log would need {more}{_gb(need)} to analyse{src} (limit {_gb(limit)})",
                               f"set {ENV_VAR} (e.g. {ENV_VAR}=32G) on a machine with more memory, "
                               "or split the log into shorter tests")


def gzip_text_stats(path: str, stop_at_lines: float | None, *, chunk: int = 1 << 20) -> tuple[int, int, bool]:
    """Stream-decompress a gzip file: (bytes, newlines, complete).

    Stops early (``complete`` False) once more than ``stop_at_lines`` lines are decompressed;
    handles multi-member files.  Memory stays at a few chunks whatever the file expands to.
    A damaged stream ends the count (the reader then reports the damage).
    """
    try:
        return _gzip_count(path, stop_at_lines, chunk)
    except (zlib.error, OSError, EOFError):
        return 0, 0, True


def _gzip_count(path: str, stop_at_lines: float | None, chunk: int) -> tuple[int, int, bool]:
    total = lines = 0
    with open(path, "rb") as f:
        d = zlib.decompressobj(wbits=47)  # gzip or zlib header, auto-detected
        while True:
            raw = f.read(chunk)
            if not raw:
                break
            while raw:
                out = d.decompress(raw, chunk)
                total += len(out)
                lines += out.count(b"\n")
                if stop_at_lines is not None and lines > stop_at_lines:
                    return total, lines, False
                if d.eof:  # next gzip member
                    raw = d.unused_data
                    d = zlib.decompressobj(wbits=47)
                else:
                    raw = d.unconsumed_tail
    return total, lines, True


class CappedGzip(io.RawIOBase):
    """A (multi-member) gzip file as a binary stream of its decompressed bytes that raises the
    budget's :class:`~rigid.exceptions.DataQualityError` once more than ``max_lines`` lines
    came out: the reader's own decompression counts the lines (constant extra memory).

    A damaged or truncated stream raises OSError (the reader reports it as such).
    """

    def __init__(self, path: str, max_lines: float, n_cols: int, limit: float, *, chunk: int = 1 << 20) -> None:
        super().__init__()
        self.path, self.max_lines, self.n_cols, self.limit, self.chunk = path, max_lines, n_cols, limit, chunk
        self._f = open(path, "rb")
        self._d = zlib.decompressobj(wbits=47)  # gzip or zlib header, auto-detected
        self._raw = b""          # compressed bytes the current member has not consumed yet
        self._fed = False        # the current member has had input
        self._out = b""          # decompressed bytes not yet handed out
        self.total = self.lines = 0
        self.used = 0            # compressed bytes consumed
        self._sampled = False    # the decompression ratio of the first bytes was looked at

    def readable(self) -> bool:
        return True

    def close(self) -> None:
        if not self.closed:
            self._f.close()
        super().close()

    def _fill(self) -> None:
        while not self._out:
            if not self._raw:
                self._raw = self._f.read(self.chunk)
                if not self._raw:
                    if self._fed:
                        raise OSError("truncated gzip stream (the file ends inside a member)")
                    return  # the end
            before = len(self._raw)
            try:
                out = self._d.decompress(self._raw, self.chunk)
            except zlib.error as e:
                raise OSError(f"damaged gzip stream ({e})") from None
            self._fed = True
            if self._d.eof:  # the next gzip member starts with what is left
                self._raw, self._d, self._fed = self._d.unused_data, zlib.decompressobj(wbits=47), False
            else:
                self._raw = self._d.unconsumed_tail
            self.used += before - len(self._raw)
            self.total += len(out)
            self.lines += out.count(b"\n")
            if not self._sampled and self.total >= _SAMPLE_OUT:
                self._sampled = True
                self._count_if_bomb()
            if self.lines > self.max_lines:
                check_budget(self.path, self.lines * self.n_cols, limit=self.limit,
                             what=f"decompressed: more than {_gb(self.total)}, more than {self.lines:.3g} rows x "
                                  f"{self.n_cols} columns")
            self._out = out

    def _count_if_bomb(self) -> None:
        """A stream whose first bytes decompress like a "gzip bomb" (more than 50:1) is counted
        to the budget in constant memory before the reader parses more of it."""
        if self.total / max(self.used, 1) <= _BOMB_RATIO:
            return
        total, lines, complete = gzip_text_stats(self.path, self.max_lines)
        if not complete:
            check_budget(self.path, lines * self.n_cols, limit=self.limit,
                         what=f"decompressed: more than {_gb(total)}, more than {lines:.3g} rows x "
                              f"{self.n_cols} columns")

    def readinto(self, b) -> int:  # noqa: ANN001 - a writable buffer
        self._fill()
        n = min(len(b), len(self._out))
        b[:n] = self._out[:n]
        self._out = self._out[n:]
        return n


#: a log whose first 8 MB decompress at more than this ratio is counted before it is parsed further (a
#: CSV of measured values compresses 2-10:1; a "gzip bomb" of repeated rows about 1000:1)
_BOMB_RATIO = 50.0
_SAMPLE_OUT = 8 << 20


def _gzip_trailer_size(path: str) -> int:
    """ISIZE of the gzip trailer: the last member's decompressed size mod 2^32 (a lower bound of
    the file's decompressed size); 0 when unreadable."""
    try:
        with open(path, "rb") as f:
            f.seek(-4, os.SEEK_END)
            return int.from_bytes(f.read(4), "little")
    except OSError:
        return 0


def gzip_csv_source(path: str, n_cols: int) -> str | CappedGzip:
    """What the CSV reader reads a ``.csv.gz`` log from, after the budget's cheap checks.

    The path when even deflate's largest ratio keeps ``n_cols`` columns within the memory
    budget (or there is no budget).  Else: refused at once when the gzip trailer already
    declares more than the budget; otherwise a :class:`CappedGzip` counts the lines while the
    reader decompresses (one decompression) and stops at the budget; a file whose first 8 MB
    decompress like a "gzip bomb" (more than 50:1) is counted to the budget in constant memory
    then, before the reader parses more of it.  The memory limit is read once, here.
    """
    limit = memory_limit_bytes()
    if limit is None:
        return path
    size = os.path.getsize(path)
    if size * _DEFLATE_MAX_RATIO / 2.0 * 8.0 * ANALYSIS_FACTOR <= limit:  # cannot exceed it
        return path
    n_cols = max(n_cols, 1)
    per_row = _gzip_row_length(path)
    declared = _gzip_trailer_size(path)
    check_budget(path, declared / per_row * n_cols, limit=limit,
                 what=f"the gzip trailer declares {_gb(declared)} decompressed, about {declared / per_row:.3g} rows "
                      f"x {n_cols} columns")
    max_lines = limit / (n_cols * 8.0 * ANALYSIS_FACTOR)
    return CappedGzip(path, max_lines, n_cols, limit)


def _gzip_row_length(path: str) -> float:
    """Bytes per row over the first 64 kB decompressed (at least 2: ``"0\\n"``)."""
    import gzip

    try:
        with gzip.open(path, "rb") as f:
            head = f.read(1 << 16)
    except (OSError, EOFError, zlib.error):
        return 2.0
    return max(len(head) / max(head.count(b"\n"), 1), 2.0)


def _csv_columns(path: str, select) -> int:  # noqa: ANN001 - ``select``: the channel selection as load_sweep takes it
    from rigid.io._csv import _layout
    from rigid.units import split_unit

    names = [split_unit(h)[0] for h in _layout(path).headers]  # the reader's own header rule
    return max(sum(1 for n in names if select is None or select(n)), 1)


def _csv_rows(path: str) -> tuple[float, str]:
    """Rows of a plain CSV file from its size and the length of its first rows."""
    with open(path, "rb") as f:
        head = f.read(1 << 16)
    size = os.path.getsize(path)
    per_row = max(len(head) / max(head.count(b"\n"), 1), 1.0)
    return size / per_row, f"{_gb(size)} of text"


def _declared(fmt: str, path: str, select, limit: float, opened=None) -> tuple[float, str] | tuple[float, str, float] | None:  # noqa: ANN001 - ``select`` as load_sweep takes it; ``opened``: a pyarrow ParquetFile (lazy import)
    """(values to read, where the count came from[, bytes held besides the values]), or None when
    the file declares nothing cheap;
    ``opened``: the Parquet file already opened (its footer is not read again)."""
    if fmt == "csv":
        n_cols = _csv_columns(path, select)
        rows, what = _csv_rows(path)
        return rows * n_cols, f"{what}, about {rows:.3g} rows x {n_cols} columns"
    if fmt == "parquet":
        import pyarrow.parquet as pq

        from rigid.units import split_unit

        meta = opened.metadata if opened is not None else pq.read_metadata(path)
        names = [split_unit(n)[0] for n in meta.schema.names]
        n_cols = max(sum(1 for n in names if select is None or select(n)), 1)
        return float(meta.num_rows) * n_cols, f"Parquet footer: {meta.num_rows} rows x {n_cols} columns"
    if fmt == "mcap":
        return _mcap_declared(path, limit)
    if fmt == "xlsx":
        from rigid.io._xlsx import declared_values

        return declared_values(path)
    if fmt == "tdms":
        import nptdms

        with nptdms.TdmsFile.open(path) as f:  # every group: a small first one hides no other
            chans = [c for g in f.groups() for c in g.channels()]
            n = float(sum(len(c) for c in chans))
        return n, f"TDMS index: {n:.3g} values in {len(chans)} channels"
    return None


def _mcap_declared(path: str, limit: float | None = None) -> tuple[float, str, float] | None:
    """(values, where the count came from, bytes held besides them) of an MCAP log: the larger
    of the chunk sizes the summary and the chunk records declare (a lying summary does not hide
    a chunk; an LZ4 frame without a content size counted in bounded pieces, up to ``limit``), the
    largest chunk held decompressed while its messages are decoded."""
    from mcap.reader import make_reader

    from rigid.io._mcap import BINARY_ENCODING, declared_chunks

    summary = None
    with open(path, "rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except Exception:  # noqa: BLE001 - a damaged summary: the chunk records still declare their sizes
            summary = None
    indexed = [float(c.uncompressed_size) for c in summary.chunk_indexes] if summary is not None else []
    walked = declared_chunks(path, stop_at=limit)
    total = max(sum(indexed), walked[0] if walked else 0.0)
    largest = max(max(indexed, default=0.0), walked[1] if walked else 0.0)
    if total <= 0:
        return None
    binary = summary is not None and any(c.message_encoding.lower() == BINARY_ENCODING
                                         for c in summary.channels.values())
    per_value = 8.0 if binary else 20.0  # binary float64 blocks; a JSON number: ~20 characters
    n = walked[2] if walked else len(indexed)
    return total / per_value, f"MCAP summary and chunk records: {_gb(total)} of messages in {n} chunk" + ("s" if n != 1 else ""), largest


def check_log_budget(fmt: str, path: str, select=None, *, opened=None) -> None:  # noqa: ANN001 - ``select`` as load_sweep takes it; ``opened``: a pyarrow ParquetFile (lazy import)
    """Check a log's declared size against the memory budget before reading it (``opened``: a
    Parquet file's :class:`pyarrow.parquet.ParquetFile`, already opened by the loader).

    Raises
    ------
    DataQualityError
        "<file>: this log would need N GB to analyse (...) (limit M GB); set RIGID_MEMORY_LIMIT ...".
    """
    if fmt in ("csv.gz", "mdf"):  # checked by the reader: while decompressing / on opening
        return
    limit = memory_limit_bytes()
    if limit is None:
        return
    try:
        found = _declared(fmt, path, select, limit, opened)
    except DataQualityError:
        raise
    except (ImportError, AttributeError, NameError):
        raise  # a programming error, not a damaged file: never skip the budget silently
    except Exception:  # noqa: BLE001 - a damaged header: the reader reports it in its own words
        return
    if found is not None:
        extra = found[2] if len(found) > 2 else 0.0  # type: ignore[misc]
        check_budget(path, found[0], what=found[1], limit=limit, extra_bytes=extra)  # the same limit as the early stop
