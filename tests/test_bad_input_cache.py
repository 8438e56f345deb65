"""The compiled-code cache is private and verified; damaged libraries are rebuilt (issue 9)."""

import os
import shutil
import stat
import subprocess
import sys
import textwrap

import pytest

from symctl import errors
from symctl.codegen.cache import cache_dir, cached_library, file_sha256

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX permissions")

BUILD_AND_CALL = textwrap.dedent("""
    import casadi as ca, numpy as np
    from symctl.codegen.native import BatchFunction
    x = ca.SX.sym("x", 3)
    f = ca.Function("cache_probe", [x], [ca.sin(x) * 2.0])
    out = BatchFunction(f, 4, "native")(np.arange(12.0).reshape(4, 3))
    assert np.allclose(out, 2 * np.sin(np.arange(12.0).reshape(4, 3)), rtol=0, atol=1e-15)
    print("ok")
""")


def _run(cache):
    env = dict(os.environ, SYMCTL_CACHE=str(cache))
    return subprocess.run([sys.executable, "-c", BUILD_AND_CALL], env=env, capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def built_cache(tmp_path_factory):
    """A cache holding the probe's verified library, built once by a separate process."""
    cache = tmp_path_factory.mktemp("built") / "cache"
    proc = _run(cache)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok", proc.stderr
    return cache


@pytest.mark.parametrize("damage", ["truncate", "garbage", "drop record"])
def test_damaged_library_is_rebuilt_not_loaded(tmp_path, built_cache, damage):
    cache = tmp_path / "cache"
    shutil.copytree(built_cache, cache)
    cache.chmod(0o700)
    (so,) = cache.glob("sym_cache_probe*.so")
    if damage == "truncate":
        so.write_bytes(so.read_bytes()[:4096])
    elif damage == "garbage":
        so.write_bytes(b"\x7fELF" + os.urandom(20000))
    else:
        so.with_name(so.name + ".sha256").unlink()
    proc = _run(cache)  # a damaged library that reached dlopen would crash this process (SIGBUS / SIGSEGV)
    record = so.with_name(so.name + ".sha256").read_text().strip()
    assert proc.returncode == 0
    assert proc.stdout.strip() == "ok"
    assert record == file_sha256(so)


def test_cache_path_that_is_a_file(tmp_path, monkeypatch):
    f = tmp_path / "file"
    f.write_text("x")
    monkeypatch.setenv("SYMCTL_CACHE", str(f))
    with pytest.raises(errors.CacheError) as raised:
        cache_dir()
    assert raised.value.field == "SYMCTL_CACHE"


def test_cache_writable_by_others_is_refused(tmp_path, monkeypatch):
    d = tmp_path / "open"
    d.mkdir()
    d.chmod(0o777)
    monkeypatch.setenv("SYMCTL_CACHE", str(d))
    with pytest.raises(errors.CacheError) as raised:
        cache_dir()
    assert raised.value.field == "SYMCTL_CACHE"


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to give a directory to another user")
def test_cache_owned_by_another_user_is_refused(tmp_path, monkeypatch):
    d = tmp_path / "theirs"
    d.mkdir(mode=0o700)
    os.chown(d, 12345, 12345)
    monkeypatch.setenv("SYMCTL_CACHE", str(d))
    with pytest.raises(errors.CacheError) as raised:
        cache_dir()
    assert raised.value.field == "SYMCTL_CACHE"


def test_default_cache_is_per_user_and_private(tmp_path, monkeypatch):
    monkeypatch.delenv("SYMCTL_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    d = cache_dir()
    assert d == tmp_path / "xdg" / "symctl"
    assert stat.S_IMODE(d.stat().st_mode) == 0o700


def test_default_cache_without_xdg_is_under_home(tmp_path, monkeypatch):
    monkeypatch.delenv("SYMCTL_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert cache_dir() == tmp_path / ".cache" / "symctl"


def test_cached_library_builds_once_and_records_the_hash(tmp_path, monkeypatch):
    monkeypatch.setenv("SYMCTL_CACHE", str(tmp_path / "c"))
    builds = []

    def build(p):
        builds.append(p)
        p.write_bytes(b"library bytes")

    a = cached_library("lib_x", build)
    b = cached_library("lib_x", build)
    assert a == b
    assert len(builds) == 1
    assert (a.parent / "lib_x.so.sha256").read_text().strip() == file_sha256(a)
