"""The compiled-kernel cache: hit, stale entry, corrupted file, parallel builders."""

import hashlib
import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from derivation.codegen import STALE_SECONDS, CompileOptions, cache_key, load_or_build

OPTIONS = CompileOptions(flags=("-O1",))
ROOT = Path(__file__).resolve().parents[2]


def cubic() -> ca.Function:
    x = ca.SX.sym("x", 2)
    return ca.Function("cubic", [x], [x**3 + x[0] * x[1]], ["x"], ["y"])


class CountingBuilder:
    """The builder a miss calls; counts its calls."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self):
        self.calls += 1
        return [cubic()], {"weights": np.arange(3.0)}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SETTETHER_CACHE", str(tmp_path))
    return tmp_path


def load(key: str, builder: CountingBuilder, **kwargs):
    return load_or_build(key, builder, options=OPTIONS, **kwargs)


def check(loaded) -> None:
    x = np.array([0.5, -2.0])
    np.testing.assert_allclose(loaded.functions["cubic"](x).full().ravel(), x**3 + x[0] * x[1])
    np.testing.assert_array_equal(loaded.arrays["weights"], np.arange(3.0))


def manifest(cache: Path, key: str) -> dict:
    return json.loads((cache / key / "manifest.json").read_text())


def test_hit(cache):
    builder = CountingBuilder()
    first = load("k1", builder)
    second = load("k1", builder)
    assert builder.calls == 1
    assert (first.reused, second.reused) == (False, True)
    assert first.compiled and second.functions["cubic"].class_name() == "External"
    assert first.records["cubic"].sha256 == second.records["cubic"].sha256
    check(second)


def test_force_rebuilds_and_removes_the_replaced_files(cache):
    builder = CountingBuilder()
    old = load("k1", builder).records["cubic"].path
    new = load("k1", builder, force=True).records["cubic"].path
    assert builder.calls == 2 and new != old
    assert not Path(old).exists() and Path(new).exists()


def test_new_key_builds_a_new_entry(cache):
    builder = CountingBuilder()
    load(cache_key({"n_fe": 10}, OPTIONS), builder)
    load(cache_key({"n_fe": 11}, OPTIONS), builder)
    assert builder.calls == 2
    assert len([p for p in cache.iterdir() if p.is_dir()]) == 2


def test_stale_manifest_is_rebuilt(cache):
    builder = CountingBuilder()
    load("k1", builder)
    stale = manifest(cache, "k1")
    stale["key"] = "k0"
    (cache / "k1" / "manifest.json").write_text(json.dumps(stale))
    rebuilt = load("k1", builder)
    assert builder.calls == 2 and not rebuilt.reused
    assert manifest(cache, "k1")["key"] == "k1"
    check(rebuilt)


@pytest.mark.parametrize("damage", ["library", "library_and_digest", "arrays", "manifest"])
def test_corrupted_entry_is_rebuilt(cache, damage):
    builder = CountingBuilder()
    load("k1", builder)
    entry = manifest(cache, "k1")
    library = cache / "k1" / entry["kernels"]["cubic"]["file"]
    if damage.startswith("library"):
        library.write_bytes(b"not an ELF file")
    if damage == "library_and_digest":
        # the digest matches the damaged file: only the failed load can tell
        entry["kernels"]["cubic"]["sha256"] = hashlib.sha256(b"not an ELF file").hexdigest()
        (cache / "k1" / "manifest.json").write_text(json.dumps(entry))
    if damage == "arrays":
        (cache / "k1" / entry["arrays"]["file"]).write_bytes(b"PK\x03\x04 truncated")
    if damage == "manifest":
        (cache / "k1" / "manifest.json").write_text('{"key": "k1", "kern')
    rebuilt = load("k1", builder)
    assert builder.calls == 2 and not rebuilt.reused
    check(rebuilt)
    assert load("k1", builder).reused


PARALLEL_BUILD = textwrap.dedent(
    """
    import sys
    import casadi as ca
    import numpy as np
    from derivation.codegen import CompileOptions, load_or_build

    x = ca.SX.sym("x", 2)
    f = ca.Function("cubic", [x], [x**3 + x[0] * x[1]], ["x"], ["y"])
    loaded = load_or_build(
        "shared", lambda: ([f], {"weights": np.arange(3.0)}),
        options=CompileOptions(flags=("-O1",)), force=sys.argv[1] == "force",
    )
    value = loaded.functions["cubic"]([0.5, -2.0]).full().ravel()
    assert np.allclose(value, [0.125 - 1.0, -8.0 - 1.0]), value
    print(loaded.reused)
    """
)


def test_two_processes_building_at_once(cache):
    env = {**os.environ, "SETTETHER_CACHE": str(cache), "PYTHONPATH": str(ROOT)}
    processes = [
        subprocess.Popen(
            [sys.executable, "-c", PARALLEL_BUILD, "force"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    for process in processes:
        out, err = process.communicate(timeout=120)
        assert process.returncode == 0, err
        assert out.strip() == "False"
    builder = CountingBuilder()
    after = load("shared", builder)
    assert after.reused and builder.calls == 0
    check(after)


def test_a_build_removes_what_killed_builds_and_lost_races_left(cache):
    """A killed build leaves its build-* folder and the libraries it had moved in; the loser of
    a race leaves files no manifest names. The next build of the entry deletes those older
    than STALE_SECONDS and keeps younger ones (a build may be running in another process)."""
    builder = CountingBuilder()
    loaded = load("k1", builder)
    entry = cache / "k1"
    library = Path(loaded.records["cubic"].path)
    arrays = entry / manifest(cache, "k1")["arrays"]["file"]
    killed = entry / "build-killed"
    killed.mkdir()
    (killed / "cubic.c").write_text("/* generated */")
    stale = [killed, entry / "cubic-0123456789ab.so", entry / "arrays-0123456789ab.npz"]
    stale[1].write_bytes(library.read_bytes())
    stale[2].write_bytes(arrays.read_bytes())
    young = [entry / "cubic-fedcba987654.so", entry / "build-running"]
    young[0].write_bytes(library.read_bytes())
    young[1].mkdir()
    old = time.time() - STALE_SECONDS - 60
    for path in stale:
        os.utime(path, (old, old))
    rebuilt = load("k1", builder, force=True)
    check(rebuilt)
    assert [path.exists() for path in stale] == [False, False, False]
    assert [path.exists() for path in young] == [True, True]
    assert not library.exists() and not arrays.exists()  # the replaced manifest's files
    listed = {Path(record.path).name for record in rebuilt.records.values()}
    listed.add(manifest(cache, "k1")["arrays"]["file"])
    left = {path.name for path in entry.iterdir()}
    assert left == listed | {"manifest.json"} | {path.name for path in young}
