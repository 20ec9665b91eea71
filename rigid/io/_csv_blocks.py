"""Block-wise parse of a CSV log's data lines into float64 columns, in bounded memory.

The text is read in blocks of about :data:`_BLOCK_BYTES` by a worker thread that stays one
block ahead of the parser; each block is hashed as it is read, or, for the compiled kernel,
by one of the kernel's threads beside the block's parse (the file is read once; the digest is
of exactly its bytes, in order).  A block ends after its last whole line that is not inside a
quoted field; the rest is carried over to the next block.  Each block is parsed by the
compiled kernel of :mod:`rigid.io._csv_kernel` (plain decimal numbers, correctly rounded, straight
into float64; parts of the block at once, one thread per core), or, when the kernel gives a block up (a quote, a space, a text cell...) or the
text is small, by pyarrow's multithreaded CSV reader with the column names and float64 types
fixed (the same values: the kernel's grammar is a subset of pyarrow's).  Its values are
copied (by the worker, while the next block is parsed) into float64 columns allocated once for
the estimated row count (grown if the estimate was short, trimmed at the end).  At most two
blocks of text and two blocks' parsed values exist beside the columns, and no page of the file
stays in the process: the peak is about the columns plus a few blocks, whatever the file's size.
"""

from __future__ import annotations

import os
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from typing import Any, Generator, Protocol

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from rigid.io._pages import small_pages

__all__ = ["parse_blocks", "drain", "BlockFormat"]

#: bytes of text per block (16 MiB: 10 % of a 30-min 1 kHz log's columns; tests set it smaller)
_BLOCK_BYTES = 16 << 20
#: a text of at least this many bytes (or of unknown size) is parsed by the compiled kernel
#: (below it pyarrow's parse takes a few ms, less than loading the kernel; tests set it to 0)
_KERNEL_MIN_BYTES = 8 << 20
#: blocks the kernel may give up before the rest of the text goes straight to pyarrow
_KERNEL_GIVE_UPS = 2


class _Hash(Protocol):
    def update(self, data: Any, /) -> None: ...  # noqa: D102 - hashlib's interface


class _Stream(Protocol):
    def readinto(self, b: Any, /) -> int | None: ...  # noqa: D102 - io's interface


_POOL: tuple[int, ThreadPoolExecutor] | None = None


def _worker() -> ThreadPoolExecutor:
    """The thread that reads (and hashes) the next block and copies the last parsed one while a
    block is parsed: one per process, started on first use; a forked worker starts its own.
    Each read is asked for once the one before has ended: the text is hashed in order."""
    global _POOL
    if _POOL is None or _POOL[0] != os.getpid():
        _POOL = (os.getpid(), ThreadPoolExecutor(max_workers=1, thread_name_prefix="rigid-csv-read"))
    return _POOL[1]


_PARSER: tuple[int, ThreadPoolExecutor] | None = None


def _parser() -> ThreadPoolExecutor:
    """The threads that parse the parts of a block (and hash it) for the compiled kernel while
    the caller waits: as many as pyarrow counts cores (or ``OMP_NUM_THREADS``), at most 4; one
    pool per process, started on first use."""
    global _PARSER
    if _PARSER is None or _PARSER[0] != os.getpid():
        n = min(pa.cpu_count(), 4)  # pyarrow's count, as the Parquet loader's threads
        _PARSER = (os.getpid(), ThreadPoolExecutor(max_workers=n, thread_name_prefix="rigid-csv-parse"))
    return _PARSER[1]


def _fill(stream: _Stream, buf: bytearray | None, carry: bytes, block: int,
          sha256: _Hash | None) -> tuple[bytearray, int, bool]:
    """``carry`` and then up to ``block`` bytes of ``stream`` into ``buf`` (a new buffer when
    there is none or the carry is long); the new bytes are hashed.  Returns (buffer, bytes, at
    end)."""
    c = len(carry)
    if buf is None or c + block > len(buf):
        buf = bytearray(c + block)
    mv = memoryview(buf)
    mv[:c] = carry
    n, end = c, c + block
    while n < end:
        got = stream.readinto(mv[n:end])
        if not got:
            break
        n += got
    if sha256 is not None and n > c:
        sha256.update(mv[c:n])
    return buf, n, n < end


