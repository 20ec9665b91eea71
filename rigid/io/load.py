"""One entry point for every log format: :func:`load_sweep` and :func:`save_sweep`."""

from __future__ import annotations

import hashlib
import os
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, TypeVar

import numpy as np

from rigid._atomic import write_atomic, write_text_atomic
from rigid.exceptions import DataQualityWarning, MissingChannelError, RigFileError, SweepFormatError
from rigid.io._start_time import start_time_of
from rigid.io._table import RawTable, Selector, datetimes_to_seconds
from rigid.io.check import Facts, _check, _numeric, inspect_column
from rigid.io.rig import RigDescription, read_rig, rig_from_toml, rig_to_toml
from rigid.io.sweeplog import CHANNEL_QUANTITY, Source, SweepLog
from rigid.units import UNITS, from_si, join_unit, unit_factor

__all__ = ["load_sweep", "save_sweep", "FORMATS", "format_of", "log_stem", "sidecar_rig_path", "file_sha256"]

#: format name -> file suffixes
FORMATS: dict[str, tuple[str, ...]] = {
    "csv.gz": (".csv.gz",),
    "csv": (".csv",),
    "parquet": (".parquet", ".pq"),
    "mcap": (".mcap",),
    "mdf": (".mf4", ".mdf"),
    "tdms": (".tdms",),
    "xlsx": (".xlsx",),
}


def format_of(path: str | os.PathLike[str]) -> str:
    """The format of ``path`` from its suffix; SweepFormatError for an unknown suffix."""
    low = os.fspath(path).lower()
    for fmt, suffixes in FORMATS.items():
        if low.endswith(suffixes):
            return fmt
    allowed = ", ".join(s for v in FORMATS.values() for s in v)
    raise SweepFormatError(os.fspath(path), "unknown log format", f"use one of the suffixes {allowed}")


def log_stem(path: str | os.PathLike[str]) -> str:
    """File name without the format suffix (``a.csv.gz`` -> ``a``)."""
    name = os.path.basename(os.fspath(path))
    low = name.lower()
    for suffixes in FORMATS.values():
        for s in suffixes:
            if low.endswith(s):
                return name[: -len(s)]
    return os.path.splitext(name)[0]


def sidecar_rig_path(path: str | os.PathLike[str]) -> str:
    """``<log stem>.rig.toml`` beside the log."""
    p = os.fspath(path)
    return os.path.join(os.path.dirname(p), log_stem(p) + ".rig.toml")


def _reader(fmt: str) -> Callable[[str, Selector | None], RawTable]:
    if fmt in ("csv", "csv.gz"):
        from rigid.io._csv import read_csv

        return read_csv
    if fmt == "parquet":
        from rigid.io._parquet import read_parquet

        return read_parquet
    if fmt == "mcap":
        from rigid.io._mcap import read_mcap

        return read_mcap
    if fmt == "mdf":
        from rigid.io._mdf import read_mdf

        return read_mdf
    if fmt == "xlsx":
        from rigid.io._xlsx import read_xlsx

        return read_xlsx
    from rigid.io._tdms import read_tdms

    return read_tdms


_NAMES = {"csv": "CSV", "csv.gz": "gzip-compressed CSV", "parquet": "Parquet", "mcap": "MCAP", "mdf": "MDF4",
          "tdms": "TDMS", "xlsx": "Excel .xlsx"}


_T = TypeVar("_T")


def _guard(fmt: str, path: str, fn: Callable[[], _T]) -> _T:
    """Run a decoder; anything it raises that is not already a RigidError means the file is
    damaged or not of its format (the decoders' own errors - pyarrow, csv, gzip, mcap, unicode,
    a damaged length field's MemoryError - differ by library and version)."""
    from rigid.exceptions import RigidError

    err: Exception
    try:
        return fn()
    except RigidError as e:
        err = e
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as e:  # noqa: BLE001 - the file-format boundary: every decoder error is "damaged file"
        detail = str(e).splitlines()[0][:120] if str(e) else ""
        err = SweepFormatError(path, f"damaged or not a {_NAMES.get(fmt, fmt)} file ({type(e).__name__}"
                               + (f": {detail}" if detail else "") + ")",
                               "re-export the log from the acquisition system")
    # raised without the decoder's frames (its traceback, its context): a half-built decoder object
    # is finalized here, inside the quiet block, not later on the terminal ("Exception ignored in ...")
    err.__context__ = err.__cause__ = None
    raise err.with_traceback(None)


#: formats whose decoders leave half-built objects with noisy finalizers (collected while quiet)
_FINALIZERS = ("mdf", "tdms")


