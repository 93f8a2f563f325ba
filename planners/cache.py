"""A disk cache for per-object precomputation (grasps, placements, hand-over tables).

Entries are ``.npz`` files named by a SHA-256 key of the object's mesh bytes, the
parameters and the cache format version. The location is ``$REGRASP_GYM_CACHE`` (default
``~/.cache/regrasp-gym``); ``REGRASP_GYM_CACHE=off`` turns caching off. A file that is
corrupt, truncated or holds another key is recomputed and replaced, never trusted. A
cache that cannot be written (read-only, full, or a file where the folder should be) only
costs the recomputation: the entry is computed and returned, with one warning on stderr.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from pathlib import Path

import numpy as np

FORMAT_VERSION = 4
ENV = "REGRASP_GYM_CACHE"


def cache_dir() -> Path | None:
    """The cache folder, or None when caching is off."""
    where = os.environ.get(ENV, "")
    if where.lower() in ("off", "0", "none", "false"):
        return None
    return Path(where).expanduser() if where else Path.home() / ".cache" / "regrasp-gym"


def array_digest(arrays: Iterable[np.ndarray], prefix: str = "") -> str:
    """A SHA-256 hex digest of a prefix and arrays, each by its dtype, shape and bytes (C order)."""
    h = hashlib.sha256(prefix.encode())
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def pieces_digest(pieces: Iterable[tuple[np.ndarray, np.ndarray]]) -> str:
    """``array_digest`` of mesh pieces (vertices (V, 3) m, faces (F, 3)), as float64 vertices and int64 faces."""
    return array_digest(a for v, f in pieces for a in (np.asarray(v, dtype=float), np.asarray(f, dtype=np.int64)))


def package_versions(names: Iterable[str]) -> dict:
    """Each installed distribution's version by name (None for one that is not installed)."""
    from importlib import metadata

    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def library_versions() -> dict:
    """The versions of the libraries whose geometry an entry holds (trimesh, and scipy's qhull and numpy under it):
    part of the key of entries that keep their results, so that a cached value is what this install computes."""
    return package_versions(("trimesh", "scipy", "numpy"))


def cache_key(kind: str, digest: str, params: dict) -> str:
    """The key of one entry: what it is, the object's mesh digest, its parameters, the format."""
    blob = json.dumps({"kind": kind, "mesh": digest, "params": params, "version": FORMAT_VERSION},
                      sort_keys=True, default=float)
    return hashlib.sha256(blob.encode()).hexdigest()


def cached(kind: str, digest: str, params: dict, compute: Callable[[], dict]) -> tuple[dict, bool]:
    """The arrays of an entry, loaded if a valid file exists, else computed and stored.

    Returns (arrays, loaded): ``loaded`` tells whether they came from disk.
    """
    key = cache_key(kind, digest, params)
    folder = cache_dir()
    path = folder / f"{kind}-{key[:32]}.npz" if folder else None
    if path is None:
        return compute(), False
    arrays = _read(path, key) if path.exists() else None
    if arrays is not None:
        return arrays, True
    # One process computes an entry while the others that want it wait and then load it
    # (parallel test workers, or comparison workers, on a new object).
    with _lock(path):
        arrays = _read(path, key) if path.exists() else None
        if arrays is not None:
            return arrays, True
        arrays = compute()
        _write(path, key, arrays)
    return arrays, False


@contextmanager
def _lock(path: Path):
    """An exclusive lock on an entry while it is computed, or no lock where the folder cannot hold one."""
    from filelock import FileLock, Timeout

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(path) + ".lock", timeout=1800)
        lock.acquire()
    except (OSError, Timeout):
        lock = None  # computed unlocked; errors in the body then read as their own
    try:
        yield
    finally:
        if lock is not None:
            lock.release()


def _read(path: Path, key: str) -> dict | None:
    """The arrays of a cache file if it is whole and holds this key; None otherwise."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["__key__"]) != key:
                return None
            arrays = {k: z[k] for k in z.files if k != "__key__" and k != "__sha__"}
            if str(z["__sha__"]) != _checksum(arrays):
                return None
            return arrays
    except Exception:  # noqa: BLE001 - whatever a damaged file makes numpy or zipfile raise
        # A flipped bit in an array's header reaches numpy's header parser (tokenize and syntax
        # errors) or zipfile's flags ("encrypted", an unknown version): any of it means recompute.
        return None


_WARNED: set = set()  # cache folders already reported as unwritable, once per process


def _write(path: Path, key: str, arrays: dict) -> None:
    """Store atomically: a half-written file never takes the entry's name. A cache that cannot be
    written is reported once and skipped: it only costs the recomputation next time."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, __key__=np.array(key), __sha__=np.array(_checksum(arrays)), **arrays)
        os.replace(tmp, path)
    except OSError as e:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        if path.parent not in _WARNED:
            _WARNED.add(path.parent)
            print(f"regrasp-gym: the cache {path.parent} cannot be written ({e.strerror or e}); computing "
                  f"without it (set {ENV} to another folder, or to 'off')", file=sys.stderr)


def _checksum(arrays: dict) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()
