"""The first-run notice: one line when numba compiles, nothing when nothing compiles."""

import io

from numba import njit

from rigid._jit_notice import MESSAGE, announce_compilation


def test_one_line_at_the_first_compile_only():
    @njit(cache=False)
    def f(x):
        return x + 1

    @njit(cache=False)
    def g(x):
        return x * 2

    buf = io.StringIO()
    with announce_compilation(buf):
        assert f(1) == 2
        assert g(2) == 4  # a second compile in the same block says nothing more
    assert buf.getvalue() == MESSAGE + "\n"


def test_silent_when_everything_is_compiled_already():
    @njit(cache=False)
    def h(x):
        return x - 1

    assert h(1) == 0  # compiled before the block
    buf = io.StringIO()
    with announce_compilation(buf):
        assert h(3) == 2
    assert buf.getvalue() == ""


def test_listener_removed_after_the_block():
    @njit(cache=False)
    def k(x):
        return -x

    buf = io.StringIO()
    with announce_compilation(buf):
        pass
    assert k(1) == -1
    assert buf.getvalue() == ""