def _read_guarded(fmt: str, path: str, select: Selector | None,
                  read: Callable[[], RawTable] | None = None, said: Iterable[str] = ()) -> RawTable:
    """Read under :func:`~rigid.io._quiet.quiet_decoders`; what the decoding library logged,
    warned or printed (and ``said`` before, e.g. while the budget was checked) becomes the
    table's notes, one line each, naming the file."""
    from rigid.io._quiet import quiet_decoders

    with quiet_decoders(collect=fmt in _FINALIZERS) as heard:  # the decoders' own lines stay off the terminal
        err = None
        try:
            raw = _guard(fmt, path, read or (lambda: _reader(fmt)(path, select)))
        except SweepFormatError as e:
            if not heard or type(e) is not SweepFormatError:
                raise
            # what the library said explains the refusal ("Cropping data ...": a file cut short)
            err = SweepFormatError(e.path, f"{e.problem} (the {_NAMES.get(fmt, fmt)} decoder said: {heard[0]})",
                                   e.fix, row=e.row, channel=e.channel)
        if err is not None:
            raise err
    for line in dict.fromkeys([*said, *heard]):
        raw.notes.append(f"{path}: the {_NAMES.get(fmt, fmt)} decoder said: {line}")
    return raw


def _embedded_rig_text(fmt: str, path: str, parquet: Any = None) -> str | None:
    """A rig description stored inside the file (cheap: metadata only); ``parquet``: the file
    already opened (:func:`rigid.io._parquet.open_parquet`)."""
    if fmt == "parquet":
        from rigid.io._parquet import RIG_KEY, open_parquet, schema_of

        meta = schema_of(path, parquet if parquet is not None else open_parquet(path)).metadata or {}
        return meta[RIG_KEY].decode("utf-8") if RIG_KEY in meta else None
    return None  # MCAP/MDF/TDMS: found while reading


def file_sha256(path: str) -> str:
    """SHA-256 of a file's bytes (a log's identity: ``Source.sha256``), read in 1 MiB steps."""
    h, buf = hashlib.sha256(), memoryview(bytearray(1 << 20))
    with open(path, "rb", buffering=0) as f:
        while n := f.readinto(buf):
            h.update(buf[:n])
    return h.hexdigest()


def _read_bytes(path: str) -> bytes:
    """A file's bytes, read once (a Parquet log is parsed from them and hashed from them)."""
    with open(path, "rb") as f:
        return f.read()


def load_sweep(path: str | os.PathLike[str], rig: str | os.PathLike[str] | RigDescription | None = None, *,
               channels: Iterable[str] | None = None) -> SweepLog:
    """Load a sweep log in any supported format, in SI, validated.

    Parameters
    ----------
    path : str or PathLike
        ``.csv``, ``.csv.gz``, ``.parquet``, ``.mcap``, ``.mf4``, ``.tdms`` or ``.xlsx`` (read only).
    rig : str, PathLike, RigDescription or None
        The rig description.  None: ``<log stem>.rig.toml`` beside the log if it exists, else
        a rig embedded in the file (Parquet metadata, MCAP metadata record ``rig``), else none.
    channels : iterable of str, optional
        Canonical names of the channels to read (``t`` is always read); only these columns are
        read from column formats, and only these are required.  Default: all columns, with the
        required set of the rig's degrees of freedom.

    Returns
    -------
    SweepLog
        Canonical names (after the rig's ``[channels]`` mapping), SI units, checked by
        :func:`~rigid.io.check_sweep`.

    Raises
    ------
    SweepFormatError, MissingChannelError, UnitError, DataQualityError, RigFileError
        See ``docs/formats.md``; every message names the file.

    Examples
    --------
    >>> log = load_sweep("sweep_heave.csv")  # doctest: +SKIP
    >>> log.channel("z_left")[:3]  # doctest: +SKIP
    """
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise SweepFormatError(p, "file not found")
    return _load(p, format_of(p), rig, channels)


def _given_rig(p: str, rig: str | os.PathLike[str] | RigDescription | None) -> RigDescription | None:
    """The rig passed to :func:`load_sweep`, else the sidecar ``<stem>.rig.toml``, else None."""
    if isinstance(rig, (str, os.PathLike)):
        return read_rig(rig)
    if rig is None:
        side = sidecar_rig_path(p)
        return read_rig(side) if os.path.isfile(side) else None
    if isinstance(rig, RigDescription):
        return rig
    raise TypeError(f"rig must be a path, a RigDescription or None, not {type(rig).__name__}")


