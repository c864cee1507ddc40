"""The world in pybullet: meshes for the ground and walls, primitives for obstacles, CPU rendering
(TinyRenderer: RGB, depth and per-pixel object ids) and ray casts for the sonar."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pybullet as pb
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from services.sim import textures
from services.sim.world import KERB_HEIGHT_M, Thing, World
from wayfinder.msgs import truth_pb2

SCENE_RADIUS_M = 45.0
NEAR_M, FAR_M = 0.1, 60.0
TILE_M = 4.0

# CamVid class ids of the label images (11 classes + void).
CAMVID = (
    "sky",
    "building",
    "pole",
    "road",
    "pavement",
    "tree",
    "sign",
    "fence",
    "car",
    "pedestrian",
    "bicyclist",
    "void",
)
LABEL = {name: i for i, name in enumerate(CAMVID)}
THING_LABEL = {
    truth_pb2.TRUE_CLASS_POLE: "pole",
    truth_pb2.TRUE_CLASS_BOLLARD: "pole",
    truth_pb2.TRUE_CLASS_TREE: "tree",
    truth_pb2.TRUE_CLASS_BENCH: "fence",
    truth_pb2.TRUE_CLASS_BIN: "fence",
    truth_pb2.TRUE_CLASS_PARKED_CAR: "car",
    truth_pb2.TRUE_CLASS_SIGN_BOARD: "sign",
    truth_pb2.TRUE_CLASS_BRANCH: "tree",
    truth_pb2.TRUE_CLASS_DROP_OFF: "pavement",
    truth_pb2.TRUE_CLASS_PEDESTRIAN: "pedestrian",
    truth_pb2.TRUE_CLASS_CAR: "car",
    truth_pb2.TRUE_CLASS_BICYCLE: "bicyclist",
}
THING_TEXTURE = {
    "pole": "metal",
    "tree": "bark",
    "fence": "wood",
    "car": "paint",
    "sign": "sign",
    "pedestrian": "cloth",
    "bicyclist": "metal",
    "pavement": "pavement",
}


@dataclass(frozen=True)
class CameraModel:
    width_px: int
    height_px: int
    vfov_deg: float = 60.0

    @property
    def fy_px(self) -> float:
        return self.height_px / 2 / math.tan(math.radians(self.vfov_deg) / 2)

    @property
    def fx_px(self) -> float:
        return self.fy_px  # square pixels

    @property
    def cx_px(self) -> float:
        return self.width_px / 2 - 0.5  # OpenGL samples pixel centres

    @property
    def cy_px(self) -> float:
        return self.height_px / 2 - 0.5


@dataclass(frozen=True)
class Rendered:
    rgb: np.ndarray  # HxWx3 uint8
    depth_m: np.ndarray  # HxW float32, along the optical axis; inf where nothing was hit
    labels: np.ndarray  # HxW uint8, CamVid ids
    thing_ids: np.ndarray  # HxW int32, Thing.id or 0


def _triangles(poly: shapely.Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N,2) and triangle indices (M,3) of a polygon cut into TILE_M cells and triangulated.

    TinyRenderer does not clip triangles at the near plane: a large triangle reaching behind the
    camera is rasterised over a huge bounding box. Small tiles keep each frame cheap.
    """
    x0, y0, x1, y1 = poly.bounds
    cells = shapely.box(
        *np.meshgrid(np.arange(x0, x1, TILE_M), np.arange(y0, y1, TILE_M)),
        *np.meshgrid(np.arange(x0, x1, TILE_M) + TILE_M, np.arange(y0, y1, TILE_M) + TILE_M),
    )
    pieces = [g for g in shapely.intersection(cells.ravel(), poly) if not g.is_empty]
    tris = [t for piece in pieces for t in shapely.constrained_delaunay_triangles(piece).geoms if t.area > 1e-6]
    coords = np.array([t.exterior.coords[:3] for t in tris]).reshape(-1, 2)
    return coords, np.arange(len(coords)).reshape(-1, 3)


