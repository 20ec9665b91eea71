"""The compiled CSV kernel (rigid.io._csv_kernel): it claims to convert plain decimal numbers
exactly as Python's ``float`` and pyarrow do (bit for bit, the sign of zero included) and to
give up every block outside its grammar, so that pyarrow (then the tolerant reader that names
the row) parses it as before.  Both claims are checked differentially: against ``float`` on
hard inputs (random doubles and bit patterns, subnormals, the ends of the range, long digit
strings, exact midpoints between doubles and their neighbours), against pyarrow on the same
blocks and on a fuzz of short cells over the grammar's alphabet; the give-up cases one by one;
skipped columns, the parts of a block parsed at once, the Eisel-Lemire table (against exact integers) and
``load_sweep`` with the kernel on and off."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pytest

import rigid.io._csv_blocks as B
import rigid.io._csv_kernel as K
from rigid.exceptions import SweepFormatError
from rigid.io import load_sweep
from tests.io.conftest import synthetic_frame

N = 20_000  # values per fuzz case


def _block(cells: list[str], cols: int, delim: str = ",", newline: str = "\n") -> bytes:
    """``cells`` row by row in ``cols`` columns (the last row padded with empty cells)."""
    cells = cells + [""] * (-len(cells) % cols)
    rows = [delim.join(cells[i : i + cols]) for i in range(0, len(cells), cols)]
    return (newline.join(rows) + newline).encode()


def _kernel(text: bytes, cols: int, delim: str = ",", dec: str = ".", slot=None, pool=None):
    slot = np.arange(cols, dtype=np.int64) if slot is None else np.asarray(slot, np.int64)
    return K.parse_block(memoryview(text), slot, delim, dec, int((slot >= 0).sum()), pool=pool)


def _arrow(text: bytes, cols: int, delim: str = ",", dec: str = ".") -> np.ndarray:
    """pyarrow's parse of the block as ``(cols, lines)`` float64 (nulls: NaN); raises
    ArrowInvalid when pyarrow does not take it."""
    names = [f"c{k}" for k in range(cols)]
    table = pacsv.read_csv(pa.py_buffer(text), read_options=pacsv.ReadOptions(column_names=names),
                           parse_options=pacsv.ParseOptions(delimiter=delim),
                           convert_options=pacsv.ConvertOptions(column_types={h: pa.float64() for h in names},
                                                                decimal_point=dec))
    return np.array([table.column(h).to_numpy(zero_copy_only=False) for h in names], np.float64).reshape(cols, -1)


def _floats(cells: list[str], cols: int) -> np.ndarray:
    """Python's float of each cell (empty: NaN), laid out as the kernel's ``(cols, lines)``."""
    cells = cells + [""] * (-len(cells) % cols)
    return np.array([float(c) if c else math.nan for c in cells]).reshape(-1, cols).T


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, np.float64).view(np.int64)


def _assert_bits(got: np.ndarray, want: np.ndarray, cells: list[str] | None = None, cols: int = 1) -> None:
    """Bit-identical (NaN compared as the same NaN); on failure the first differing cells."""
    assert got is not None, "the kernel gave the block up"
    assert got.shape == want.shape
    diff = np.argwhere(_bits(got) != _bits(want))
    if diff.size:
        show = []
        for j, r in diff[:5].tolist():
            cell = cells[r * cols + j] if cells is not None else "?"
            show.append(f"{cell!r}: kernel {got[j, r]!r}, want {want[j, r]!r}")
        raise AssertionError(f"{len(diff)} cells differ, e.g. " + "; ".join(show))


# -- the values: each case a list of cell strings ------------------------------------------------


def _exact(d: Decimal) -> str:
    """The exact decimal ``d`` as digits and an exponent (``12345e-7``), or plain when short."""
    sign, digits, exp = d.normalize().as_tuple()
    s = "".join(map(str, digits))
    return ("-" if sign else "") + (f"{s}e{exp}" if exp else s)


def _repr_wide(rng):
    x = rng.uniform(1, 10, N) * 10.0 ** rng.uniform(-300, 300, N)
    x[::2] = -x[::2]
    return [repr(v) for v in x.tolist()]


def _bit_patterns(rng):
    x = rng.integers(0, np.iinfo(np.uint64).max, 2 * N, dtype=np.uint64, endpoint=True).view(np.float64)
    return [repr(v) for v in x[np.isfinite(x)][:N].tolist()]


def _range_ends(rng):
    sub = rng.integers(1, 1 << 52, N // 4, dtype=np.int64).view(np.float64)  # subnormals
    low = (np.int64(1 << 52) + np.arange(-500, 500)).view(np.float64)  # around DBL_MIN
    top = (np.int64(0x7FEFFFFFFFFFFFFF) - np.arange(1000)).view(np.float64)  # below DBL_MAX
    v = np.concatenate([sub, low, top, -sub[:100], -top[:100]]).tolist()
    with localcontext() as ctx:
        ctx.prec = 1200
        over = Decimal(2) ** 1024 - Decimal(2) ** 970  # halfway between DBL_MAX and 2**1024: inf
        half_min = Decimal(2) ** -1075  # half the least subnormal: 0 (to even)
        edges = [over, over - Decimal(10) ** 280, over + 1, half_min, half_min * (1 + Decimal(10) ** -30),
                 half_min * (1 - Decimal(10) ** -30), Decimal(2) ** -1074 * 3 / 2]
    named = ["2.2250738585072011e-308", "2.2250738585072012e-308", "2.2250738585072014e-308",
             "4.9406564584124654e-324", "2.4703282292062327e-324", "2.4703282292062328e-324",
             "1.7976931348623157e308", "1.7976931348623158e308", "1.7976931348623159e308", "5e-324", "1e-323"]
    return ([repr(x) for x in v] + ["%.17e" % x for x in v] + ["%.25e" % x for x in v[:2000]]
            + [_exact(d) for d in edges] + [format(d, "e") for d in edges] + named)


def _formats(rng):
    x = rng.standard_normal(N) * 10.0 ** rng.uniform(-12, 25, N)
    k = N // 3
    return (["%.17e" % v for v in x[:k].tolist()] + ["%.15g" % v for v in x[k : 2 * k].tolist()]
            + ["%.20f" % v for v in x[2 * k :].tolist()])


def _short(rng):
    k = rng.integers(0, 10**7, N).tolist()
    d = rng.integers(0, 8, N).tolist()
    e = rng.integers(-30, 31, N).tolist()
    out = ["0.1", "0.2", "0.3", "7615000", "123456789012345678", "9007199254740993", "1e23", "8.41e21"]
    for i, (ki, di, ei) in enumerate(zip(k, d, e)):
        s = str(ki) if di == 0 else f"{ki // 10**di}.{ki % 10**di:0{di}d}"
        out.append(s if i % 3 else f"{s}e{ei}")
    return out


def _midpoints(rng):
    """Exact midpoints between adjacent doubles (17-40 significant digits; the integers among
    them have at most 20), and their nearest neighbours one unit in a further digit."""
    m = rng.integers(1 << 52, 1 << 53, N // 4).tolist()
    e = np.where(rng.random(N // 4) < 0.5, rng.integers(-6, 12, N // 4), rng.integers(-30, 71, N // 4)).tolist()
    out = []
    with localcontext() as ctx:
        ctx.prec = 400
        for mi, ei in zip(m, e):
            a = math.ldexp(mi, ei)
            mid = (Decimal(a) + Decimal(math.nextafter(a, math.inf))) / 2
            unit = Decimal(1) if mid == mid.to_integral_value() else Decimal(10) ** (mid.normalize().as_tuple()[2] - 1)
            out += [_exact(mid), _exact(mid + unit), _exact(mid - unit), format(mid, "f")]
    return out


_SPECIAL = ["007.50", "+.5", "1.", ".5", "1.e5", "-0", "+0", "-0.0", "0e0", "-0e-5", "0.000", "1e-400", "-1e-400",
            "1e400", "-1e400", "1E+05", "1e+05", "1E-05", "00000", "-.0e9", "0" * 40, "1" * 40, "9" * 19, "9" * 20,
            "18446744073709551615", "18446744073709551616", "10000000000000000000", "1" + "0" * 30 + "e-30",
            "0." + "0" * 400 + "1e400", "1" + "0" * 400 + "e-400", "1e0000000000000000000005", "1e-99999999999",
            "1e99999999999", "0e99999999999", "-0.0e-99999999999", "123.456e-2", "4.35e-3", "1.5e308", "2e-308",
            "9007199254740992", "9007199254740993e-5", "1e22", "1e-22", "1e23", "1e-23"]

CASES = {"repr_wide": _repr_wide, "bit_patterns": _bit_patterns, "range_ends": _range_ends,
         "formats": _formats, "short": _short, "midpoints": _midpoints, "special": lambda rng: _SPECIAL * 3}


@pytest.fixture(params=list(CASES))
def cells(request, rng):
    return CASES[request.param](rng)


def test_values_are_bit_identical_to_python_float(cells):
    """One column and four: the kernel's value of every cell is Python's float, bit for bit."""
    for cols in (1, 4):
        _assert_bits(_kernel(_block(cells, cols), cols), _floats(cells, cols), cells, cols)


def test_values_are_bit_identical_to_pyarrow(cells):
    """The same blocks (three columns, an empty cell now and then): the kernel's array is pyarrow's."""
    cells = list(cells)
    cells[::97] = [""] * len(cells[::97])
    text = _block(cells, 3)
    want = _arrow(text, 3)
    _assert_bits(_kernel(text, 3), want, cells + [""] * (-len(cells) % 3), 3)


def test_an_exponent_of_a_million_is_not_cut_short():
    """The kernel stops reading an exponent's digits at 100 000 (so that a long one cannot
    overflow): a cell whose significand has ~1e5 leading or trailing zeros brings the result
    back into range, and the value must still be the exact one (here inf and 0.0)."""
    for cell in ["0." + "0" * 99_999 + "1e1000000", "1" + "0" * 99_999 + "e-1000000"]:
        text = (cell + "\n").encode()
        assert _bits(_arrow(text, 1)) == _bits(_floats([cell], 1))
        got = _kernel(text, 1)
        assert got is None or _bits(got) == _bits(_floats([cell], 1)), (cell[:8] + "..." + cell[-10:], got)


# -- the grammar: a fuzz against pyarrow ------------------------------------------------------------


def _grammar_cell(rng) -> str:
    """A random cell of the kernel's grammar (empty now and then)."""
    if rng.random() < 0.05:
        return ""
    sign = ["", "-", "+"][rng.integers(3)]
    a = "".join(rng.choice(list("0123456789"), rng.integers(0, 6)))
    b = "".join(rng.choice(list("0123456789"), rng.integers(0, 6)))
    if not a and not b:
        a = str(rng.integers(10))
    body = a if a and rng.random() < 0.3 else f"{a}.{b}"
    if rng.random() < 0.4:
        body += ["e", "E"][rng.integers(2)] + ["", "-", "+"][rng.integers(3)] + str(rng.integers(0, 400))
    return sign + body


