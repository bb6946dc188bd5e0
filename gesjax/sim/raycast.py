"""A fused pure-JAX ray caster for MuJoCo boxes, spheres, capsules and ellipsoids.

The caster intersects every camera ray of one image with every geom of one scene and keeps
the nearest hit, matching MuJoCo's ``mj_ray`` (``t`` in units of the ray vector, ``-1`` and
geom id ``-1`` on a miss). Geom types are static (one slot structure for every scene), so the
geoms are grouped by type at trace time and each group is one fused min-reduction:

- the (ray parameter, geom id) pair is packed into one int32 key (the float bits of ``t`` with
  the id in the low mantissa bits; the order of non-negative floats is the order of their bits),
  so a plain integer ``min`` over geoms finds the winner without a loop-carried image;
- world boxes that are only rotated about z ("yaw boxes") use a separable test: the camera is
  horizontal, so a ray's xy path depends only on its image column and its height only on its
  row; the xy slab interval is computed per (geom, column), the z interval per (geom, row), and
  a pixel only intersects the two intervals;
- the winner's surface normal (and, with ``exact_t``, its t) is computed once per pixel with
  the general per-type formulas (the same as ``mjx.ray``); without ``exact_t`` t keeps the
  key's precision (relative 2^-15 for up to 256 geoms: 3e-4 m at 10 m).

``mjx_reference_cast`` renders the same image by vmapping ``mjx.ray`` over pixels: the generic
path that tests and benchmarks compare against.
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from gesjax import machine
from gesjax.sim import camera

BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
ELLIPSOID = int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)
SUPPORTED_TYPES = {BOX: "box", SPHERE: "sphere", CAPSULE: "capsule", ELLIPSOID: "ellipsoid"}
GROUPS = ("yaw_box", "box", "sphere", "capsule", "ellipsoid")
_GROUP_TYPE = {"yaw_box": BOX, "box": BOX, "sphere": SPHERE, "capsule": CAPSULE,
               "ellipsoid": ELLIPSOID}
_MINVAL = mujoco.mjMINVAL
MISS_KEY = np.int32(np.iinfo(np.int32).max)


def count_key(group: str) -> str:
    """The ``Caster.plan`` key of a group's per-scene count of its own geoms."""
    return group + "_count"


class SceneGeometry(NamedTuple):
    """One scene's geoms at one instant (G = ngeom of the template model).

    xpos float32[G, 3] and xmat float32[G, 9] (row-major, as ``mjx.Data.geom_xpos`` /
    ``geom_xmat`` after ``mjx.forward``), size float32[G, 3] (MuJoCo ``geom_size``),
    rgba float32[G, 4] (``geom_rgba``; alpha 0 hides a geom without a material, as in mj_ray).
    """

    xpos: jnp.ndarray
    xmat: jnp.ndarray
    size: jnp.ndarray
    rgba: jnp.ndarray


class RayHits(NamedTuple):
    """Per-pixel nearest hits: t float32[R, R] (planar depth, -1 on a miss), geom int32[R, R]
    (-1 on a miss), normal float32[R, R, 3] (unit world normal facing the camera; 0 on a miss)."""

    t: jnp.ndarray
    geom: jnp.ndarray
    normal: jnp.ndarray


def geometry_from_data(data, geom_size, geom_rgba) -> SceneGeometry:
    """SceneGeometry from an (mjx or MuJoCo) Data after forward and the scene's size/rgba."""
    xpos = jnp.asarray(data.geom_xpos, jnp.float32)
    return SceneGeometry(xpos=xpos, xmat=jnp.asarray(data.geom_xmat, jnp.float32).reshape(-1, 9),
                         size=jnp.asarray(geom_size, jnp.float32),
                         rgba=jnp.asarray(geom_rgba, jnp.float32))


# ---------------------------------------------------------------------------------------------
# Per-type intersection formulas (local geom frame; arguments broadcast, vectors as 3-tuples).


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class ExactMath:
    """IEEE division and square root (as mjx.ray; safe division by zero as mjx's)."""

    @staticmethod
    def recip(x):
        return 1.0 / jnp.where(x == 0, _MINVAL, x)

    sqrt = staticmethod(jnp.sqrt)


