"""ModelBuilder: host-side, mutable; collects layers, particles and walls, then
``finalize()`` uploads them to a device as a :class:`~warpsph.model.Model`."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import warp as wp

from . import geometry
from .config import MaterialSoil, MaterialWater, Scene, check_kernel
from .kernels_space import Plates, Space
from .model import PHASE_AIR, PHASE_SOIL, PHASE_WATER, LayerModel, Model, WallModel
from .params import ConfigError
from .smoothing import SUPPORT, kernel_index, kernel_norm

VARIABLE_H_LIMIT = 1.05
"""With variable h, h is capped at this multiple of h0 so the grid radius stays valid."""


def tait_density_np(p, material: MaterialWater):
    """Inverse Tait equation: rho = rho0 (p/B + 1)^(1/gamma), B = rho0 c0^2/gamma."""
    b = material.density * material.sound_speed**2 / material.gamma
    return material.density * np.power(np.maximum(np.asarray(p) / b + 1.0, 1e-6), 1.0 / material.gamma)


class ModelBuilder:
    """Collects the pieces of a model.

    Args:
        dim: 2 or 3. Positions are 3-vectors; in 2-D z = 0.
        dx: particle spacing [m]; particles of every layer sit on one lattice.
        domain_lo, domain_hi: the region particles may occupy [m].
        h_factor: h = h_factor * dx.
        gravity: body force per unit mass [m/s^2].
        periodic: periodic flag per axis.
        variable_h: whether the solver updates h from mass and density.
        kernel: smoothing function, one of ``smoothing.KERNELS`` (the cubic B-spline
            of the paper, or Wendland C2, which has no pairing instability).
    """

    def __init__(self, dim, dx, domain_lo, domain_hi, h_factor=1.3, gravity=(0.0, -9.81),
                 periodic=None, variable_h=False, kernel="cubic"):
        if dim not in (2, 3):
            raise ConfigError(f"dim = {dim}: must be 2 or 3")
        check_kernel(kernel, h_factor)
        self.kernel = kernel
        self.dim = dim
        self.dx = float(dx)
        self.h_factor = float(h_factor)
        self.variable_h = bool(variable_h)
        self.domain_lo = self._vec(domain_lo)
        self.domain_hi = self._vec(domain_hi)
        self.gravity = self._vec(gravity)
        per = list(periodic or [False] * dim) + [False] * (3 - dim)
        self.periodic = tuple(bool(p) for p in per[:3])
        self._layers: dict[str, dict] = {}
        self._walls: list[geometry.WallParticles] = []
        self._wall_seen: list[tuple | None] = []  # per entry of _walls: layer names that see it (None = all)
        self._plates: list[geometry.Plate] = []
        self._plate_seen: list[tuple | None] = []
        self._guards: list[geometry.Plate] = []  # wall faces no drift may cross
        self._guard_seen: list[tuple | None] = []

    def _vec(self, v) -> np.ndarray:
        out = np.zeros(3)
        out[: len(v)] = v
        return out

    @property
    def smoothing_length(self) -> float:
        return self.h_factor * self.dx

    @property
    def default_wall_layers(self) -> int:
        """Ghost layers covering the support 2h from a particle dx/2 in front of the face."""
        return int(math.ceil(SUPPORT * self.h_factor))

    # ---- layers and particles -------------------------------------------------

    def add_water(self, material: MaterialWater, name: str = "water"):
        """Add a water layer with this material."""
        self._layers[name] = dict(phase=PHASE_WATER, material=material, x=[], v=[], rho=[])

    def add_air(self, material, name: str = "air"):
        """Add an air layer with this material (a MaterialAir)."""
        self._layers[name] = dict(phase=PHASE_AIR, material=material, x=[], v=[], rho=[])

    def add_soil(self, material: MaterialSoil, name: str = "soil"):
        """Add a soil layer with this material (particle density: material.particle_density)."""
        self._layers[name] = dict(phase=PHASE_SOIL, material=material, x=[], v=[], rho=[], sigma=[], geo=[])

    def add_particles(self, layer: str, position, velocity=None, density=None, stress=None):
        """Add particles (N, dim or 3) with optional velocity, density and (soil) stress (N, 3, 3)."""
        lay = self._layers[layer]
        if lay["phase"] == PHASE_SOIL:
            lay["sigma"].append(np.zeros((len(position), 3, 3)) if stress is None else np.asarray(stress, float))
            lay["geo"].append(np.zeros(len(position), bool))
        pos = np.zeros((len(position), 3))
        pos[:, : np.shape(position)[1]] = position
        vel = np.zeros_like(pos)
        if velocity is not None:
            vel[:, : np.shape(velocity)[-1]] = velocity
        rho0 = lay["material"].particle_density if lay["phase"] == PHASE_SOIL else lay["material"].density
        rho = np.full(len(pos), rho0) if density is None else np.asarray(density, float)
        lay["x"].append(pos)
        lay["v"].append(vel)
        lay["rho"].append(rho)

    def _lattice_keys(self, pos) -> np.ndarray:
        """One integer per lattice point (i + 1/2) dx of ``pos`` (N x 3)."""
        idx = np.round(pos[:, : self.dim] / self.dx - 0.5).astype(np.int64) + 2**20
        return idx @ (np.int64(2) ** (21 * np.arange(self.dim, dtype=np.int64)))

    def particle_count(self, layer: str) -> int:
        """Particles added to ``layer`` so far."""
        return int(sum(len(x) for x in self._layers[layer]["x"]))

    def _inside(self, x, lo, hi, shape: str = "box"):
        """Points of x (N x 3) inside the box [lo, hi) or, shape = "ellipse", inside the ellipse inscribed in it."""
        if shape not in ("box", "ellipse"):
            raise ValueError(f"shape = {shape!r}: must be 'box' or 'ellipse'")
        d = self.dim
        lo, hi = np.asarray(lo, float)[:d], np.asarray(hi, float)[:d]
        if shape == "ellipse":
            u = (x[:, :d] - 0.5 * (lo + hi)) / (0.5 * (hi - lo))
            return np.sum(u * u, axis=1) < 1.0
        return np.all((x[:, :d] >= lo) & (x[:, :d] < hi), axis=1)

    def carve(self, layer: str, lo, hi, shape: str = "box"):
        """Remove the particles of every fluid layer but ``layer`` inside the box [lo, hi) (or the
        ellipse inscribed in it)."""
        for name, lay in self._layers.items():
            if name == layer or lay["phase"] == PHASE_SOIL:
                continue
            for k, x in enumerate(lay["x"]):
                out = ~self._inside(x, lo, hi, shape)
                lay["x"][k], lay["v"][k], lay["rho"][k] = x[out], lay["v"][k][out], lay["rho"][k][out]
            if "lattice_keys" in lay:  # the carved points may be filled again by a later block of the layer
                lay["lattice_keys"] = self._lattice_keys(np.concatenate(lay["x"]))

    def add_block(self, layer: str, lo, hi, velocity=None, pressure: str = "hydrostatic", k0: float = 0.0,
                  top_pressure: float = 0.0, shape: str = "box"):
        """Fill the box [lo, hi] (shape = "ellipse": the ellipse inscribed in it) with lattice particles.

        ``pressure = "hydrostatic"``, water: p = rho0 g.(x - s), s the block corner
        highest against gravity (the block top is a free surface), density from the
        inverse Tait equation. Soil: the geostatic stress sigma_v = -rho g.(x - s)
        along gravity and sigma_h = K0 sigma_v across it (K0 = ``k0``, or the
        elastic nu/(1 - nu) when 0), tension-positive. In a model with a water
        layer the soil is saturated and this is the effective stress of the
        buoyant weight, rho -> rho - (1 - n) rho_w. Fluids (water, air): ``top_pressure``
        [Pa] is the gauge pressure at the block top (e.g. an air pocket under water). For
        shape = "ellipse" the top is still the box's highest corner: the ellipse's top when
        gravity lies along an axis.
        """
        lay = self._layers[layer]
        mat = lay["material"]
        pos = geometry.lattice(lo, hi, self.dx, self.dim)
        if shape != "box":
            pos = pos[self._inside(pos, lo, hi, shape)]
        # a lattice point on a face two blocks of the layer share belongs to the first of them
        # (the lattice box is closed): the layer's blocks tile space without doubled particles
        keys = self._lattice_keys(pos)
        fresh = ~np.isin(keys, lay.get("lattice_keys", keys[:0]))
        pos = pos[fresh]
        lay["lattice_keys"] = np.concatenate([lay.get("lattice_keys", keys[:0]), keys[fresh]])
        vel = None if velocity is None else np.repeat(np.asarray(velocity, float)[None], len(pos), 0)
        depth_load = None
        if pressure == "hydrostatic" and np.any(self.gravity):
            corners = np.array(np.meshgrid(*[[lo[k], hi[k]] for k in range(self.dim)], indexing="ij"))
            corners = corners.reshape(self.dim, -1).T
            c3 = np.zeros((len(corners), 3))
            c3[:, : self.dim] = corners
            top = c3[np.argmax(-(c3 @ self.gravity))]
            depth_load = (pos - top) @ self.gravity  # g.(x - s) = |g| depth >= 0
        if lay["phase"] == PHASE_SOIL:
            sigma = np.zeros((len(pos), 3, 3))
            if depth_load is not None:
                sv = -mat.particle_density * depth_load  # vertical stress along gravity (compression < 0)
                kk = k0 if k0 > 0.0 else mat.poisson_ratio / (1.0 - mat.poisson_ratio)
                gdir = self.gravity / np.linalg.norm(self.gravity)
                proj = np.outer(gdir, gdir)
                eye = np.eye(3)
                sigma = sv[:, None, None] * (proj + kk * (eye - proj))[None]
            self.add_particles(layer, pos, vel, None, sigma)
            lay["geo"][-1][:] = depth_load is not None  # scaled to the buoyant weight if the scene has water
            return
        if depth_load is not None:
            rho = tait_density_np(top_pressure + mat.density * depth_load, mat)
        else:
            rho = tait_density_np(np.full(len(pos), float(top_pressure)), mat)
        self.add_particles(layer, pos, vel, rho)

    # ---- walls -----------------------------------------------------------------

    def _wall(self, pos, normal, slip, velocity, side=None, mirror=None, seen_by=None, free=None):
        """``free``: per-ghost mask of free-slip ghosts overriding ``slip`` (box sides)."""
        self._wall_seen.append(None if seen_by is None else tuple(seen_by))
        m = len(pos)
        v = np.zeros((m, 3))
        if velocity is not None:
            v[:, : len(velocity)] = velocity
        slip_flag = np.full(m, 0 if slip == "no-slip" else 1, np.int32)
        if free is not None:
            slip_flag[free] = 1
        self._walls.append(geometry.WallParticles(
            position=pos, normal=normal,
            side=np.full(m, -1, np.int32) if side is None else side.astype(np.int32),
            slip=slip_flag, velocity=v,
            mirror=geometry.plane_mirror(normal) if mirror is None else mirror))

    def _add_guards(self, faces, seen_by):
        self._guards += faces
        self._guard_seen += [None if seen_by is None else tuple(seen_by)] * len(faces)

    def add_wall_box(self, lo, hi, open_sides=(), slip="no-slip", velocity=None, layers=0, seen_by=None,
                     free_slip=()):
        """Ghost walls around the box [lo, hi] except ``open_sides`` and periodic axes.

        ``seen_by``: names of the layers the wall acts on (None = all), e.g. ("soil",)
        for a screen that holds the soil and lets the water through. ``free_slip``: sides
        ("x-", ...) that are free-slip whatever ``slip`` says; a corner ghost (beyond two
        faces) is free-slip only if both its sides are."""
        pos, normal = geometry.box_wall(lo, hi, self.dx, self.dim, layers or self.default_wall_layers,
                                        tuple(open_sides), self.periodic)
        free = None
        if free_slip:
            free = np.ones(len(pos), bool)
            for k in range(self.dim):
                for end, beyond in (("-", pos[:, k] < lo[k]), ("+", pos[:, k] > hi[k])):
                    if f"{'xyz'[k]}{end}" not in free_slip:
                        free &= ~beyond
        self._wall(pos, normal, slip, velocity, mirror=geometry.box_mirror(pos, lo, hi, self.dim), seen_by=seen_by,
                   free=free)
        self._add_guards(geometry.box_faces(lo, hi, self.dim, tuple(open_sides), self.periodic, margin=self.dx),
                         seen_by)

    def add_wall_polyline(self, points, fluid_side="left", slip="no-slip", velocity=None, layers=0, seen_by=None):
        """2-D ghost wall behind a polyline, the fluid on ``fluid_side``."""
        pos, normal = geometry.polyline_wall(points, self.dx, layers or self.default_wall_layers, fluid_side)
        self._wall(pos, normal, slip, velocity, seen_by=seen_by)
        self._add_guards([geometry.Plate.from_segment(a, b, 0.0, 2) for a, b in zip(points[:-1], points[1:])],
                         seen_by)

    def add_wall_plate(self, p0, p1, thickness, slip="no-slip", velocity=None, layers=0, seen_by=None,
                       width=None):
        """A thin internal wall (sheet pile) along p0 -> p1; each side sees only its own ghosts.
        With ``seen_by`` (e.g. ("soil",)) it is a screen: other layers pass through it.
        ``width`` (3-D): the z-range [z0, z1] it spans (default the domain's)."""
        z0, z1 = (self.domain_lo[2], self.domain_hi[2]) if width is None else width
        plate = geometry.Plate.from_segment(p0, p1, thickness, self.dim, z0, z1)
        k = len(self._plates)
        self._plates.append(plate)
        self._plate_seen.append(None if seen_by is None else tuple(seen_by))
        caps = []
        if self.dim == 2 and thickness > 0.0:  # the end faces: nothing may enter the plate through its tip
            half = 0.5 * thickness * plate.normal[:2]
            for end in (np.asarray(p0, float)[:2], np.asarray(p1, float)[:2]):
                caps.append(geometry.Plate.from_segment(end - half, end + half, 0.0, 2))
        elif thickness > 0.0:  # 3-D: the tip, the far end and the two side edges
            caps = plate.end_faces()
        self._add_guards([plate] + caps, seen_by)
        beyond = (0.0, 0.0)
        if self.dim == 3 and not self.periodic[2] and seen_by is None:  # into the box's z-walls it meets
            # (a screen seen by some layers keeps the box's ordinary ghosts there: _side_box_ghosts)
            deep = (layers or self.default_wall_layers) * self.dx
            tol = 1e-9 * float(self.domain_hi[2] - self.domain_lo[2])
            beyond = (deep if z0 <= self.domain_lo[2] + tol else 0.0, deep if z1 >= self.domain_hi[2] - tol else 0.0)
        for pos, normal, tag in plate.ghosts(self.dx, self.dim, layers or self.default_wall_layers, k, beyond):
            self._wall(pos, normal, slip, velocity, side=tag, seen_by=seen_by)

    # ---- finalize -------------------------------------------------------------

    def _drop_overlaps(self, x: np.ndarray, walls: geometry.WallParticles, seen: np.ndarray, layer: str
                       ) -> np.ndarray:
        """Mask of particles kept: not on an ordinary ghost site, not inside a plate (of the
        walls this layer sees)."""
        keep = np.ones(len(x), bool)
        for plate, by in zip(self._plates, self._plate_seen):
            if by is None or layer in by:
                keep &= ~plate.solid(x, self.dim)
        mine = np.array([by is None or layer in by for by in seen], bool) if len(seen) else np.zeros(0, bool)
        ordinary = walls.position[(walls.side < 0) & mine] if len(walls) else walls.position
        if len(ordinary) and len(x):
            from scipy.spatial import cKDTree  # noqa: PLC0415  (build-time only)

            d, _ = cKDTree(ordinary).query(x, k=1, distance_upper_bound=0.49 * self.dx)
            keep &= ~np.isfinite(d)  # no ordinary ghost within 0.49 dx (inf = none found)
        return keep

    def finalize(self, device=None) -> Model:
        """Upload everything to ``device`` and return the Model."""
        device = str(wp.get_device(device))
        for name in {n for seen in self._wall_seen + self._plate_seen if seen for n in seen}:
            if name not in self._layers:
                raise ConfigError(f"wall seen_by = {name!r}: no such layer (layers: {', '.join(self._layers)})")
        self._order_plates()
        walls = geometry.WallParticles.concat(self._walls)
        wall_seen = [seen for w, seen in zip(self._walls, self._wall_seen) for _ in range(len(w))]
        h0 = self.smoothing_length
        radius = SUPPORT * h0 * (VARIABLE_H_LIMIT if self.variable_h else 1.0)
        if self.dim == 3:
            walls, wall_seen = self._side_box_ghosts(walls, wall_seen, radius)
        layers = {}
        with_soil = any(lay["phase"] == PHASE_SOIL and lay["x"] for lay in self._layers.values())
        with_air = any(lay["phase"] == PHASE_AIR and lay["x"] for lay in self._layers.values())
        for name, lay in self._layers.items():
            if not lay["x"]:
                continue
            x = np.concatenate(lay["x"])
            v = np.concatenate(lay["v"])
            rho = np.concatenate(lay["rho"])
            keep = self._drop_overlaps(x, walls, wall_seen, name)
            mat = lay["material"]
            if isinstance(mat, MaterialWater):  # the 'auto' seepage forms: chosen by whether soil is present
                mat = mat.resolved(with_soil, with_air)
            soil = lay["phase"] == PHASE_SOIL
            rho0 = mat.particle_density if soil else mat.density
            sigma = None
            if soil:
                sigma = np.concatenate(lay["sigma"])
                waters = [w for w in self._layers.values() if w["phase"] == PHASE_WATER]
                if waters:  # saturated: the geostatic start carries the buoyant weight only
                    geo = np.concatenate(lay["geo"])
                    sigma[geo] *= mat.buoyant_fraction(waters[0]["material"].density)
                sigma = sigma[keep]
            layers[name] = LayerModel(
                name=name, phase=lay["phase"], count=int(keep.sum()),
                particle_mass=rho0 * self.dx**self.dim, smoothing_length=h0, material=mat,
                initial_position=x[keep], initial_velocity=v[keep], initial_density=rho[keep],
                initial_stress=sigma, start_mass=with_soil and lay["phase"] == PHASE_AIR)
        if not layers:
            raise ConfigError("the model has no particles")

        space = Space()
        space.dim = self.dim
        space.kind = kernel_index(self.kernel)
        space.norm = kernel_norm(self.kernel, self.dim)
        space.radius = radius
        space.lo = wp.vec3(*self.domain_lo)
        space.length = wp.vec3(*(self.domain_hi - self.domain_lo))
        space.periodic = wp.vec3i(*[int(p) for p in self.periodic])
        space.image_count = 3 ** sum(self.periodic)

        struct_plates = _through_periodic(self._plates, self.domain_lo, self.domain_hi, self.periodic)
        struct_guards = _through_periodic(self._guards, self.domain_lo, self.domain_hi, self.periodic)
        plates = _plates_struct(struct_plates, self.dim, device)
        guards = _plates_struct(struct_guards, self.dim, device)
        n_open = sum(seen is None for seen in self._plate_seen)  # plates every layer sees come first

        # Grid: cells of the search radius covering the domain plus wall layers, no aliasing
        margin = (self.default_wall_layers + 2) * self.dx + radius
        extent = self.domain_hi - self.domain_lo + 2 * margin
        dims = [max(1, int(math.ceil(extent[k] / radius)) + 1) for k in range(3)]
        if self.dim == 2:
            dims[2] = 1
        mask_origin = self.domain_lo - margin
        if self.dim == 2:
            mask_origin[2] = -0.5 * radius  # z = 0 falls in the single layer of cells
        make = lambda sel: _wall_model(walls, sel, self.dx**self.dim, dims, radius, mask_origin, extent, self.dim,
                                       device)
        wm = make(np.ones(len(walls), bool))
        layer_walls, layer_plates, layer_guards = {}, {}, {}
        for name in layers:
            sees = lambda seen: seen is None or name in seen
            sel = np.array([sees(seen) for seen in wall_seen], bool)
            if not sel.all():
                layer_walls[name] = make(sel)
            if n_open < len(self._plates) and not all(sees(seen) for seen in self._plate_seen):
                layer_plates[name] = _plates_struct(struct_plates, self.dim, device)
                layer_plates[name].count = n_open + sum(sees(seen) for seen in self._plate_seen[n_open:])
            gsel = [sees(seen) for seen in self._guard_seen]
            if not all(gsel):
                layer_guards[name] = _plates_struct([g for g, ok in zip(struct_guards, gsel) if ok], self.dim, device)
        return Model(device=device, dim=self.dim, dx=self.dx, h_factor=self.h_factor, kernel=self.kernel,
                     gravity=self.gravity,
                     domain_lo=self.domain_lo, domain_hi=self.domain_hi, periodic=self.periodic, space=space,
                     plates=plates, plate_count=len(self._plates), guards=guards, walls=wm, layers=layers,
                     grid_dims=tuple(dims), layer_walls=layer_walls, layer_plates=layer_plates,
                     layer_guards=layer_guards)

    def _side_box_ghosts(self, walls, wall_seen, radius: float):
        """3-D, where a plate (seen by every layer) meets a box z-face: the face's ghosts within
        ``radius`` of the plate's mid-plane, over the plate's height, become ghosts of the side
        they lie on (tag 2k + s), and those inside the plate's thickness are dropped (the plate's
        own ghosts, carried into the wall by ``Plate.ghosts(beyond=...)``, fill it for each side).
        Each side then sees a full support of its own ghosts in the corner. As ordinary ghosts
        they served both sides across the pile (benchmarks/RESULTS.md, session 19). Returns the
        walls and their seen_by list with the dropped ghosts removed."""
        lo, hi = self.domain_lo, self.domain_hi
        tol = 1e-9 * float(np.max(hi - lo))
        z = walls.position[:, 2]
        behind_z = (z < lo[2] - tol) | (z > hi[2] + tol)
        keep = np.ones(len(walls), bool)
        for k, (p, seen) in enumerate(zip(self._plates, self._plate_seen)):
            if seen is not None or self.periodic[2]:
                continue
            z0, z1 = p.p0[2], p.p0[2] + p.v[2]
            s, a, _ = p.coords(walls.position)
            band = max(radius, self.default_wall_layers * self.dx, p.thickness) + 0.5 * p.thickness  # the plate's ghosts' reach
            near = (walls.side < 0) & (np.abs(s) < band) & (a >= 0.0) & (a <= 1.0)
            near &= ((z < lo[2] - tol) & (z0 <= lo[2] + tol)) | ((z > hi[2] + tol) & (z1 >= hi[2] - tol))
            near &= behind_z
            walls.side[near] = 2 * k + (s[near] < 0.0).astype(np.int32)
            keep &= ~(near & (np.abs(s) < 0.5 * p.thickness - 1e-6 * self.dx))
        if keep.all():
            return walls, wall_seen
        cut = geometry.WallParticles(*[getattr(walls, f)[keep] for f in
                                       ("position", "normal", "side", "slip", "velocity", "mirror")])
        return cut, [sn for sn, ok in zip(wall_seen, keep) if ok]

    def _order_plates(self):
        """Put the plates every layer sees first (a layer's Plates struct is then a prefix:
        plates.count cuts off the ones it does not see) and renumber the ghosts' side tags."""
        order = sorted(range(len(self._plates)), key=lambda k: self._plate_seen[k] is not None)
        if order == list(range(len(order))):
            return
        new = {old: i for i, old in enumerate(order)}
        self._plates = [self._plates[k] for k in order]
        self._plate_seen = [self._plate_seen[k] for k in order]
        for w in self._walls:
            tag = w.side
            plate = tag >= 0
            w.side = np.where(plate, 2 * np.vectorize(lambda k: new[int(k)])(np.maximum(tag, 0) // 2) + tag % 2, tag
                              ).astype(np.int32)


def _wall_model(walls, sel, volume, dims, radius, mask_origin, extent, dim, device) -> WallModel:
    """The wall particles selected by ``sel`` on the device, with their grid and near-wall mask."""
    vec = lambda a: wp.array(np.asarray(a, np.float32).reshape(-1, 3), dtype=wp.vec3, device=device)
    pos = walls.position[sel]
    wall_pos = vec(pos)
    grid = None
    if len(pos):
        grid = wp.HashGrid(*dims, device=device)
        grid.build(wall_pos, radius)
    origin, ndims, mask = _near_wall_mask(pos, mask_origin, extent, radius, dim)
    return WallModel(count=len(pos), volume=volume, position=wall_pos, normal=vec(walls.normal[sel]),
                     mirror=wp.array(walls.mirror[sel].astype(np.float32), dtype=wp.mat33, device=device),
                     side=wp.array(walls.side[sel], dtype=wp.int32, device=device),
                     slip=wp.array(walls.slip[sel], dtype=wp.int32, device=device),
                     velocity=vec(walls.velocity[sel]), grid=grid,
                     near=wp.array(mask, dtype=wp.uint8, device=device), near_origin=tuple(origin),
                     near_dims=tuple(ndims), near_cell=radius)


def _near_wall_mask(wall_pos: np.ndarray, origin: np.ndarray, extent: np.ndarray, cell: float, dim: int):
    """Coarse cells (width = search radius) that hold a wall particle or touch one that does.

    A query point in an unmarked cell has no wall particle within one radius
    (any such particle lies in the point's cell or a neighbouring one).
    Returns (origin, dims, flat uint8 mask in x-fastest order).
    """
    dims = np.maximum(1, np.ceil(extent / cell).astype(int) + 1)
    if dim == 2:
        dims[2] = 1
    mask = np.zeros(dims[::-1], np.uint8)  # (z, y, x)
    if len(wall_pos):
        idx = np.floor((wall_pos - origin) / cell).astype(int)
        idx = idx[np.all((idx >= 0) & (idx < dims), axis=1)]
        mask[idx[:, 2], idx[:, 1], idx[:, 0]] = 1
        from scipy.ndimage import binary_dilation  # noqa: PLC0415  (build-time only)

        struct = np.ones((1 if dim == 2 else 3, 3, 3), bool)
        mask = binary_dilation(mask, structure=struct).astype(np.uint8)
        # walls outside the mask's box are caught by walls_near's "outside: True"
    return origin, dims, mask.ravel()


def _through_periodic(plates: list, lo, hi, periodic) -> list:
    """Copies of the plates for the kernels' pair and crossing tests, each that spans a periodic
    axis from face to face (its in-plane v along that axis, from lo to hi) stretched to three
    periods. A neighbour loop shifts the query point by one period for a pair across the
    boundary, so the pair's segment meets the plate's plane just outside [lo, hi]: with the
    plate's own extent such pairs passed through it (a leak within 2h of the boundary; the
    full-width sheet-pile slab periodic along z, benchmarks/RESULTS.md session 20). The ghosts
    are made from the plates themselves (geometry.Plate.ghosts). Only v is checked: a plate whose u
    spans a periodic axis, or which reaches one periodic face only, is not stretched (no scene has one)."""
    out = []
    for pl in plates:
        for k in range(3):
            L = hi[k] - lo[k]
            if (periodic[k] and abs(abs(pl.v[k]) - L) < 1e-9 * max(L, 1.0)
                    and np.linalg.norm(np.delete(pl.v, k)) < 1e-12 * max(L, 1.0)
                    and abs(min(pl.p0[k], pl.p0[k] + pl.v[k]) - lo[k]) < 1e-9 * max(L, 1.0)):
                shift = np.zeros(3)
                shift[k] = L
                pl = dataclasses.replace(pl, p0=pl.p0 - np.sign(pl.v[k]) * shift, v=3.0 * pl.v)
        out.append(pl)
    return out


def _plates_struct(plates: list, dim: int, device) -> Plates:
    """Upload parallelograms (plates or wall faces) as a Plates struct."""
    out = Plates()
    arr = lambda attr: wp.array(np.array([getattr(p, attr) for p in plates]).reshape(-1, 3), dtype=wp.vec3,
                                device=device)
    out.p0, out.u, out.v, out.normal = arr("p0"), arr("u"), arr("v"), arr("normal")
    out.half = wp.array(np.array([0.5 * float(getattr(p, "thickness", 0.0)) for p in plates], np.float32),
                        dtype=float, device=device)
    out.count = len(plates)
    out.planar = int(dim == 2)
    return out


def builder_from_scene(scene: Scene) -> ModelBuilder:
    """A ModelBuilder holding every layer, block and wall of a scene."""
    s = scene.solver
    b = ModelBuilder(scene.dim, s.dx, scene.domain.lo, scene.domain.hi, s.h_factor, s.gravity,
                     scene.domain.periodic, s.variable_h, s.kernel)
    if scene.water is not None:
        b.add_water(scene.water)
    if scene.soil is not None:
        b.add_soil(scene.soil)
    if scene.air is not None:
        b.add_air(scene.air)
    for i, blk in enumerate(scene.block):
        if blk.carve:
            b.carve(blk.layer, blk.lo, blk.hi, blk.shape)
        before = b.particle_count(blk.layer)
        b.add_block(blk.layer, blk.lo, blk.hi, blk.velocity, blk.pressure, blk.k0, blk.top_pressure, blk.shape)
        if b.particle_count(blk.layer) == before:
            raise ConfigError(f"block[{i}] = [{blk.lo}, {blk.hi}]: holds no particle at solver.dx = {s.dx} [m] "
                              f"(the lattice points are (i + 1/2) dx, each filled once per layer); make it span one "
                              f"that no earlier block of layer {blk.layer!r} fills, or lower dx")
    for w in scene.wall:
        if w.kind == "box":
            b.add_wall_box(w.lo, w.hi, w.open or (), w.slip, w.velocity, w.layers, w.seen_by, w.free_slip or ())
        elif w.kind == "polyline":
            b.add_wall_polyline(w.points, w.fluid_side, w.slip, w.velocity, w.layers, w.seen_by)
        else:
            b.add_wall_plate(w.p0, w.p1, w.thickness, w.slip, w.velocity, w.layers, w.seen_by, w.width)
    return b