def _noise_cell(rng) -> str:
    return "".join(rng.choice(list('0123456789.eE+- ,x"\r'), rng.integers(0, 5)))


def test_grammar_fuzz_the_kernel_gives_up_or_agrees_with_pyarrow(rng):
    """Blocks of 1-4 lines of 3 cells, each cell from the grammar or (15 %) random characters of
    its alphabet and beyond: either the kernel gives the block up, or pyarrow takes the block
    and gives the same array.  Blocks made of grammar cells only are all accepted."""
    outcomes = {"accepted": 0, "given_up": 0, "grammar_only": 0}
    for _ in range(1500):
        lines, noise = [], False
        for _ in range(rng.integers(1, 5)):
            row = []
            for _ in range(3):
                if rng.random() < 0.15:
                    row.append(_noise_cell(rng))
                    noise = True
                else:
                    row.append(_grammar_cell(rng))
            lines.append(",".join(row))
        text = ("\r\n" if rng.random() < 0.2 else "\n").join(lines).encode() + b"\n"
        got = _kernel(text, 3)
        if got is None:
            assert noise, f"a block of the grammar given up: {text!r}"
            outcomes["given_up"] += 1
            continue
        outcomes["accepted"] += 1
        outcomes["grammar_only"] += not noise
        try:
            want = _arrow(text, 3)
        except pa.ArrowInvalid as err:
            raise AssertionError(f"the kernel accepted {text!r}, which pyarrow rejects ({err})") from None
        assert _bits(got).tolist() == _bits(want).tolist(), text
    assert outcomes["given_up"] > 200 and outcomes["accepted"] > 200 and outcomes["grammar_only"] > 200, outcomes