def _prism(
    poly: shapely.Geometry, z0: float, z1: float, top: bool = True, tile_m: float = 2.0
) -> tuple[list, list, list, list]:
    """Mesh of a polygon extruded from z0 to z1: top face and side walls, with normals and UVs (the texture
    repeating every `tile_m`)."""
    verts: list[list[float]] = []
    normals: list[list[float]] = []
    uvs: list[list[float]] = []
    idx: list[int] = []
    # Exterior rings counter-clockwise, holes clockwise: the material is always left of an edge.
    parts = [orient(g) for g in getattr(poly, "geoms", [poly]) if isinstance(g, Polygon) and g.area > 0.01]
    for part in parts:
        if top:
            xy, tri = _triangles(part)
            base = len(verts)
            verts += [[x, y, z1] for x, y in xy]
            normals += [[0, 0, 1]] * len(xy)
            uvs += [[x / tile_m, y / tile_m] for x, y in xy]
            for a, b, c in tri:  # counter-clockwise seen from above
                ccw = (xy[b][0] - xy[a][0]) * (xy[c][1] - xy[a][1]) - (xy[b][1] - xy[a][1]) * (xy[c][0] - xy[a][0])
                idx += [base + a, base + b, base + c] if ccw > 0 else [base + a, base + c, base + b]
        for ring in [part.exterior, *part.interiors]:
            pts = list(ring.coords)
            for (xa, ya), (xb, yb) in itertools.pairwise(pts):
                length = math.hypot(xb - xa, yb - ya)
                if length < 1e-6:
                    continue
                n = [(yb - ya) / length, -(xb - xa) / length, 0]  # outward: right of the edge
                cols = np.linspace(0.0, 1.0, math.ceil(length / TILE_M) + 1)
                rows = np.linspace(z0, z1, math.ceil((z1 - z0) / TILE_M) + 1)
                for c0, c1 in itertools.pairwise(cols):
                    pa = (xa + (xb - xa) * c0, ya + (yb - ya) * c0)
                    pb_ = (xa + (xb - xa) * c1, ya + (yb - ya) * c1)
                    for r0, r1 in itertools.pairwise(rows):
                        base = len(verts)
                        verts += [[*pa, r0], [*pb_, r0], [*pb_, r1], [*pa, r1]]
                        normals += [n] * 4
                        u0, u1 = c0 * length / tile_m, c1 * length / tile_m
                        uvs += [[u0, r0 / tile_m], [u1, r0 / tile_m], [u1, r1 / tile_m], [u0, r1 / tile_m]]
                        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return verts, idx, normals, uvs