def _line_end(buf: bytearray, n: int, lo: int) -> int:
    """The end of the last whole line of ``buf[:n]`` that is not inside a quoted field (the
    quotes counted from ``lo``, a line start outside quotes; ``""`` inside a field counts two);
    0 when there is none."""
    quoted = buf.find(b'"', lo, n) >= 0
    end = n
    while True:
        k = buf.rfind(b"\n", lo, end)
        if k < 0:
            return 0
        if not quoted or buf.count(b'"', lo, k) % 2 == 0:
            return k + 1
        end = k


def _line_blocks(stream: _Stream, sha256: _Hash | None, skip: int, block: int,
                 hasher: Executor | None = None) -> Generator[memoryview, None, None]:
    """The stream's text after its first ``skip`` bytes, as blocks of whole lines of about
    ``block`` bytes (views of two reused buffers: a block is valid until the next one is asked
    for).  Every block ends in a line feed: one is added after a last line without one (in the
    buffer, after the bytes hashed; a read that ends early leaves room for it).

    The worker reads the next block while a block is parsed.  It hashes what it reads too,
    unless ``hasher`` is given: then each block's bytes are hashed by a task of ``hasher``
    (submitted before the block is handed over, so that it runs beside the parse), in order:
    a block's hash ends before the next one starts and before its buffer is read into again.
    When the parse stops early, every byte read is hashed before this returns."""
    bufs: list[bytearray | None] = [None, None]  # the second one only for a text of more than a block
    read_sha = None if hasher is not None else sha256
    pending: Future | None = _worker().submit(_fill, stream, None, b"", block, read_sha)
    fresh = 0  # bytes at the start of the buffer read that are the last block's (hashed with it)
    hashing: Future | None = None  # the last block's hash (with a hasher)
    i = 0
    try:
        while pending is not None:
            buf, n, eof = pending.result()
            pending = None
            bufs[i % 2] = buf
            if hasher is not None and sha256 is not None:
                if hashing is not None:
                    hashing.result()  # in order; and the other buffer is free to be read into
                hashing = hasher.submit(sha256.update, memoryview(buf)[fresh:n])
            lo = min(skip, n)  # preamble bytes in this buffer: dropped, not parsed
            cut = n if eof else max(_line_end(buf, n, lo), lo)
            if eof and cut > lo and buf[cut - 1] != 10:  # n < len(buf) at the end of the text
                buf[cut] = 10
                cut += 1
            if not eof:  # the next block is read while this one is parsed
                carry = bytes(memoryview(buf)[cut:n])
                fresh = len(carry)
                pending = _worker().submit(_fill, stream, bufs[(i + 1) % 2], carry, block, read_sha)
            if cut > lo:
                yield memoryview(buf)[lo:cut]
            skip -= lo
            i += 1
    finally:
        if hashing is not None:
            hashing.result()
        if pending is not None:  # stopped early (an error): let the read in flight finish
            if pending.exception() is None and hasher is not None and sha256 is not None:
                buf, n, _ = pending.result()
                sha256.update(memoryview(buf)[fresh:n])


def drain(stream: _Stream, sha256: _Hash | None) -> None:
    """Hash what is left of ``stream`` (after a parse that stopped early)."""
    if sha256 is None:
        return
    buf = bytearray(1 << 22)
    mv = memoryview(buf)
    while got := stream.readinto(mv):
        sha256.update(mv[:got])