def test_decimal_comma_and_semicolons(rng):
    cells = _repr_wide(rng)[:5000] + _midpoints(rng)[:5000] + _SPECIAL
    comma = [c.replace(".", ",") for c in cells]
    text = _block(comma, 4, delim=";")
    want = _floats(cells, 4)
    _assert_bits(_kernel(text, 4, delim=";", dec=","), want, cells, 4)
    _assert_bits(_arrow(text, 4, delim=";", dec=","), want)
    assert _kernel(b"1.5;2\n", 2, delim=";", dec=",") is None  # a point is not the decimal mark here


# -- giving up ----------------------------------------------------------------------------------

_GIVE_UP = {
    "quoted field": b'1,"2",3\n',
    "space before": b"1, 2,3\n",
    "space after": b"1,2 ,3\n",
    "nan": b"1,nan,3\n",
    "NaN": b"1,NaN,3\n",
    "inf": b"1,inf,3\n",
    "-inf": b"1,-inf,3\n",
    "blank line": b"1,2,3\n\n4,5,6\n",
    "blank CRLF line": b"1,2,3\r\n\r\n4,5,6\r\n",
    "lone CR": b"1,2,3\r4,5,6\n",
    "lone CR mid-cell": b"1,2\r,3\n",
    "too many fields": b"1,2,3\n4,5,6,7\n",
    "trailing delimiter": b"1,2,3,\n",
    "too few fields": b"1,2,3\n4,5\n",
    "minus alone": b"1,-,3\n",
    "plus alone": b"1,+,3\n",
    "point alone": b"1,.,3\n",
    "sign and point": b"1,-.,3\n",
    "1e": b"1,1e,3\n",
    "1e+": b"1,1e+,3\n",
    "e5": b"1,e5,3\n",
    "two points": b"1,1.2.3,3\n",
    "two signs": b"1,+-1,3\n",
    "sign after digits": b"1,1-,3\n",
    "hex": b"1,0x10,3\n",
    "underscore": b"1,1_000,3\n",
    "a letter": b"1,2,3x\n",
}


