"""The shared 3D scene every browser shows: a versioned store of meshcat commands (pure, no rclpy).

The viewer node writes the scene (objects once, transforms at the update
rate); the web server reads it for each browser. Every entry carries the
sequence number of the change that last touched it, so a browser that has
seen changes up to ``seq`` gets exactly what changed since
(:meth:`SceneModel.changes_since`), coalesced: a slow browser gets fewer,
larger updates, never stale ones, and a browser opened late gets the whole
current scene (``changes_since(0)``).

Paths are meshcat paths (``/meshcat/robots/robot0/...``). Objects are stored
as the encoded meshcat ``set_object`` command (msgpack bytes, see
:mod:`anyteleop_web.meshcat_codec`); transforms as 16 floats in meshcat's
column-major order; properties as JSON-able values.

Thread-safe: one lock around every read and write.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np

#: decimals kept of a transform entry (1e-6 m, 1e-6 rad): an unchanged pose is
#: not re-sent, and the JSON stays short
TRANSFORM_DECIMALS = 6


def normalise_path(path: str) -> str:
    """``'meshcat//a/b/'`` -> ``'/meshcat/a/b'`` (what meshcat's split_path sees)."""
    parts = [p for p in str(path).split('/') if p]
    if not parts:
        raise ValueError(f'empty scene path {path!r}')
    return '/' + '/'.join(parts)


def _under(path: str, prefix: str) -> bool:
    return path == prefix or path.startswith(prefix + '/')


def matrix_to_meshcat(T: np.ndarray) -> tuple[float, ...]:
    """4x4 homogeneous matrix -> meshcat's 16 column-major floats (rounded)."""
    M = np.asarray(T, dtype=float)
    if M.shape != (4, 4):
        raise ValueError(f'transform must be 4x4, got shape {M.shape}')
    if not np.all(np.isfinite(M)):
        raise ValueError('transform has non-finite entries')
    return tuple(float(v) for v in np.round(M.T.reshape(16), TRANSFORM_DECIMALS))


@dataclass
class SceneDelta:
    """What changed after some sequence number, in the order a browser must apply it."""
    seq: int
    reset: bool = False                                   # drop everything under the root first
    deletes: list[str] = field(default_factory=list)      # paths (subtrees) to delete, oldest first
    objects: list[bytes] = field(default_factory=list)    # encoded set_object commands
    properties: list[tuple[str, str, Any]] = field(default_factory=list)
    transforms: list[tuple[str, tuple[float, ...]]] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return not (self.reset or self.deletes or self.objects or self.properties or self.transforms)

    def commands(self) -> list[dict]:
        """Deletes, properties and transforms as meshcat command dicts (objects excluded)."""
        cmds: list[dict] = [{'type': 'delete', 'path': p} for p in self.deletes]
        cmds += [{'type': 'set_property', 'path': p, 'property': k, 'value': v} for p, k, v in self.properties]
        cmds += [{'type': 'set_transform', 'path': p, 'matrix': list(m)} for p, m in self.transforms]
        return cmds


class SceneModel:
    """Versioned meshcat scene state shared by every browser session."""

    def __init__(self, root: str = '/meshcat', max_tombstones: int = 2000) -> None:
        self.root = normalise_path(root)
        self._lock = threading.Lock()
        self._seq = 0
        self._objects: dict[str, tuple[int, bytes]] = {}
        self._transforms: dict[str, tuple[int, tuple[float, ...]]] = {}
        self._properties: dict[tuple[str, str], tuple[int, Any]] = {}
        self._tombstones: list[tuple[int, str]] = []
        self._max_tombstones = max_tombstones
        self._horizon = 0   # deletes at or before this seq were forgotten

    # ------------------------------------------------------------------ writes
    def _bump(self) -> int:
        self._seq += 1
        return self._seq

    def _check(self, path: str) -> str:
        p = normalise_path(path)
        if not _under(p, self.root):
            raise ValueError(f'scene path {p!r} is outside the scene root {self.root!r}')
        return p

    def set_object(self, path: str, encoded: bytes) -> bool:
        """Store an encoded set_object command; returns False if it was already there unchanged."""
        p = self._check(path)
        with self._lock:
            old = self._objects.get(p)
            if old is not None and old[1] == encoded:
                return False
            self._objects[p] = (self._bump(), bytes(encoded))
            return True

    def set_transform(self, path: str, T: np.ndarray) -> bool:
        """Set a path's 4x4 transform; returns False if unchanged (to the stored precision)."""
        p = self._check(path)
        m = matrix_to_meshcat(T)
        with self._lock:
            old = self._transforms.get(p)
            if old is not None and old[1] == m:
                return False
            self._transforms[p] = (self._bump(), m)
            return True

    def set_transforms(self, items: Iterable[tuple[str, np.ndarray]]) -> int:
        """Several transforms under one lock (converted in one numpy pass); returns how many changed."""
        items = list(items)
        if not items:
            return 0
        paths = [self._check(p) for p, _ in items]
        M = np.asarray([T for _, T in items], dtype=float)
        if M.ndim != 3 or M.shape[1:] != (4, 4):
            raise ValueError(f'transforms must be 4x4, got shape {M.shape[1:]}')
        if not np.all(np.isfinite(M)):
            raise ValueError('transform has non-finite entries')
        rows = np.round(M.transpose(0, 2, 1).reshape(len(items), 16), TRANSFORM_DECIMALS).tolist()
        prepared = [(p, tuple(r)) for p, r in zip(paths, rows)]
        changed = 0
        with self._lock:
            for p, m in prepared:
                old = self._transforms.get(p)
                if old is None or old[1] != m:
                    self._transforms[p] = (self._bump(), m)
                    changed += 1
        return changed

    def set_property(self, path: str, key: str, value: Any) -> bool:
        p = self._check(path)
        with self._lock:
            old = self._properties.get((p, key))
            if old is not None and old[1] == value:
                return False
            self._properties[(p, key)] = (self._bump(), value)
            return True

    def delete(self, path: str) -> bool:
        """Delete a path and everything under it; returns False if nothing was there."""
        p = self._check(path)
        with self._lock:
            objs = [k for k in self._objects if _under(k, p)]
            tfs = [k for k in self._transforms if _under(k, p)]
            props = [k for k in self._properties if _under(k[0], p)]
            if not (objs or tfs or props):
                return False
            for k in objs:
                del self._objects[k]
            for k in tfs:
                del self._transforms[k]
            for k in props:
                del self._properties[k]
            self._tombstones.append((self._bump(), p))
            if len(self._tombstones) > self._max_tombstones:
                drop = len(self._tombstones) - self._max_tombstones
                self._horizon = self._tombstones[drop - 1][0]
                del self._tombstones[:drop]
            return True

    # ------------------------------------------------------------------ reads
    @property
    def seq(self) -> int:
        with self._lock:
            return self._seq

    def paths(self) -> dict[str, list[str]]:
        """The stored paths by kind (for debugging pages and tests)."""
        with self._lock:
            return {'objects': sorted(self._objects), 'transforms': sorted(self._transforms),
                    'properties': sorted(f'{p}:{k}' for p, k in self._properties)}

    def transform(self, path: str) -> np.ndarray | None:
        """The stored 4x4 transform of a path (None if unset)."""
        with self._lock:
            entry = self._transforms.get(normalise_path(path))
        if entry is None:
            return None
        return np.asarray(entry[1], dtype=float).reshape(4, 4).T

    def changes_since(self, seq: int) -> SceneDelta:
        """Everything a browser that has applied changes up to ``seq`` still needs.

        ``seq <= 0`` (a new browser) or a ``seq`` older than the forgotten
        deletes gives the full scene with ``reset=True``.
        """
        with self._lock:
            full = seq <= 0 or seq < self._horizon
            since = 0 if full else seq
            d = SceneDelta(seq=self._seq, reset=full)
            if not full:
                d.deletes = [p for s, p in self._tombstones if s > since]
            d.objects = [b for s, b in sorted(self._objects.values(), key=lambda e: e[0]) if s > since]
            d.properties = [(p, k, v) for (p, k), (s, v) in sorted(self._properties.items(), key=lambda e: e[1][0])
                            if s > since]
            d.transforms = [(p, m) for p, (s, m) in self._transforms.items() if s > since]
            return d