class _Columns:
    """Float64 columns allocated once for the estimated rows, filled block by block."""

    def __init__(self, names: list[str], capacity: int) -> None:
        self.rows, self.capacity = 0, max(capacity, 1024)
        # np.empty: pages of an over-estimate that are never written cost no memory; small pages
        # (written once, front to back: huge ones save nothing, and their zeroing is erratic in VMs)
        self.arrays = {h: small_pages(np.empty(self.capacity)) for h in names}

    def reserve(self, rows: int) -> None:
        """Room for ``rows`` rows in all (resize: realloc, which moves large blocks without copying)."""
        if rows > self.capacity:
            self.capacity = rows
            for a in self.arrays.values():
                a.resize(rows, refcheck=False)  # no view of the arrays exists while they are filled

    def put(self, table: pa.Table, at: int) -> None:
        """Copy a parsed block's float64 columns (chunk by chunk) to rows ``at`` onwards."""
        for h, a in self.arrays.items():
            r = at
            for chunk in table.column(h).chunks:
                k = len(chunk)
                a[r : r + k] = chunk.to_numpy(zero_copy_only=False)  # nulls (empty cells) -> NaN
                r += k

    def finish(self) -> dict[str, np.ndarray]:
        """The columns, trimmed to the rows read."""
        for a in self.arrays.values():
            a.resize(self.rows, refcheck=False)
        return self.arrays


def _copy(column: np.ndarray, at: int, values: np.ndarray) -> None:
    """``values`` into ``column`` from row ``at`` on (numpy releases the GIL for the copy)."""
    column[at : at + values.size] = values


def _wait(*futures: list[Future]) -> None:
    """Wait for (and empty) lists of futures; the first error is raised once all have ended."""
    error: BaseException | None = None
    for batch in futures:
        for f in batch:
            if f.exception() is not None and error is None:
                error = f.exception()
        batch.clear()
    if error is not None:
        raise error


_POOLS: list[pa.MemoryPool] = []


def _memory_pool() -> pa.MemoryPool:
    """Where the blocks are parsed: jemalloc where pyarrow has it, which keeps a block's freed
    memory for the next block (the system allocator hands it back to the kernel, which must then
    zero it again for the next block: about 0.3 s of CPU on a 250 MiB file); what it keeps is
    released at the end of the parse (:func:`parse_blocks`).  Else the system allocator."""
    if not _POOLS:
        try:
            _POOLS.append(pa.jemalloc_memory_pool())
        except NotImplementedError:  # a pyarrow built without jemalloc
            _POOLS.append(pa.system_memory_pool())
    return _POOLS[0]


class BlockFormat:
    """How the data lines are parsed: every column's name, the ones read, delimiter, decimal."""

    def __init__(self, headers: list[str], include: list[str], delim: str, decimal: str, pa_block: int) -> None:
        self.include = include
        self.delim, self.decimal = delim, decimal
        where = {h: k for k, h in enumerate(include)}
        #: each field's row in the kernel's values (-1: not kept); None: the kernel cannot say
        #: which field a name is (a header twice) or read the delimiter (not one ASCII byte)
        self.slot: np.ndarray | None = np.array([where.get(h, -1) for h in headers], np.int64)
        if len(set(headers)) != len(headers) or not all(len(c.encode()) == 1 for c in (delim, decimal)):
            self.slot = None
        self.read = pacsv.ReadOptions(column_names=headers, block_size=pa_block, use_threads=True)
        self.parse = pacsv.ParseOptions(delimiter=delim)
        self.convert = pacsv.ConvertOptions(include_columns=include, decimal_point=decimal,
                                            column_types={h: pa.float64() for h in include})

    def table(self, block: memoryview) -> pa.Table:
        """One block of whole data lines parsed (ArrowInvalid when a cell is not a number or a
        row is ragged)."""
        return pacsv.read_csv(pa.py_buffer(block), read_options=self.read, parse_options=self.parse,
                              convert_options=self.convert, memory_pool=_memory_pool())

    def values(self, block: memoryview, scratch: np.ndarray | None) -> np.ndarray | None:
        """One block of whole data lines (the last one ending in a line feed) parsed by the
        compiled kernel into ``(columns, lines)`` float64 (its parts at once, in ``scratch``
        when it has room), or None when the kernel gives it up."""
        from rigid.io._csv_kernel import parse_block

        assert self.slot is not None
        return parse_block(block, self.slot, self.delim, self.decimal, len(self.include), scratch, _parser())