@pytest.mark.parametrize("text", list(_GIVE_UP.values()), ids=list(_GIVE_UP))
def test_outside_the_grammar_the_block_is_given_up(text):
    assert _kernel(text, 3) is None


def _lines(buf: bytes, cols: int, slow_rows: int = 16, room: int = 16):
    out = np.zeros((cols, room))
    slow = np.zeros((slow_rows, 4), np.int64)
    return K.parse_lines(np.frombuffer(buf, np.uint8), np.arange(cols, dtype=np.int64), ord(","), ord("."),
                         out, 0, slow, K.POW10_HI, K.POW10_LO)


def test_kernel_status_no_final_line_feed_no_room_and_a_full_slow_list():
    assert _lines(b"1,2\n3,4\n", 2)[0] == K.OK
    assert _lines(b"1,2\n3,4", 2)[0] == K.GIVE_UP  # the last line without its line feed
    assert _lines(b"1,2\n3,4\n5,6\n", 2, room=2)[0] == K.GIVE_UP  # more lines than out has columns
    slow3 = b"1e400,5e-324\n1e-330,2\n"  # three cells for Python's float
    status, lines, listed = _lines(slow3, 2, slow_rows=3)
    assert (status, lines, listed) == (K.OK, 2, 3)
    assert _lines(slow3 + b"3,1e999\n", 2, slow_rows=3)[0] == K.FULL  # a fourth: no room


def test_a_block_with_more_fallback_cells_than_the_slow_list_is_given_up():
    """parse_block lists at most SLOW_MAX + 1 cells per part for Python's float (1e400: out of
    the table's range; the first list, of SLOW_FIRST + 1, overflows and a longer one is
    tried); a block with more is given up, one with 65536 is converted."""
    assert K.SLOW_MAX == 1 << 16 and K.SLOW_FIRST < 1 << 16 - 4
    ok = _kernel(b"1e400\n" * (1 << 16), 1)
    assert ok is not None and ok.shape == (1, 1 << 16) and np.all(ok == math.inf)
    assert _kernel(b"1e400\n" * ((1 << 16) + 2), 1) is None


def test_skipped_columns_are_not_parsed_but_quotes_give_up():
    slot = [0, -1, 1, -1]
    text = b"1.5,hello world,2.5,nan\n-0,x y z,7e-3,\n"
    got = _kernel(text, 4, slot=slot)
    _assert_bits(got, np.array([[1.5, -0.0], [2.5, 7e-3]]))
    assert _kernel(b'1.5,"hello",2.5,x\n', 4, slot=slot) is None
    assert _kernel(b'1.5,a,2.5,b"c\n', 4, slot=slot) is None
    assert _kernel(b"1.5,a\rb,2.5,c\n", 4, slot=slot) is None  # a lone CR, even in a skipped field
    assert _kernel(b"1.5,a,2.5\n", 4, slot=slot) is None  # still one field short


