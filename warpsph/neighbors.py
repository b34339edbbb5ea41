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
    wp.launch(kn.neighbor_list, dim=n, device=model.device, block_dim=model.block_dim,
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
    wp.launch(kn.interpolate, dim=len(dst), device=dev, block_dim=model.block_dim,
              inputs=[model.space, model.plates, grid.id, src_x, vol, val, float(h), dst], outputs=[out, sh])
    s = sh.numpy()
    return np.where(s > 0, out.numpy() / np.where(s > 0, s, 1), np.nan), s


# sizeof(wp::HashGrid_t<float>) in warp/native/hashgrid.h (warp 1.19-1.20): five pointers, seven
# int32 (dims, num_points, max_points, max_keys, has_groups), the context pointer, two float32.
_DESCRIPTOR_BYTES = 88
_DIMS_OFFSET, _COUNT_OFFSET, _WIDTH_OFFSET = 40, 52, 80


def descriptor_layout_ok(raw: bytes, dims, count: int, radius: float) -> bool:
    """Whether the bytes of a HashGrid descriptor hold ``dims``, ``count`` and the cell width
    ``radius`` at the offsets GridDescriptorGuard assumes (the same struct on host and device)."""
    if len(raw) < _DESCRIPTOR_BYTES:
        return False
    width = float(np.frombuffer(raw, np.float32, 1, _WIDTH_OFFSET)[0])
    return (np.frombuffer(raw, np.int32, 3, _DIMS_OFFSET).tolist() == list(dims)
            and int(np.frombuffer(raw, np.int32, 1, _COUNT_OFFSET)[0]) == count
            and abs(width - radius) <= 1e-6 * radius)


class GridDescriptorGuard:
    """Keeps a CUDA ``wp.HashGrid``'s device descriptor right inside a captured graph.

    ``HashGrid.build`` on CUDA ends with a host-to-device copy of the grid's descriptor
    (array pointers, dims, point count, cell width) from one *static* host variable shared
    by every float32 grid (warp/native/hashgrid.cpp, ``hash_grid_update_device_impl``). A
    captured graph reads that variable when it is replayed, so with two grids built in one
    graph (water and soil), or any grid built on the host between replays, each replayed
    build writes the *last* grid's descriptor into its own: the water's queries then walked
    the soil's cells (benchmarks/NOTES.md, "captured coupled step is wrong").

    With a fixed point count and cell width the descriptor does not change from one build to
    the next, so it is saved once after a direct build (:meth:`save`) and copied back from
    device memory after every build (:meth:`restore`, an 88-byte device copy that a graph
    records correctly). :meth:`save` checks the layout it assumes (dims, point count, cell
    width at their offsets) and returns False if it does not match the installed warp.
    """

    def __init__(self, grid: wp.HashGrid, device):
        self.grid = grid
        self.device = device
        self._view = None
        self._saved = None

    def save(self, dims, count: int, radius: float) -> bool:
        """After a direct build: keep the descriptor (True) if its layout is the one assumed."""
        if not wp.get_device(self.device).is_cuda:
            return False
        if getattr(self.grid.dtype, "__name__", "") != "float32":  # the layout below is the float32 grid's
            self._view = self._saved = None
            return False
        view = wp.array(ptr=self.grid.id, dtype=wp.uint8, shape=(_DESCRIPTOR_BYTES,), device=self.device,
                        copy=False)
        if not descriptor_layout_ok(view.numpy().tobytes(), dims, count, radius):
            self._view = self._saved = None
            return False
        self._view = view
        self._saved = wp.empty(_DESCRIPTOR_BYTES, dtype=wp.uint8, device=self.device)
        wp.copy(self._saved, view)
        return True

    def restore(self):
        """Write the saved descriptor back (no-op until :meth:`save` succeeded)."""
        if self._saved is not None:
            wp.copy(self._view, self._saved)