class FastMath:
    """Reciprocal and square root from the hardware reciprocal square root (a few ulp; on a
    GPU this avoids the multi-instruction IEEE division and square root)."""

    @staticmethod
    def recip(x):
        x = jnp.where(x == 0, _MINVAL, x)
        r = jax.lax.rsqrt(jnp.maximum(x * x, 1e-30))
        return x * (r * r)

    @staticmethod
    def sqrt(x):
        return x * jax.lax.rsqrt(jnp.maximum(x, 1e-30))


def _quadratic_roots(a, b, c, ops):
    """Both roots of a x^2 + 2 b x + c = 0, +inf where absent or negative (as mjx.ray)."""
    det = b * b - a * c
    root = ops.sqrt(jnp.maximum(det, 0.0))
    inv_a = ops.recip(a)
    x0, x1 = (-b - root) * inv_a, (-b + root) * inv_a
    bad = det < _MINVAL
    return jnp.where(bad | (x0 < 0), jnp.inf, x0), jnp.where(bad | (x1 < 0), jnp.inf, x1)


def _first_root(a, b, c, ops):
    x0, x1 = _quadratic_roots(a, b, c, ops)
    return jnp.where(jnp.isinf(x0), x1, x0)


def _slab(lower, upper, d, ops):
    """Entry and exit t of the slab ``lower <= o + t d <= upper`` given offsets ``lower - o``
    and ``upper - o``."""
    inv = ops.recip(d)
    ta, tb = lower * inv, upper * inv
    return jnp.minimum(ta, tb), jnp.maximum(ta, tb)


def _interval_t(t_near, t_far):
    """The first t >= 0 inside [t_near, t_far], +inf if none (a ray starting inside hits the
    far side, as mj_ray)."""
    t = jnp.where(t_near >= 0, t_near, t_far)
    return jnp.where((t_near <= t_far) & (t_far >= 0), t, jnp.inf)


def yaw_box_t(col_near, col_far, row_near, row_far):
    """Hit t of a yaw box from its per-column xy slab interval and per-row z interval
    (broadcast against each other to the pixels), +inf on a miss."""
    return _interval_t(jnp.maximum(col_near, row_near), jnp.minimum(col_far, row_far))


def box_t(size, o, d, ops=ExactMath):
    """Ray parameter of a box hit (+inf on a miss); size = half-extents (3-tuple)."""
    near, far = -jnp.inf, jnp.inf
    for k in range(3):
        lo, hi = _slab(-size[k] - o[k], size[k] - o[k], d[k], ops)
        near, far = jnp.maximum(near, lo), jnp.minimum(far, hi)
    return _interval_t(near, far)


def sphere_t(radius, o, d, ops=ExactMath):
    return _first_root(_dot(d, d), _dot(d, o), _dot(o, o) - radius * radius, ops)


def ellipsoid_t(size, o, d, ops=ExactMath):
    o = tuple(o[k] / size[k] for k in range(3))
    d = tuple(d[k] / size[k] for k in range(3))
    return sphere_t(1.0, o, d, ops)


def capsule_t(radius, half_length, o, d, ops=ExactMath):
    """Capsule along local z: a cylinder of half-length ``half_length`` plus two caps
    (every root checked, as mj_ray, so a ray starting inside hits the far side)."""
    r2 = radius * radius
    x = _first_root(d[0] * d[0] + d[1] * d[1], d[0] * o[0] + d[1] * o[1],
                    o[0] * o[0] + o[1] * o[1] - r2, ops)
    x = jnp.where(jnp.abs(o[2] + x * d[2]) <= half_length, x, jnp.inf)
    dd, do, oo = _dot(d, d), _dot(d, o), _dot(o, o)
    for side in (1.0, -1.0):
        cap = side * half_length                      # cap centre z
        b = do - cap * d[2]
        c = oo - 2 * cap * o[2] + cap * cap - r2      # |o - cap e_z|^2 - r^2
        for root in _quadratic_roots(dd, b, c, ops):
            on_cap = side * (o[2] + root * d[2]) >= half_length
            x = jnp.where(on_cap & (root < x), root, x)
    return x