# -- the parts parsed at once ---------------------------------------------------------------------


@pytest.mark.parametrize("part", [32, 200])
@pytest.mark.parametrize("lines", [1, 2, 3, 4, 5, 7, 12, 31, 200, 1001])
def test_parts_parsed_at_once_give_the_array_of_one(rng, monkeypatch, lines, part):
    """Lines of random lengths (so the cuts fall anywhere, in a cell or at a line end), some
    cells for Python's float in every part; a block of one line is one part."""
    monkeypatch.setattr(K, "PART_BYTES", part)
    cells = []
    for i in range(lines * 3):
        v = float(rng.standard_normal() * 10.0 ** rng.integers(-10, 10))
        cells.append(["%.25e" % v, repr(v), "", "1e-320", f"{abs(v):.6f}"[: rng.integers(1, 9)]][i % 5])
    text = _block(cells, 3, newline="\r\n" if lines % 2 else "\n")
    alone = _kernel(text, 3)
    assert alone is not None
    with ThreadPoolExecutor(2) as pool:
        split = _kernel(text, 3, pool=pool)
        _assert_bits(split, alone)
        _assert_bits(split, _floats(cells, 3), cells, 3)
        if lines > 3:
            bad = bytearray(text)
            bad[-3] = ord("x")  # in the last part's last line
            assert _kernel(bytes(bad), 3, pool=pool) is None
            bad = bytearray(text)
            bad[0] = ord('"')  # in the first part
            assert _kernel(bytes(bad), 3, pool=pool) is None


# -- the Eisel-Lemire table -----------------------------------------------------------------------


def _mantissa128(e: int) -> int:
    """floor(10**e * 2**s) for the s that puts it in [2**127, 2**128), in exact rationals."""
    x = Fraction(10) ** e
    s = 127 - math.floor(e * math.log2(10))
    while math.floor(x * Fraction(2) ** s) >= 1 << 128:
        s -= 1
    while math.floor(x * Fraction(2) ** s) < 1 << 127:
        s += 1
    return math.floor(x * Fraction(2) ** s)


def test_pow10_table_is_the_truncated_128_bit_mantissa(rng):
    assert K.POW10_HI.dtype == K.POW10_LO.dtype == np.uint64
    assert K.POW10_HI.size == K.POW10_LO.size == K.MAX_EXP10 - K.MIN_EXP10 + 1
    picks = {K.MIN_EXP10, K.MIN_EXP10 + 1, -343, -28, -27, -22, -1, 0, 1, 22, 27, 28, 38, 39, 40, 55,
             K.MAX_EXP10 - 1, K.MAX_EXP10, *rng.integers(K.MIN_EXP10, K.MAX_EXP10 + 1, 12).tolist()}
    for e in sorted(picks):
        m = _mantissa128(e)
        k = e - K.MIN_EXP10
        assert (int(K.POW10_HI[k]), int(K.POW10_LO[k])) == (m >> 64, m & ((1 << 64) - 1)), e
    assert int(K.POW10_HI[0]) == 0xFA8FD5A0081C0288 and int(K.POW10_LO[0]) == 0x1732C869CD60E453  # Go's 1e-348
    assert int(K.POW10_HI[-K.MIN_EXP10]) == 1 << 63 and int(K.POW10_LO[-K.MIN_EXP10]) == 0  # 1e0


def test_eisel_lemire_is_right_when_it_says_so(rng):
    """Random 1-19 digit significands and exponents: when it answers, it is float's answer;
    it answers most of the time; it declines an exact halfway case and a subnormal."""
    n, answered = 5000, 0
    digits = rng.integers(1, 20, n)
    man = [int(rng.integers(1, 10)) * 10 ** (d - 1) + int(rng.integers(0, 10 ** (d - 1))) for d in digits.tolist()]
    exp = rng.integers(-340, 300, n).tolist()
    for m, e in zip(man, exp):
        ok, v = K._eisel_lemire(np.uint64(m), np.int64(e), K.POW10_HI, K.POW10_LO)
        if ok:
            answered += 1
            assert np.float64(v).view(np.int64) == np.float64(float(f"{m}e{e}")).view(np.int64), (m, e)
    assert answered > 0.8 * n
    assert not K._eisel_lemire(np.uint64(2**53 + 1), np.int64(0), K.POW10_HI, K.POW10_LO)[0]  # halfway
    assert not K._eisel_lemire(np.uint64(1), np.int64(-310), K.POW10_HI, K.POW10_LO)[0]  # subnormal