def _load(p: str, fmt: str, rig: str | os.PathLike[str] | RigDescription | None,
          channels: Iterable[str] | None) -> SweepLog:
    """:func:`load_sweep` once the file is known."""
    rig_obj = _given_rig(p, rig)
    parquet = data = None
    if fmt == "parquet":  # read once: parsed from these bytes and hashed from them
        from rigid.io._parquet import open_parquet

        data = _guard(fmt, p, lambda: _read_bytes(p))
        if not data:
            raise SweepFormatError(p, "file is empty")
        parquet = _guard(fmt, p, lambda: open_parquet(p, data))  # the footer, parsed once
    embedded_used = False
    if rig_obj is None:
        text = _guard(fmt, p, lambda: _embedded_rig_text(fmt, p, parquet))
        if text is not None:
            rig_obj = rig_from_toml(text, f"{p} (embedded rig)")
            embedded_used = True
    mapping = dict(rig_obj.channels) if rig_obj is not None else {}
    wanted = None if channels is None else {"t", *channels}

    def canonical(name: str) -> str:
        return mapping.get(name, name)

    # a rig embedded in MCAP/MDF/TDMS is only known after reading: select afterwards then
    late = rig_obj is None and fmt in ("mcap", "mdf", "tdms")
    select = None if wanted is None or late else (lambda name: canonical(name) in wanted)
    from rigid.io._budget import check_log_budget
    from rigid.io._quiet import quiet_decoders

    with quiet_decoders(collect=fmt in _FINALIZERS) as said:
        check_log_budget(fmt, p, select, opened=parquet)  # declared size against the memory budget, before reading
    if data is not None:  # Parquet
        from rigid.io._parquet import read_parquet

        sha256 = hashlib.sha256(data).hexdigest()
        raw = _read_guarded(fmt, p, select, lambda: read_parquet(p, select, source=data, opened=parquet,
                                                                 inspect=_inspector(canonical)))
    elif fmt in ("csv", "csv.gz"):
        from rigid.io._csv import known_names, read_csv

        date_order, _ = log_options(p, rig_obj)
        known = known_names(mapping)
        if fmt == "csv":  # read once, hashed as it is read
            sha = hashlib.sha256()
            raw = _read_guarded(fmt, p, select, lambda: read_csv(p, select, sha256=sha, known=known,
                                                                 date_order=date_order))
            sha256 = sha.hexdigest()
        else:  # a .csv.gz: its compressed bytes hashed after it (from the page cache)
            raw = _read_guarded(fmt, p, select, lambda: read_csv(p, select, known=known, date_order=date_order))
            sha256 = file_sha256(p)
    elif fmt == "xlsx":  # read by openpyxl, hashed after it (from the page cache)
        from rigid.io._csv import known_names
        from rigid.io._xlsx import read_xlsx

        date_order, sheet = log_options(p, rig_obj)
        known = known_names(mapping)
        raw = _read_guarded(fmt, p, select, lambda: read_xlsx(p, select, known=known, date_order=date_order,
                                                              sheet=sheet))
        sha256 = file_sha256(p)
    else:  # the decoder reads the file itself: hashed after it (from the page cache)
        raw = _read_guarded(fmt, p, select, said=said)
        sha256 = file_sha256(p)
    start, start_from = start_time_of(p, fmt, parquet=parquet)
    data = parquet = None  # a Parquet file's bytes released (its columns are decoded)
    if rig_obj is None and raw.rig_text is not None and not embedded_used:
        rig_obj = rig_from_toml(raw.rig_text, f"{p} (embedded rig)")
        mapping.update(rig_obj.channels)
    if wanted is not None and select is None:
        raw.columns = {k: v for k, v in raw.columns.items() if canonical(k) in wanted}
    start_time = datetimes_to_seconds(raw, lambda name: canonical(name) == "t")
    if start_time and raw.time_start:  # the first stamp as written (with its own UTC offset)
        start_time = raw.time_start
    _apply_declared_units(p, raw, rig_obj, canonical)
    cols, units, headers, inspected = _to_si(p, raw, canonical)
    if wanted is not None:
        missing = sorted(wanted - set(cols))
        if missing:
            raise MissingChannelError(p, missing, list(cols))
    if start_time and start_from != "metadata":  # a datetime time column beats the file's mtime
        start, start_from = start_time, "column"
    source = Source(path=p, format=fmt, sha256=sha256, start_time=start, start_time_from=start_from)
    for note in raw.notes:  # the reader's notes: warned here, kept among the log's warnings by the checks
        warnings.warn(note, DataQualityWarning, stacklevel=3)
    return _check(cols, rig=rig_obj, source=source, units=units, headers=headers,
                  required=None if wanted is None else sorted(wanted), stacklevel=4, inspected=inspected,
                  prior=raw.notes)