def parse_blocks(stream: _Stream, fmt: BlockFormat, *, skip: int, rows_hint: float, size: int | None,
                 exact: bool, sha256: _Hash | None) -> dict[str, np.ndarray] | None:
    """Parse the data lines of ``stream`` (after ``skip`` bytes of preamble, header and units
    row) into float64 columns named as ``fmt.include``.

    Parameters
    ----------
    stream : binary stream with ``readinto``
        The whole text (a file, a decompressing stream, a buffer reader), read once.
    fmt : BlockFormat
        Column names and options.
    skip : int
        Bytes before the first data line.
    rows_hint : float
        Estimated data rows (0: unknown).
    size : int or None
        Bytes of text in all, if known (a text of less than 4 blocks is read in 4 smaller ones).
    exact : bool
        Whether ``size`` is exact (then the rows are projected from it when the hint was short).
    sha256 : hashlib object, optional
        Updated with every byte of the stream, in order (also when None is returned).

    Returns
    -------
    dict of str to ndarray, or None
        None when a block does not parse as numbers (a text cell, a ragged row): the caller
        then reads the file with its tolerant reader, which names the row.
    """
    # a text of less than 4 blocks in 4 blocks of at least 1 MiB (its peak: a quarter of it per block)
    block = min(_BLOCK_BYTES, max(size // 4 + 1, 1 << 20)) if size else _BLOCK_BYTES
    cols = _Columns(fmt.include, int(rows_hint * 1.1) + 1024)
    done = skip
    give_ups = 0 if fmt.slot is not None and (size is None or size >= _KERNEL_MIN_BYTES) else _KERNEL_GIVE_UPS
    # with the kernel, its threads hash the blocks too (pyarrow's parse has threads of its own)
    blocks = _line_blocks(stream, sha256, skip, block, _parser() if give_ups < _KERNEL_GIVE_UPS else None)
    # the copies into the columns of the last two blocks: the worker's (after it has read the
    # next block), or with the kernel one task per column on its threads (where the columns'
    # fresh pages are zeroed too, in parallel); a block's copy ends before its scratch is reused
    copies: list[list[Future]] = [[], []]
    scratch: list[np.ndarray | None] = [None, None]  # the kernel's values of the last two blocks
    try:
        for i, text in enumerate(blocks):
            _wait(copies[i % 2])  # block i - 2's: its scratch is this block's
            values = fmt.values(text, scratch[i % 2]) if give_ups < _KERNEL_GIVE_UPS else None
            if values is None:
                give_ups += 1
                table = fmt.table(text)
                lines = table.num_rows
            else:
                scratch[i % 2] = values.base
                lines = values.shape[1]
            done += len(text)
            need = cols.rows + lines
            if need > cols.capacity:  # the hint was short: project from the bytes parsed so far
                _wait(copies[0], copies[1])  # no copy runs while the columns move
                more = need * (size / done * 1.05 if exact and size and done < size else 1.5)
                cols.reserve(max(int(more), need))
            if values is None:
                copies[i % 2].append(_worker().submit(cols.put, table, cols.rows))
                del table
            else:
                copies[i % 2].extend(_parser().submit(_copy, a, cols.rows, v) for a, v in zip(cols.arrays.values(), values))
            cols.rows = need
            del values
    except pa.ArrowInvalid:
        blocks.close()
        drain(stream, sha256)
        return None
    finally:
        _wait(copies[0], copies[1])
        _memory_pool().release_unused()  # the last block's memory, kept for a next block
    return cols.finish()