class Scene:
    def __init__(self, world: World) -> None:
        self.world = world
        self.client = pb.connect(pb.DIRECT)
        self._tex = {
            name: pb.loadTexture(str(path), physicsClientId=self.client) for name, path in textures.build().items()
        }
        self._label_of_uid: dict[int, int] = {}
        self._thing_of_uid: dict[int, int] = {}
        self._moving: dict[int, list[int]] = {}
        self._thin_uids: set[int] = set()
        self._build()
        n = max(self._label_of_uid, default=0) + 2
        self._uid_label = np.full(n, LABEL["sky"], np.uint8)
        self._uid_thing = np.zeros(n, np.int32)
        for uid, label in self._label_of_uid.items():
            self._uid_label[uid] = label
            self._uid_thing[uid] = self._thing_of_uid.get(uid, 0)

    # -- building -------------------------------------------------------------------------------
    def _mesh_body(
        self, mesh: tuple[list, list, list, list], texture: str, label: str, collide: bool = True
    ) -> int | None:
        verts, idx, normals, uvs = mesh
        if not idx:
            return None
        c = self.client
        visual = pb.createVisualShape(
            pb.GEOM_MESH, vertices=verts, indices=idx, normals=normals, uvs=uvs, physicsClientId=c
        )
        collision = (
            pb.createCollisionShape(
                pb.GEOM_MESH, vertices=verts, indices=idx, flags=pb.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=c
            )
            if collide
            else -1
        )
        uid = pb.createMultiBody(0, collision, visual, physicsClientId=c)
        pb.changeVisualShape(uid, -1, textureUniqueId=self._tex[texture], physicsClientId=c)
        self._label_of_uid[uid] = LABEL[label]
        return uid

    def _build(self) -> None:
        w = self.world
        region = w.walk.line.buffer(SCENE_RADIUS_M)
        road = w.road_area.intersection(region)
        crossing = w.crossing_area.intersection(region)
        raised = region.difference(w.road_area).difference(w.drop_area)
        self._mesh_body(_prism(road.difference(crossing), -KERB_HEIGHT_M - 0.05, -KERB_HEIGHT_M), "asphalt", "road")
        self._mesh_body(_prism(crossing, -KERB_HEIGHT_M - 0.05, -KERB_HEIGHT_M + 0.003), "crossing", "road")
        self._mesh_body(_prism(raised, -KERB_HEIGHT_M, 0.0), "pavement", "pavement")
        for poly, height in w.buildings:
            if poly.intersects(region):
                self._mesh_body(_prism(poly, 0.0, height, tile_m=textures.WALL_TILE_M), "wall", "building")
        for thing in w.things:
            for uid in self._thing_bodies(thing):
                self._thing_of_uid[uid] = thing.id
                if thing.moving:
                    self._moving.setdefault(thing.id, []).append(uid)

    def _primitive(
        self,
        shape: str,
        size: tuple[float, float, float],
        centre: tuple[float, float, float],
        yaw_deg: float,
        label: str,
    ) -> int:
        c = self.client
        if shape == "cylinder":
            visual = pb.createVisualShape(pb.GEOM_CYLINDER, radius=size[0] / 2, length=size[2], physicsClientId=c)
            collision = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=size[0] / 2, height=size[2], physicsClientId=c)
        elif shape == "sphere":
            visual = pb.createVisualShape(pb.GEOM_SPHERE, radius=size[0] / 2, physicsClientId=c)
            collision = pb.createCollisionShape(pb.GEOM_SPHERE, radius=size[0] / 2, physicsClientId=c)
        else:
            half = [s / 2 for s in size]
            visual = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
            collision = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        orn = pb.getQuaternionFromEuler([0, 0, math.radians(yaw_deg)])
        uid = pb.createMultiBody(0, collision, visual, basePosition=centre, baseOrientation=orn, physicsClientId=c)
        pb.changeVisualShape(uid, -1, textureUniqueId=self._tex[THING_TEXTURE.get(label, "metal")], physicsClientId=c)
        self._label_of_uid[uid] = LABEL[label]
        if shape == "cylinder" and size[0] < 0.15:
            self._thin_uids.add(uid)
        return uid

    def _thing_bodies(self, t: Thing) -> list[int]:
        label = THING_LABEL[t.true_class]
        height = t.top_m - t.bottom_m
        centre = (t.x_m, t.y_m, t.bottom_m + height / 2)
        if t.true_class == truth_pb2.TRUE_CLASS_DROP_OFF:
            hole = _prism(t.footprint(), t.bottom_m - 0.05, t.bottom_m)
            uid = self._mesh_body(hole, "pavement", "pavement")
            return [uid] if uid is not None else []
        if t.true_class == truth_pb2.TRUE_CLASS_TREE and t.name == "tree":  # a branch's trunk has no crown
            trunk = self._primitive("cylinder", (t.length_m, t.length_m, 2.6), (t.x_m, t.y_m, 1.3), 0, "tree")
            crown = self._primitive("sphere", (2.6, 2.6, 2.6), (t.x_m, t.y_m, 3.6), 0, "tree")
            return [trunk, crown]
        size = (t.length_m, t.width_m, height)
        return [self._primitive(t.shape, size, centre, t.yaw_deg, label)]

    # -- per step -------------------------------------------------------------------------------
    def move(self, things: list[Thing], t_s: float) -> None:
        for thing in things:
            for uid in self._moving.get(thing.id, ()):
                z = thing.bottom_m + (thing.top_m - thing.bottom_m) / 2 if thing.present(t_s) else -50.0
                orn = pb.getQuaternionFromEuler([0, 0, math.radians(thing.yaw_deg)])
                pb.resetBasePositionAndOrientation(uid, (thing.x_m, thing.y_m, z), orn, physicsClientId=self.client)

    def render(
        self, eye: np.ndarray, forward: np.ndarray, up: np.ndarray, camera: CameraModel, with_labels: bool = True
    ) -> Rendered:
        view = pb.computeViewMatrix(eye.tolist(), (eye + forward).tolist(), up.tolist())
        proj = pb.computeProjectionMatrixFOV(camera.vfov_deg, camera.width_px / camera.height_px, NEAR_M, FAR_M)
        flags = 0 if with_labels else pb.ER_NO_SEGMENTATION_MASK
        _, _, rgba, zbuf, seg = pb.getCameraImage(
            camera.width_px,
            camera.height_px,
            view,
            proj,
            shadow=0,
            renderer=pb.ER_TINY_RENDERER,
            flags=flags,
            physicsClientId=self.client,
        )
        rgba = np.asarray(rgba, np.uint8).reshape(camera.height_px, camera.width_px, 4)
        zbuf = np.asarray(zbuf, np.float32).reshape(camera.height_px, camera.width_px)
        ndc = 2.0 * zbuf - 1.0
        depth = (2.0 * NEAR_M * FAR_M / (FAR_M + NEAR_M - ndc * (FAR_M - NEAR_M))).astype(np.float32)
        depth[zbuf >= 1.0] = np.inf
        if with_labels:
            uid = np.asarray(seg, np.int32).reshape(camera.height_px, camera.width_px) & ((1 << 24) - 1)
            uid = np.where(np.asarray(seg).reshape(uid.shape) < 0, len(self._uid_label) - 1, uid)
            labels, things = self._uid_label[uid], self._uid_thing[uid]
        else:
            labels = things = np.zeros(depth.shape, np.uint8)
        return Rendered(np.ascontiguousarray(rgba[..., :3]), depth, labels, things)

    def cast(self, starts: np.ndarray, ends: np.ndarray) -> list[tuple[int, float, np.ndarray]]:
        """(body uid or -1, hit fraction, hit normal) for each ray."""
        hits = pb.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=self.client)
        return [(h[0], h[2], np.asarray(h[4])) for h in hits]

    def is_thin(self, uid: int) -> bool:
        return uid in self._thin_uids

    def close(self) -> None:
        pb.disconnect(self.client)