#: the keys of the rig file's ``[log]`` table: how to read the plant's log files
LOG_KEYS = ("date_order", "sheet")


def log_options(path: str, rig: RigDescription | None) -> tuple[str | None, str | None]:
    """``(date_order, sheet)`` from the rig file's ``[log]`` table (None where not given).

    ``date_order`` (``"day-first"`` or ``"month-first"``) reads time stamps such as
    ``03/04/2026 08:15:02`` whose column does not tell; ``sheet`` names the sheet of an
    ``.xlsx`` log that has several.  Other keys or values are a RigFileError.
    """
    from rigid.io._stamps import DATE_ORDERS

    table = (rig.extra.get("log") if rig is not None else None) or {}
    if not isinstance(table, Mapping):
        raise RigFileError(path, "[log] must be a table", 'e.g. [log] date_order = "day-first"')
    unknown = sorted(set(table) - set(LOG_KEYS))
    if unknown:
        raise RigFileError(path, f"[log] unknown key {unknown[0]!r}", f"valid keys: {', '.join(LOG_KEYS)}")
    order, sheet = table.get("date_order"), table.get("sheet")
    if order is not None and order not in DATE_ORDERS:
        raise RigFileError(path, f"[log] date_order = {order!r} is not one of {', '.join(map(repr, DATE_ORDERS))}",
                           'e.g. date_order = "day-first" for 03/04/2026 meaning 3 April')
    if sheet is not None and (not isinstance(sheet, str) or not sheet):
        raise RigFileError(path, f"[log] sheet = {sheet!r} must be the name of a sheet", 'e.g. sheet = "Data"')
    return order, sheet


def _apply_declared_units(path: str, raw: RawTable, rig: RigDescription | None,
                          canonical: Callable[[str], str]) -> None:
    """Units of the rig file's ``[units]`` table (file column or channel name -> unit) for the
    columns whose file says none; a unit that contradicts the file's is a RigFileError."""
    table = (rig.extra.get("units") if rig is not None else None) or {}
    if not isinstance(table, Mapping):
        raise RigFileError(path, "[units] must be a table of channel = \"unit\"", 'e.g. z_left = "mm"')
    present = {n: canonical(n) for n in raw.columns}
    for key, unit in table.items():
        if not isinstance(unit, str) or unit not in UNITS:
            raise RigFileError(path, f"[units] {key} = {unit!r} is not a unit rigid knows",
                               f"use one of: {', '.join(UNITS)}")
        cols = [n for n, c in present.items() if key in (n, c)]
        if not cols and key not in CHANNEL_QUANTITY:
            raise RigFileError(path, f"[units] {key!r} is neither a column of the log nor a channel name",
                               f"columns: {', '.join(present) or 'none'}")
        for n in cols:
            have = raw.units.get(n)
            if have is None:
                raw.units[n] = unit
            elif have != unit:
                raise RigFileError(path, f"[units] {key} = {unit!r} contradicts the file, which says {have!r}",
                                   "remove the [units] entry or fix the file's header")


def _inspector(canonical: Callable[[str], str]) -> Callable[[str, np.ndarray], Facts]:
    """What the Parquet reader computes of each float64 column once it is decoded (a large file's
    columns shared out between threads): the facts the checks need
    (:func:`rigid.io.check.inspect_column`), so that they read each column only once."""
    return lambda name, x: inspect_column(x, canonical(name) == "t")


def _to_si(path: str, raw: RawTable, canonical: Callable[[str], str]
           ) -> tuple[dict[str, np.ndarray], dict[str, str | None], dict[str, str], dict[str, tuple[np.ndarray, Facts]]]:
    """Canonical names and SI units: (columns, units as in the file, headers, the reader's facts
    of the columns handed over unchanged, by canonical name)."""
    cols: dict[str, np.ndarray] = {}
    units: dict[str, str | None] = {}
    headers: dict[str, str] = {}
    inspected: dict[str, tuple[np.ndarray, Facts]] = {}
    for name in list(raw.columns):
        arr = raw.columns.pop(name)
        cname = canonical(name)
        unit = raw.units.get(name)
        header = raw.headers.get(name, name)
        label = name if cname == name else f"{name} ({cname})"
        quantity = CHANNEL_QUANTITY.get(cname)
        if quantity is None and unit is not None and unit not in UNITS:
            cname = join_unit(cname, unit)  # unknown unit on a pass-through channel: keep as is
            unit = None
        if cname in cols:
            raise SweepFormatError(path, f"channel {cname} appears twice (column {header!r})",
                                   "drop one of the columns or fix the [channels] table of the rig file")
        factor = unit_factor(unit, quantity=quantity, path=path, channel=label)
        arr = _numeric(path, cname, arr, header)
        cols[cname] = arr * factor if factor != 1.0 else arr
        units[cname] = unit
        headers[cname] = header
        found = raw.inspected.pop(name, None)
        if found is not None and found[0] is cols[cname]:  # facts of the values converted: not these
            inspected[cname] = found  # type: ignore[assignment]
        del arr, found
    raw.inspected.clear()
    return cols, units, headers, inspected