def capsule_entry_t(radius, half_length, o, d, ops=FastMath):
    """Where a ray starting outside a capsule enters it (+inf on a miss); cheaper than
    ``capsule_t``: the entry is on the side wall if the infinite cylinder's entry point lies
    between the caps, else on the cap on that side (one cylinder and one cap quadratic)."""
    r2 = radius * radius
    a = d[0] * d[0] + d[1] * d[1]
    b = d[0] * o[0] + d[1] * o[1]
    det = b * b - a * (o[0] * o[0] + o[1] * o[1] - r2)
    entry = (-b - ops.sqrt(jnp.maximum(det, 0.0))) * ops.recip(a)
    z = o[2] + entry * d[2]
    side_ok = (jnp.abs(z) <= half_length) & (det >= _MINVAL)
    cap = jnp.where(z > 0, half_length, -half_length)
    oz = o[2] - cap
    dd = _dot(d, d)
    bc = d[0] * o[0] + d[1] * o[1] + d[2] * oz
    detc = bc * bc - dd * (o[0] * o[0] + o[1] * o[1] + oz * oz - r2)
    cap_t = (-bc - ops.sqrt(jnp.maximum(detc, 0.0))) * ops.recip(dd)
    t = jnp.where(side_ok, entry, jnp.where(detc >= _MINVAL, cap_t, jnp.inf))
    return jnp.where((t >= 0) & (det >= _MINVAL), t, jnp.inf)


def _local_normal(geom_type, size, p):
    """Outward unit normal at local point p on a geom of the given type (per pixel)."""
    r = [jnp.abs(p[k]) / jnp.maximum(size[k], _MINVAL) for k in range(3)]
    # The face is the axis of the largest ratio (first on ties); elementwise, so that the
    # whole per-pixel decode stays one fusion on a GPU (no small reductions).
    axis = jnp.where((r[0] >= r[1]) & (r[0] >= r[2]), 0, jnp.where(r[1] >= r[2], 1, 2))
    box_n = [jnp.where(axis == k, jnp.sign(p[k]), 0.0) for k in range(3)]
    cap_z = p[2] - jnp.clip(p[2], -size[1], size[1])
    capsule_n = [p[0], p[1], cap_z]
    ellipsoid_n = [p[k] / jnp.maximum(size[k] * size[k], _MINVAL) for k in range(3)]
    n = [jnp.select([geom_type == BOX, geom_type == CAPSULE, geom_type == ELLIPSOID],
                    [box_n[k], capsule_n[k], ellipsoid_n[k]], p[k]) for k in range(3)]
    norm = jnp.sqrt(_dot(n, n))
    return [n[k] / jnp.maximum(norm, _MINVAL) for k in range(3)]


# ---------------------------------------------------------------------------------------------
# The caster.


def _to_local(rot, vec):
    """R^T v for rot [K, 3, 3], vec [K, 3], as multiply-adds: a dot here would run in TF32 on
    a GPU by default (1e-3 relative error)."""
    return jnp.sum(rot * vec[:, :, None], axis=1)


def _axes_to_local(rot, axes):
    """R^T w for each row w of axes [W, 3]: [K, W, 3] (multiply-adds, as ``_to_local``)."""
    return jnp.sum(rot[:, None, :, :] * axes[None, :, :, None], axis=2)


def _yaw_only_boxes(mj_model, candidates, scene_geom_quat):
    """Boxes welded to the world whose z axis stays vertical (in the template, and in every
    scene of ``scene_geom_quat`` [S, G, 4] if given)."""
    data = mujoco.MjData(mj_model)
    mujoco.mj_kinematics(mj_model, data)
    welded = mj_model.body_weldid[mj_model.geom_bodyid[candidates]] == 0
    upright = np.abs(data.geom_xmat[candidates, 8] - 1.0) < 1e-9
    keep = welded & upright
    if scene_geom_quat is not None:
        quat = np.asarray(scene_geom_quat)[:, candidates]
        on_world = mj_model.geom_bodyid[candidates] == 0
        keep &= on_world & np.all(np.abs(quat[..., 1:3]) < 1e-9, axis=(0, 2))
    return candidates[keep]