# -- end to end: load_sweep with the kernel on and off ----------------------------------------------


def _sweep_csv(p, rng, n: int, newline: str = "\n", last_newline: bool = True) -> np.ndarray:
    f = synthetic_frame(rng, n=n)
    x = f[["t", "z_left", "p_left_a"]].to_numpy()
    lines = ["t,z_left,p_left_a"] + [f"{a!r},{b!r},{c!r}" for a, b, c in x.tolist()]
    p.write_bytes((newline.join(lines) + (newline if last_newline else "")).encode())
    return x


def _load_both(p, monkeypatch):
    """The sweep with the kernel off, then forced on (64 KiB blocks); how many blocks the kernel
    took."""
    took = []
    real = B.BlockFormat.values

    def spy(self, text, scratch):
        got = real(self, text, scratch)
        took.append(got is not None)
        return got

    monkeypatch.setattr(B.BlockFormat, "values", spy)
    monkeypatch.setattr(B, "_BLOCK_BYTES", 1 << 16)
    monkeypatch.setattr(B, "_KERNEL_MIN_BYTES", 1 << 62)
    off = load_sweep(p, channels=["z_left", "p_left_a"])
    assert not took
    monkeypatch.setattr(B, "_KERNEL_MIN_BYTES", 0)
    on = load_sweep(p, channels=["z_left", "p_left_a"])
    return off, on, took


@pytest.mark.parametrize("newline,last", [("\n", True), ("\n", False), ("\r\n", True)], ids=["lf", "no-final-lf", "crlf"])
def test_load_sweep_with_the_kernel_equals_without(tmp_path, rng, monkeypatch, newline, last):
    p = tmp_path / "s.csv"
    x = _sweep_csv(p, rng, 60_000 if newline == "\n" and last else 20_000, newline, last)
    off, on, took = _load_both(p, monkeypatch)
    assert len(took) > 10 and all(took)
    for j, c in enumerate(["t", "z_left", "p_left_a"]):
        np.testing.assert_array_equal(_bits(on.channel(c)), _bits(off.channel(c)))
        np.testing.assert_array_equal(_bits(on.channel(c)), _bits(x[:, j]))
    assert on.source.sha256 == off.source.sha256


def test_a_block_given_up_midway_loads_and_a_text_cell_names_its_row(tmp_path, rng, monkeypatch):
    """A quoted number in a later block: the kernel gives that block up, pyarrow parses it, the
    values are the same.  A text cell in a later block: the same SweepFormatError, naming the
    row, with the kernel on as off."""
    p = tmp_path / "q.csv"
    x = _sweep_csv(p, rng, 20_000)
    lines = p.read_text().split("\n")
    a, b, c = lines[12_001].split(",")
    lines[12_001] = f'{a},{b},"{c}"'  # the last cell of data row 12001, quoted
    p.write_text("\n".join(lines))
    off, on, took = _load_both(p, monkeypatch)
    assert not all(took) and sum(took) > 5
    for j, c in enumerate(["t", "z_left", "p_left_a"]):
        np.testing.assert_array_equal(_bits(on.channel(c)), _bits(x[:, j]))
        np.testing.assert_array_equal(_bits(on.channel(c)), _bits(off.channel(c)))

    lines[15_001] = lines[15_001].rsplit(",", 1)[0] + ",12.5x"
    p.write_text("\n".join(lines))
    monkeypatch.setattr(B, "_KERNEL_MIN_BYTES", 1 << 62)
    with pytest.raises(SweepFormatError, match=r"row 15001: non-numeric value '12.5x'") as off_err:
        load_sweep(p, channels=["z_left", "p_left_a"])
    monkeypatch.setattr(B, "_KERNEL_MIN_BYTES", 0)
    with pytest.raises(SweepFormatError) as on_err:
        load_sweep(p, channels=["z_left", "p_left_a"])
    assert str(on_err.value) == str(off_err.value)
