"""Host-side helpers over the neighbour kernels: lists and cross-layer interpolation."""

from __future__ import annotations

import numpy as np
import warp as wp

from . import kernels_neighbors as kn
from .model import Model


def build_grid(model: Model, points: wp.array, radius: float | None = None) -> wp.HashGrid:
    """A HashGrid over ``points`` sized like the model's layer grids."""
    grid = wp.HashGrid(*model.grid_dims, device=model.device)
    grid.build(points, model.space.radius if radius is None else radius)
    return grid


def neighbor_lists(model: Model, src_x: wp.array, dst_x: wp.array, radius: float, capacity: int = 128):
    """(count, neighbours) of every destination point among the source points, as NumPy arrays."""
    grid = build_grid(model, src_x, radius)
    n = len(dst_x)
    count = wp.zeros(n, dtype=wp.int32, device=model.device)
    nb = wp.full((n, capacity), -1, dtype=wp.int32, device=model.device)
    wp.launch(kn.neighbor_list, dim=n, device=model.device,
              inputs=[model.space, model.plates, grid.id, src_x, dst_x, float(radius), capacity],
              outputs=[count, nb])
    return count.numpy(), nb.numpy()


def interpolate(model: Model, src_x: wp.array, src_volume, src_value, dst_points, h: float | None = None):
    """Shepard-normalised SPH interpolation of a source field at points; returns (value, shepard sum)."""
    dev = model.device
    h = model.h_factor * model.dx if h is None else h
    grid = build_grid(model, src_x, 2.0 * h)
    dst = wp.array(np.asarray(dst_points, np.float32).reshape(-1, 3), dtype=wp.vec3, device=dev)
    vol = wp.array(np.broadcast_to(np.asarray(src_volume, np.float32), (len(src_x),)).copy(), dtype=float,
                   device=dev)
    val = src_value if isinstance(src_value, wp.array) else wp.array(np.asarray(src_value, np.float32),
                                                                    dtype=float, device=dev)
    out = wp.zeros(len(dst), dtype=float, device=dev)
    sh = wp.zeros(len(dst), dtype=float, device=dev)
    wp.launch(kn.interpolate, dim=len(dst), device=dev,
              inputs=[model.space, model.plates, grid.id, src_x, vol, val, float(h), dst], outputs=[out, sh])
    s = sh.numpy()
    return np.where(s > 0, out.numpy() / np.where(s > 0, s, 1), np.nan), s
