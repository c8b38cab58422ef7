"""app.compute's use of the C library: malloc_trim and mallopt from glibc, or nothing where there is none."""

import ctypes.util

import pytest

from rehabkit.app import compute

GLIBC = compute._MALLOC_TRIM is not None


def test_malloc_trim_is_found_where_the_c_library_has_it():
    name = ctypes.util.find_library("c") or "libc.so.6"
    try:
        has_trim = hasattr(ctypes.CDLL(name), "malloc_trim")
    except OSError:
        has_trim = False
    assert GLIBC == has_trim
    if GLIBC:
        assert compute._MALLOC_TRIM.argtypes == [ctypes.c_size_t] and compute._MALLOC_TRIM.restype is ctypes.c_int
        assert compute._MALLOC_TRIM(0) in (0, 1)


def test_the_environments_arena_limit_wins(monkeypatch):
    monkeypatch.setenv("MALLOC_ARENA_MAX", "4")
    assert compute.limit_malloc_arenas(1) is False


@pytest.mark.skipif(not GLIBC, reason="no glibc on this system")
def test_the_arena_limit_is_set_with_glibc(monkeypatch):
    monkeypatch.delenv("MALLOC_ARENA_MAX", raising=False)
    assert compute.limit_malloc_arenas(1) is True  # what create_app does: one arena for the whole server


def test_the_c_library_is_loaded_once(monkeypatch):
    loads = []
    real = ctypes.CDLL

    def counting(*args, **kwargs):
        loads.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(ctypes, "CDLL", counting)
    monkeypatch.delenv("MALLOC_ARENA_MAX", raising=False)
    compute._libc.cache_clear()
    try:
        first = compute._libc()
        for _ in range(3):
            compute.limit_malloc_arenas(1)
        assert compute._libc() is first and len(loads) == 1
    finally:
        compute._libc.cache_clear()


def test_a_function_the_c_library_lacks_is_none():
    assert compute._c_function("no_such_function_in_any_libc", [], ctypes.c_int) is None