class Caster:
    """Static ray-casting structure built from the template model shared by all scenes.

    ``exclude_geoms``: geom ids never hit (the agent's own geom). ``yaw_boxes``: ids of boxes
    that stay rotated only about z (the fast separable test), or None to find them: boxes
    welded to the world that are upright in the template and, if ``scene_geom_quat``
    ([S, G, 4], per-scene ``geom_quat``) is given, in every scene. Geoms whose material is
    transparent are dropped here; a geom without material is hidden where its rgba alpha is 0.
    ``fast_math`` (default): hardware reciprocal square roots instead of IEEE division and
    square root (errors ~1e-6 m) and the capsule entry test, which assumes the camera is not
    inside a capsule (the agent's own geom is excluded; nothing else can hold the camera).
    ``exact_t``: recompute the winner's t per pixel; off (faster), t keeps the
    packed key's precision: relative 2^-(23 - id_bits), i.e. 1.5e-4 m at 10 m for up to 128
    geoms, 3e-4 m for up to 256. None (default): off for up to 256 geoms, else on.
    ``unroll``: 0 reduces each type group in one fused min-reduction; n > 0 keeps a running
    minimum image, n geoms per loop step (a group of at most n geoms is fully unrolled);
    None (default): the backend's ``caster_unroll`` of ``gesjax.machine.DEFAULTS``.
    """

    def __init__(self, mj_model, exclude_geoms=(), yaw_boxes=None, scene_geom_quat=None,
                 fast_math=True, exact_t=None, unroll=None):
        if unroll is None:
            unroll = machine.default("caster_unroll")
        if isinstance(unroll, bool) or not isinstance(unroll, int) or unroll < 0:
            raise ValueError(f"unroll must be an int >= 0 or None, got {unroll!r}")
        self.unroll = unroll
        self.ops = FastMath if fast_math else ExactMath
        self.id_bits = max(1, int(np.ceil(np.log2(max(int(mj_model.ngeom), 2)))))
        self.exact_t = self.id_bits > 8 if exact_t is None else bool(exact_t)
        self.fast_math = bool(fast_math)
        self.ngeom = int(mj_model.ngeom)
        self.geom_type = np.asarray(mj_model.geom_type, np.int32)
        for g, t in enumerate(self.geom_type):
            if t not in SUPPORTED_TYPES:
                name = mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"
                raise ValueError(f"geom {name!r} has unsupported type "
                                 f"{mujoco.mjtGeom(t).name}; use box, sphere, capsule or ellipsoid")
        exclude = np.asarray(list(exclude_geoms), np.int64)
        if exclude.size and (exclude.min() < 0 or exclude.max() >= self.ngeom):
            raise ValueError(f"exclude_geoms {exclude.tolist()} outside [0, {self.ngeom})")
        matid = np.asarray(mj_model.geom_matid)
        mat_alpha = np.asarray(mj_model.mat_rgba)[np.maximum(matid, 0), 3] if mj_model.nmat else 0
        self.has_material = matid >= 0
        castable = ~np.isin(np.arange(self.ngeom), exclude)
        castable &= ~self.has_material | (mat_alpha != 0)
        ids = np.arange(self.ngeom)
        boxes = ids[castable & (self.geom_type == BOX)]
        if yaw_boxes is None:
            yaw = _yaw_only_boxes(mj_model, boxes, scene_geom_quat)
        else:
            yaw = np.asarray(list(yaw_boxes), np.int64)
            if not np.all(np.isin(yaw, boxes)):
                raise ValueError(f"yaw_boxes {yaw.tolist()} must be castable box geoms")
        self.groups = {
            "yaw_box": np.sort(yaw).astype(np.int32),
            "box": boxes[~np.isin(boxes, yaw)].astype(np.int32),
            "sphere": ids[castable & (self.geom_type == SPHERE)].astype(np.int32),
            "capsule": ids[castable & (self.geom_type == CAPSULE)].astype(np.int32),
            "ellipsoid": ids[castable & (self.geom_type == ELLIPSOID)].astype(np.int32),
        }

    def plan(self, active) -> dict:
        """Per-scene compacted geom lists: ``active`` bool[S, G] marks the geoms a scene can
        show (e.g. not parked below the floor). Returns {group: int32[S, K]} with K the most
        active geoms of that group in any scene, padded by repeating a geom of the same group
        (a repeat never changes the nearest hit). Pass one row (``plan[g][s]``) to ``cast``."""
        active = np.asarray(active, bool)
        if active.ndim != 2 or active.shape[1] != self.ngeom:
            raise ValueError(f"active must be bool[S, {self.ngeom}], got shape {active.shape}")
        plan = {}
        for name, members in self.groups.items():
            rows = [members[active[s, members]] for s in range(active.shape[0])]
            plan[count_key(name)] = np.array([len(r) for r in rows], np.int32)
            width = max(len(r) for r in rows)
            if width == 0:
                plan[name] = np.zeros((active.shape[0], 0), np.int32)
                continue
            plan[name] = np.stack([
                np.concatenate([r, np.full(width - len(r), r[0] if len(r) else members[0])])
                for r in rows]).astype(np.int32)
        return plan

    def _visible(self, geom, idx):
        alpha_ok = geom.rgba[idx, 3] != 0
        return jnp.asarray(self.has_material)[idx] | alpha_ok

    def group_consts(self, name, idx, geom, frame, u, v, valid=None) -> dict:
        """Per-geom constants of one group (idx int32[K]), each with leading axis K; slots
        where ``valid`` (bool[K]) is False never hit."""
        n = idx.shape[0]
        pos, size = geom.xpos[idx], geom.size[idx]
        rot = geom.xmat[idx].reshape(n, 3, 3)
        visible = self._visible(geom, idx)
        if valid is not None:
            visible = visible & valid
        rel = frame.origin[None, :] - pos                                  # [K, 3]
        if name == "yaw_box":
            cos, sin = rot[:, 0, 0], rot[:, 1, 0]
            ox = cos * rel[:, 0] + sin * rel[:, 1]
            oy = -sin * rel[:, 0] + cos * rel[:, 1]
            hx_w = frame.forward[0] + u[None, :] * frame.right[0]          # [1, R] column dirs
            hy_w = frame.forward[1] + u[None, :] * frame.right[1]
            hx = cos[:, None] * hx_w + sin[:, None] * hy_w
            hy = -sin[:, None] * hx_w + cos[:, None] * hy_w
            lo_x, hi_x = _slab((-size[:, 0] - ox)[:, None], (size[:, 0] - ox)[:, None], hx,
                               ExactMath)
            lo_y, hi_y = _slab((-size[:, 1] - oy)[:, None], (size[:, 1] - oy)[:, None], hy,
                               ExactMath)
            with np.errstate(divide="ignore"):
                inv_v = (1.0 / v).astype(np.float32)
            z_lo = (pos[:, 2] - size[:, 2] - frame.origin[2])[:, None] * inv_v[None, :]
            z_hi = (pos[:, 2] + size[:, 2] - frame.origin[2])[:, None] * inv_v[None, :]
            return {"id": idx,                                              # intervals [K, R]
                    "col_near": jnp.where(visible[:, None], jnp.maximum(lo_x, lo_y), jnp.inf),
                    "col_far": jnp.minimum(hi_x, hi_y),
                    "row_near": jnp.minimum(z_lo, z_hi), "row_far": jnp.maximum(z_lo, z_hi)}
        # Local ray: o = R^T (origin - pos), d = R^T (forward + u right + v up), linear in u, v.
        axes = jnp.stack([frame.forward, frame.right, frame.up])
        if name == "sphere":                      # rotation-free: stay in the world frame
            o, basis = rel, jnp.broadcast_to(axes, (n, 3, 3))
        else:
            o, basis = _to_local(rot, rel), _axes_to_local(rot, axes)       # [K, 3], [K, 3, 3]
        if name == "ellipsoid":                   # scale to the unit sphere once per geom
            inv_size = 1.0 / size
            o, basis = o * inv_size, basis * inv_size[:, None, :]
        return {"id": idx, "o": o, "basis": basis, "size": size, "visible": visible}

    def _group_t(self, name, c, u, v):
        """Hit t of the geoms in ``c`` (any leading axes) for every pixel, +inf on a miss."""
        uu, vv = u[None, :], v[:, None]                                     # [1, R], [R, 1]
        if name == "yaw_box":
            return yaw_box_t(c["col_near"][..., None, :], c["col_far"][..., None, :],
                             c["row_near"][..., :, None], c["row_far"][..., :, None])
        e = lambda x: x[..., None, None]                                    # noqa: E731
        b = c["basis"]
        d = tuple(e(b[..., 0, k]) + uu * e(b[..., 1, k]) + vv * e(b[..., 2, k]) for k in range(3))
        o = tuple(e(c["o"][..., k]) for k in range(3))
        sz = tuple(e(c["size"][..., k]) for k in range(3))
        return jnp.where(e(c["visible"]), self.surface_t(name, o, d, sz), jnp.inf)

    def surface_t(self, name, o, d, size):
        """Hit t (+inf on a miss) of local rays ``o + t d`` (3-tuples of broadcasting arrays)
        against a geom of group ``name`` (not ``yaw_box``) of local size ``size``; ellipsoid
        rays come already scaled to the unit sphere (as ``group_consts`` gives them)."""
        ops = self.ops
        if name == "box":
            return box_t(size, o, d, ops)
        if name == "sphere":
            return sphere_t(size[0], o, d, ops)
        if name == "ellipsoid":
            return sphere_t(1.0, o, d, ops)
        if self.fast_math:
            return capsule_entry_t(size[0], size[1], o, d, ops)
        return capsule_t(size[0], size[1], o, d, ops)

    def pack(self, t, ids):
        """Packs hits into int32 keys whose integer order is the order of t (``MISS_KEY``
        where t is not finite)."""
        mask = np.int32((1 << self.id_bits) - 1)
        bits = jax.lax.bitcast_convert_type(t, jnp.int32)
        return jnp.where(jnp.isfinite(t), (bits & ~mask) | ids, MISS_KEY)

    def _group_keys(self, name, idx, geom, frame, u, v, valid=None):
        """Nearest-hit keys [rows, columns] of one group (idx int32[K]) for the rays of column
        offsets u and row offsets v: one fused min-reduction over the group (``unroll`` 0), or
        a running minimum over ``unroll`` geoms at a time."""
        c = self.group_consts(name, idx, geom, frame, u, v, valid)
        k = idx.shape[0]
        if self.unroll == 0:
            keys = self.pack(self._group_t(name, c, u, v), c["id"][:, None, None])
            return jnp.min(keys, axis=0)

        def step(key, cg):
            return jnp.minimum(key, self.pack(self._group_t(name, cg, u, v), cg["id"]))

        key = jnp.full((v.shape[0], u.shape[0]), MISS_KEY, jnp.int32)
        if k <= self.unroll:
            for g in range(k):
                key = step(key, jax.tree.map(lambda a: a[g], c))
            return key
        chunks = -(-k // self.unroll)
        pad = chunks * self.unroll - k            # repeat the last geom: never changes the min
        c = jax.tree.map(lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad, 0)]), c)

        def body(i, key):
            for g in range(self.unroll):
                cg = jax.tree.map(lambda a: jax.lax.dynamic_index_in_dim(
                    a, i * self.unroll + g, keepdims=False), c)
                key = step(key, cg)
            return key
        return jax.lax.fori_loop(0, chunks, body, key)

    def cast(self, geom: SceneGeometry, x, y, yaw, resolution: int, plan=None) -> RayHits:
        """Casts the camera at (x, y, 1.5) with heading ``yaw`` into the scene (one image;
        vmap for a batch). ``plan``: one scene's row of ``Caster.plan`` (or None: all geoms)."""
        return self.finish(self.nearest_keys(geom, x, y, yaw, resolution, plan), geom, x, y, yaw,
                           resolution)

    def nearest_keys(self, geom: SceneGeometry, x, y, yaw, resolution: int, plan=None):
        """The min-reduction alone: packed (t, geom id) keys int32[R, R] (int32 max on a miss)."""
        resolution = camera.check_resolution(resolution)
        self.check_geometry(geom)
        lists = {name: (self.groups[name] if plan is None else plan[name], None)
                 for name in GROUPS}
        return self.keys_for(geom, camera.camera_frame(x, y, yaw),
                             *camera.pixel_offsets(resolution), lists)

    def check_geometry(self, geom: SceneGeometry):
        """Raises unless ``geom`` holds one pose per geom of the template model."""
        if geom.xpos.shape != (self.ngeom, 3):
            raise ValueError(f"geometry for {geom.xpos.shape[0]} geoms, caster has {self.ngeom}")

    def keys_for(self, geom: SceneGeometry, frame, u, v, lists: dict):
        """Keys int32[len(v), len(u)] of the rays with column offsets u and row offsets v
        against the geoms of ``lists`` ({group: (int32[K] geom ids, bool[K] valid or None)})."""
        key = jnp.full((v.shape[0], u.shape[0]), MISS_KEY, jnp.int32)
        for name in GROUPS:
            idx, valid = lists[name]
            if idx.shape[0] == 0:
                continue
            key = jnp.minimum(key, self._group_keys(name, jnp.asarray(idx, jnp.int32), geom,
                                                    frame, u, v, valid))
        return key

    def finish(self, key, geom: SceneGeometry, x, y, yaw, resolution: int) -> RayHits:
        """The hits of an image's keys (``nearest_keys``) from the camera at (x, y, yaw)."""
        return self._finish(key, geom, camera.camera_frame(x, y, yaw),
                            *camera.pixel_offsets(resolution))

    def decode(self, key):
        """(hit bool, geom id int32 (-1 on a miss), t float32 at the key's precision) of
        packed keys (``nearest_keys``); numpy or jax arrays."""
        mask = np.int32((1 << self.id_bits) - 1)
        hit = key != MISS_KEY
        gid = jnp.where(hit, key & mask, -1)
        return hit, gid, jax.lax.bitcast_convert_type(key & ~mask, jnp.float32)

    def _finish(self, key, geom, frame, u, v):
        """Decodes the winning geom per pixel; recomputes its t (unless ``exact_t`` is off)
        and its normal, from one gathered row per pixel of a per-geom table."""
        hit, gid, t = self.decode(key)
        rot = geom.xmat.reshape(-1, 3, 3)
        basis = _axes_to_local(rot, jnp.stack([frame.forward, frame.right, frame.up]))
        table = jnp.concatenate([
            _to_local(rot, frame.origin - geom.xpos),                       # 0:3 local origin
            basis.reshape(-1, 9), geom.xmat, geom.size,                     # 3:12, 12:21, 21:24
            jnp.asarray(self.geom_type, jnp.float32)[:, None]], axis=1)     # 24
        row = table[jnp.maximum(gid, 0)]                                    # [R, R, 25]
        gtype = row[..., 24].astype(jnp.int32)
        o3 = tuple(row[..., k] for k in range(3))
        d3 = tuple(row[..., 3 + k] + u[None, :] * row[..., 6 + k] + v[:, None] * row[..., 9 + k]
                   for k in range(3))
        s3 = tuple(row[..., 21 + k] for k in range(3))
        if self.exact_t:
            ops = self.ops
            exact = jnp.select(
                [gtype == BOX, gtype == SPHERE, gtype == CAPSULE],
                [box_t(s3, o3, d3, ops), sphere_t(s3[0], o3, d3, ops),
                 capsule_t(s3[0], s3[1], o3, d3, ops)],
                ellipsoid_t(s3, o3, d3, ops))
            t = jnp.where(jnp.isfinite(exact), exact, t)
        p = tuple(o3[k] + t * d3[k] for k in range(3))
        n = _local_normal(gtype, s3, p)
        flip = jnp.where(_dot(n, d3) > 0, -1.0, 1.0)                       # face the camera
        n = jnp.stack([flip * (row[..., 12 + 3 * i] * n[0] + row[..., 13 + 3 * i] * n[1]
                               + row[..., 14 + 3 * i] * n[2]) for i in range(3)], -1)
        return RayHits(t=jnp.where(hit, t, -1.0), geom=gid.astype(jnp.int32),
                       normal=jnp.where(hit[..., None], n, 0.0))


def mjx_reference_cast(mjx_model, mjx_data, x, y, yaw, resolution: int, bodyexclude=-1):
    """The generic path: ``mjx.ray`` vmapped over the pixels of the same camera.
    Returns (t float32[R, R], geom int32[R, R]), -1 on a miss."""
    from gesjax.mjx_import import mjx

    origin, dirs = camera.camera_rays(x, y, yaw, resolution)
    flat = dirs.reshape(-1, 3)
    cast_one = lambda vec: mjx.ray(mjx_model, mjx_data, origin, vec,  # noqa: E731
                                   bodyexclude=bodyexclude)
    t, gid = jax.vmap(cast_one)(flat)
    return t.reshape(resolution, resolution), gid.reshape(resolution, resolution)
