"""Naive surface nets: a watertight triangle mesh of the zero level set of a sampled field (numpy).

One vertex per grid cell the surface crosses (the mean of the cell's edge
crossings), one quad per grid edge with a sign change, joining the four cells
around that edge. Triangles are oriented so that their normals point to the
positive (outside) side of the field.
"""
from __future__ import annotations

import numpy as np

# the 8 corners of a cell and its 12 edges (pairs of corner numbers)
_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8)
          if np.abs(_CORNERS[a] - _CORNERS[b]).sum() == 1]


def surface_nets(values: np.ndarray, axes) -> tuple[np.ndarray, np.ndarray]:
    """Mesh the surface ``values == 0`` of a field sampled on a rectilinear grid.

    ``values[i, j, k]`` is the field at ``(axes[0][i], axes[1][j], axes[2][k])``
    (each axis strictly increasing, spacing may vary); negative is inside.
    Returns ``(vertices (V, 3), triangles (T, 3) int32)``. The field must be
    positive on the grid's boundary (the surface closed inside it).
    """
    f = np.asarray(values, dtype=np.float64)
    if f.ndim != 3 or min(f.shape) < 2:
        raise ValueError(f'need a 3-D grid of at least 2 samples per axis, got shape {f.shape}')
    axes = [np.asarray(a, dtype=np.float64) for a in axes]
    if [len(a) for a in axes] != list(f.shape) or any(np.any(np.diff(a) <= 0) for a in axes):
        raise ValueError('axes must be increasing and match the grid shape')
    inside = f < 0
    n = np.array(f.shape)
    # --- active cells: corners not all on one side
    corner_inside = [inside[c[0]:n[0] - 1 + c[0], c[1]:n[1] - 1 + c[1], c[2]:n[2] - 1 + c[2]] for c in _CORNERS]
    any_in = np.logical_or.reduce(corner_inside)
    all_in = np.logical_and.reduce(corner_inside)
    active = any_in & ~all_in
    cells = np.argwhere(active)
    cell_vertex = -np.ones(active.shape, dtype=np.int64)
    cell_vertex[tuple(cells.T)] = np.arange(len(cells))
    # --- vertex of each active cell: mean of its edge crossings
    acc = np.zeros((len(cells), 3))
    cnt = np.zeros(len(cells))
    for a, b in _EDGES:
        ia = cells + _CORNERS[a]
        ib = cells + _CORNERS[b]
        fa = f[tuple(ia.T)]
        fb = f[tuple(ib.T)]
        cross = (fa < 0) != (fb < 0)
        t = np.where(cross, fa / np.where(cross, fa - fb, 1.0), 0.0)
        p = ia + t[:, None] * (ib - ia)
        acc += np.where(cross[:, None], p, 0.0)
        cnt += cross
    idx = acc / np.maximum(cnt, 1)[:, None]   # fractional grid indices -> coordinates (piecewise linear)
    verts = np.column_stack([np.interp(idx[:, i], np.arange(len(axes[i])), axes[i]) for i in range(3)])
    # --- one quad per grid edge with a sign change (interior edges only)
    quads = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[axis] = slice(0, n[axis] - 1)
        sl1[axis] = slice(1, n[axis])
        a_in = inside[tuple(sl0)]
        b_in = inside[tuple(sl1)]
        edges = np.argwhere(a_in != b_in)
        # the edge needs the cells at offsets (0,0), (-1,0), (-1,-1), (0,-1) in (u, v)
        ok = (edges[:, u] >= 1) & (edges[:, v] >= 1) & (edges[:, u] < n[u] - 1) & (edges[:, v] < n[v] - 1)
        edges = edges[ok]
        keep = a_in[tuple(edges.T)]  # inside -> outside along +axis: the normal must point along +axis
        if axis == 1:  # (u, v) = (x, z) is a left-handed pair around y
            keep = ~keep
        ring = []
        for du, dv in ((0, 0), (-1, 0), (-1, -1), (0, -1)):
            c = edges.copy()
            c[:, u] += du
            c[:, v] += dv
            ring.append(cell_vertex[tuple(c.T)])
        q = np.stack(ring, axis=1)
        # the ring is counter-clockwise in (u, v), i.e. around u x v
        q = np.where(keep[:, None], q, q[:, ::-1])
        quads.append(q)
    q = np.concatenate(quads)
    if np.any(q < 0):
        raise RuntimeError('surface nets: a quad references an inactive cell (surface touches the grid boundary?)')
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).astype(np.int32)
    return verts, tris