_SAVE_FORMATS = ("csv", "csv.gz", "parquet", "mcap", "mdf", "tdms")


def save_sweep(log: SweepLog, path: str | os.PathLike[str], *, format: str | None = None,
               units: Mapping[str, str] | None = None, block_size: int = 1000,
               mcap_encoding: str = "binary") -> None:
    """Write a sweep log.

    Parameters
    ----------
    log : SweepLog
        The log (SI inside).
    path : str or PathLike
        Destination; its suffix gives the format unless ``format`` is given.
    format : {"csv", "csv.gz", "parquet", "mcap", "mdf", "tdms"}, optional
        Format to write.
    units : Mapping[str, str], optional
        Channel -> unit to write it in (e.g. ``{"z_left": "mm", "p_left_a": "bar"}``); others SI.
    block_size : int, optional
        MCAP only: samples per message (default 1000; 1 writes one message per sample).
    mcap_encoding : {"binary", "json"}, optional
        MCAP only: ``"binary"`` (default) writes ``rigid-f64le`` messages (little-endian float64
        blocks, decoded several times faster), ``"json"`` JSON objects any MCAP tool can show
        (see ``docs/formats.md``).  Both round-trip bit-exactly.

    Notes
    -----
    CSV floats are written with the shortest representation that reads back to the same
    float64 (like ``repr``/``%.17g``), so CSV round trips are bit-exact in the written unit;
    converting to a non-SI unit and back costs at most a few ulp.  The rig is embedded in
    Parquet/MCAP/MDF/TDMS files and written beside CSV files as ``<stem>.rig.toml``.
    """
    p = os.fspath(path)
    if format is None:
        format = format_of(p)
    if format not in _SAVE_FORMATS:
        raise ValueError(f"`format` must be one of {', '.join(map(repr, _SAVE_FORMATS))}, not {format!r}")
    if not isinstance(block_size, int) or block_size < 1:
        raise ValueError(f"`block_size` must be a positive integer, not {block_size!r}")
    if mcap_encoding not in ("binary", "json"):
        raise ValueError(f"`mcap_encoding` must be 'binary' or 'json', not {mcap_encoding!r}")
    file_units: dict[str, str | None] = dict(units or {})
    for k in file_units:
        if k not in log.data.columns:
            raise ValueError(f"units given for {k!r}, which is not a channel of the log")
    cols: dict[str, np.ndarray] = {}
    headers: dict[str, str] = {}
    for name in log.channels:
        u = file_units.get(name)
        x = log.data[name].to_numpy(dtype=np.float64)
        cols[name] = np.asarray(from_si(x, u, quantity=CHANNEL_QUANTITY.get(name), channel=name))
        headers[name] = join_unit(name, u)
    rig_text = rig_to_toml(log.rig) if log.rig is not None else None
    if format in ("csv", "csv.gz"):
        from rigid.io._csv import write_csv

        write_atomic(Path(p), lambda tmp: write_csv(str(tmp), cols, headers))
        if rig_text is not None:
            write_text_atomic(Path(sidecar_rig_path(p)), rig_text)
    elif format == "parquet":
        from rigid.io._parquet import write_parquet

        write_atomic(Path(p), lambda tmp: write_parquet(str(tmp), cols, headers, file_units, rig_text))
    elif format == "mcap":
        from rigid.io._mcap import write_mcap

        write_atomic(Path(p), lambda tmp: write_mcap(str(tmp), cols, file_units, rig_text, block_size=block_size,
                                                     encoding=mcap_encoding))
    elif format == "mdf":
        from rigid.io._mdf import write_mdf

        write_atomic(Path(p), lambda tmp: write_mdf(str(tmp), cols, file_units, rig_text))
    else:
        from rigid.io._tdms import write_tdms

        write_atomic(Path(p), lambda tmp: write_tdms(str(tmp), cols, file_units, rig_text))
