"""The disk cache: a second call loads, a corrupt or foreign file is recomputed."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from planners.cache import cache_dir, cached
from planners.grasps import GraspParams
from planners.objects import load_object
from planners.prepare import prepare_object


def test_second_call_loads_and_corruption_is_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(tmp_path))
    assert cache_dir() == tmp_path
    obj = load_object(trimesh.creation.box((0.06, 0.04, 0.03)))
    first = prepare_object(obj)
    assert not first.loaded
    # Its grasps and placements (beside the pieces' convexity and boxes, kept for loading and collision models).
    files = sorted(f for f in tmp_path.glob("*.npz") if f.name.startswith(("grasps-", "placements-")))
    assert len(files) == 2
    second = prepare_object(obj)
    assert second.loaded
    np.testing.assert_array_equal(first.grasps.poses, second.grasps.poses)
    # Truncate one file and flip a byte in the other: both are recomputed, not trusted.
    files[0].write_bytes(files[0].read_bytes()[:100])
    data = bytearray(files[1].read_bytes())
    data[len(data) // 2] ^= 0xFF
    files[1].write_bytes(bytes(data))
    third = prepare_object(obj)
    assert not third.loaded
    np.testing.assert_array_equal(first.grasps.poses, third.grasps.poses)
    assert prepare_object(obj).loaded  # and the repaired entries load again


def test_keys_follow_the_mesh_and_the_parameters(tmp_path, monkeypatch):
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(tmp_path))
    calls = []

    def compute():
        calls.append(1)
        return {"x": np.arange(3)}

    a, loaded = cached("t", "mesh-a", {"step": 0.01}, compute)
    assert not loaded and len(calls) == 1
    _, loaded = cached("t", "mesh-a", {"step": 0.01}, compute)
    assert loaded and len(calls) == 1
    cached("t", "mesh-b", {"step": 0.01}, compute)
    cached("t", "mesh-a", {"step": 0.02}, compute)
    assert len(calls) == 3
    obj = load_object(trimesh.creation.box((0.06, 0.04, 0.03)))
    assert not prepare_object(obj, GraspParams(step=0.02)).loaded


def test_cache_can_be_turned_off(tmp_path, monkeypatch):
    monkeypatch.setenv("REGRASP_GYM_CACHE", "off")
    assert cache_dir() is None
    _, loaded = cached("t", "m", {}, lambda: {"x": np.zeros(2)})
    _, loaded2 = cached("t", "m", {}, lambda: {"x": np.zeros(2)})
    assert not loaded and not loaded2


def _compute_once(folder: str, log: str, out: str, start) -> None:
    import os
    import time

    os.environ["REGRASP_GYM_CACHE"] = folder

    def compute():
        with open(log, "a") as f:
            f.write("computed\n")
        time.sleep(0.5)  # the other process, started together, asks meanwhile
        return {"x": np.arange(5)}

    start.wait()  # both ask for the entry at once
    arrays, _ = cached("demo", "digest", {"p": 1}, compute)
    np.save(out, arrays["x"])


def test_two_processes_compute_an_entry_once(tmp_path):
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    log = tmp_path / "log.txt"
    start = ctx.Barrier(2)
    procs = [ctx.Process(target=_compute_once,
                         args=(str(tmp_path / "cache"), str(log), str(tmp_path / f"{k}.npy"), start))
             for k in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert all(p.exitcode == 0 for p in procs)
    assert log.read_text() == "computed\n"  # the second waited on the lock, then loaded
    for k in range(2):
        np.testing.assert_array_equal(np.load(tmp_path / f"{k}.npy"), np.arange(5))



def test_an_unwritable_cache_only_costs_the_recomputation(tmp_path, monkeypatch, capsys):
    import errno
    import tempfile

    from planners import cache

    obj = load_object(trimesh.creation.box((0.06, 0.04, 0.03)))
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    read_only, full = tmp_path / "read_only", tmp_path / "full"
    real_mkstemp = tempfile.mkstemp

    def mkstemp(*args, dir=None, **kw):  # a read-only or full file system, as the OS reports it (even to root)
        for folder, code in ((read_only, errno.EROFS), (full, errno.ENOSPC)):
            if dir is not None and Path(dir) == folder:
                raise OSError(code, os.strerror(code))
        return real_mkstemp(*args, dir=dir, **kw)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    # A file where the folder should be, a folder under one, a path no one may create, read-only, full.
    for where in (a_file, a_file / "cache", Path("/proc/regrasp-gym-cache"), read_only, full):
        monkeypatch.setenv("REGRASP_GYM_CACHE", str(where))
        cache._WARNED.clear()
        p = prepare_object(obj)
        assert not p.loaded and len(p.grasps) > 0 and len(p.placements) > 0
        err = capsys.readouterr().err
        assert err.count("cannot be written") == 1 and "Traceback" not in err, (where, err)
    # A corrupt entry in a read-only cache: read, found corrupt, recomputed, not stored, no crash.
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(tmp_path / "filled"))
    prepare_object(obj)
    read_only.mkdir(exist_ok=True)
    for f in (tmp_path / "filled").glob("*.npz"):
        (read_only / f.name).write_bytes(b"corrupt")
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(read_only))
    cache._WARNED.clear()
    again = prepare_object(obj)
    assert not again.loaded and np.array_equal(again.grasps.poses, prepare_object(obj).grasps.poses)
    assert all(f.read_bytes() == b"corrupt" for f in read_only.glob("*.npz"))


def test_every_single_bit_flip_in_an_entry_is_recomputed(tmp_path, monkeypatch):
    # A flipped bit in a zip or array header reaches numpy's header parser or zipfile's flags,
    # which raise tokenize, syntax, NotImplemented or runtime errors: each must read as corrupt.
    monkeypatch.setenv("REGRASP_GYM_CACHE", str(tmp_path))
    arrays = {"x": np.arange(12.0).reshape(3, 4), "names": np.array(["a", "b"])}
    cached("t", "mesh", {}, lambda: arrays)
    path = next(tmp_path.glob("t-*.npz"))
    original = path.read_bytes()
    for offset in range(len(original)):
        data = bytearray(original)
        data[offset] ^= 1 << (offset % 8)  # every byte, each bit position in turn
        path.write_bytes(bytes(data))
        got, loaded = cached("t", "mesh", {}, lambda: arrays)
        # A bit that matters is recomputed and the entry rewritten; one that does not (a
        # header's padding, a timestamp) loads the same arrays.
        assert set(got) == set(arrays) and all(np.array_equal(got[k], arrays[k]) for k in arrays), offset
        if not loaded:
            assert cached("t", "mesh", {}, lambda: arrays)[1], offset
