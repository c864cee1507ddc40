"""The walking graph as stored in one uncompressed .npz file: vertices (way ends, junctions, crossing nodes),
undirected edges with their OSM geometry and integer-coded tags, both directions as CSR arcs, named places,
and one string table. `save_graph` writes what `mapbuild` produced; `load_graph` reads it back in a few
milliseconds (no pickles, no per-object Python work beyond splitting the string table)."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from wayfinder.domain.geo import EARTH_RADIUS_M, LocalFrame

FORMAT_VERSION = 4  # 2: roads mapped as a centre line are walked along either side (routing/sidewalks.py); 3: tunnels
# 4: crossings know a one-way road's traffic heading (crossed_traffic_deg)
ARRAYS = (
    "v_lat",
    "v_lon",
    "v_osm",
    "vertex",
    "e_u",
    "e_v",
    "e_len",
    "edge",
    "g_ptr",
    "g_lat",
    "g_lon",
    "g_osm",
    "indptr",
    "heads",
    "arc_edge",
    "places",
)


class MapError(Exception):
    """A map (OSM extract or built graph) that is missing, unreadable or empty; the message is one line."""


@dataclass
class WalkGraph:
    meta: dict
    v_lat: np.ndarray  # float64 degrees, per vertex
    v_lon: np.ndarray
    v_osm: np.ndarray  # int64 OSM node id
    vertex: np.ndarray  # record array: crossing-node tags per vertex (codes, string ids)
    e_u: np.ndarray  # int32, edge end vertices (u -> v is the OSM way's direction)
    e_v: np.ndarray
    e_len: np.ndarray  # float64 metres, great-circle length of the geometry
    edge: np.ndarray  # record array: tags per edge (codes, numbers, string ids)
    g_ptr: np.ndarray  # int64, geometry of edge e is g_lat/g_lon[g_ptr[e]:g_ptr[e + 1]], from u to v
    g_lat: np.ndarray
    g_lon: np.ndarray
    g_osm: np.ndarray  # int64 OSM node id each geometry point stands for (0: a sidewalk corner made by the build)
    indptr: np.ndarray  # int64 CSR over vertices; arc a goes to heads[a] along edge arc_edge[a]
    heads: np.ndarray  # int32
    arc_edge: np.ndarray  # int32
    places: np.ndarray  # record array: name, kind (string ids), lat, lon
    strings: list[str]  # string id 0 is ""

    @property
    def n_vertices(self) -> int:
        return len(self.v_lat)

    @property
    def n_edges(self) -> int:
        return len(self.e_u)

    @property
    def frame(self) -> LocalFrame:
        return LocalFrame(*self.meta["frame"])

    def text(self, string_id: int) -> str:
        return self.strings[int(string_id)]

    def local_xy(self, lat_deg: np.ndarray, lon_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Metres east and north of the map's centre (LocalFrame.to_xy works on arrays as on numbers)."""
        x, y = self.frame.to_xy(cast(float, np.asarray(lat_deg)), cast(float, np.asarray(lon_deg)))
        return np.asarray(x), np.asarray(y)

    def latlon(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The inverse of local_xy."""
        lat, lon = self.frame.to_latlon(cast(float, np.asarray(x_m)), cast(float, np.asarray(y_m)))
        return np.asarray(lat), np.asarray(lon)


def csr_arcs(n_vertices: int, e_u: np.ndarray, e_v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Both directions of every edge as CSR arcs sorted by tail vertex."""
    tails = np.concatenate([e_u, e_v])
    order = np.argsort(tails, kind="stable")
    heads = np.concatenate([e_v, e_u])[order].astype(np.int32)
    arc_edge = np.concatenate([np.arange(len(e_u))] * 2)[order].astype(np.int32)
    indptr = np.zeros(n_vertices + 1, np.int64)
    np.cumsum(np.bincount(tails, minlength=n_vertices), out=indptr[1:])
    return indptr, heads, arc_edge


def records(columns: dict[str, np.ndarray]) -> np.ndarray:
    """Equal-length columns as one record array (one .npz member loads far faster than many)."""
    out = np.empty(len(next(iter(columns.values()))), dtype=[(k, v.dtype) for k, v in columns.items()])
    for key, value in columns.items():
        out[key] = value
    return out


def _pack_strings(strings: list[str]) -> np.ndarray:
    return np.frombuffer("\x00".join(strings).encode(), np.uint8)


def save_graph(path: Path, graph: WalkGraph) -> None:
    arrays: dict[str, Any] = {
        "meta": np.frombuffer(json.dumps({**graph.meta, "version": FORMAT_VERSION}).encode(), np.uint8),
        "strings": _pack_strings(graph.strings),
    }
    for name in ARRAYS:
        arrays[name] = getattr(graph, name)
    tmp = path.with_name(path.name + ".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tmp.open("wb") as f:
            np.savez(f, **arrays)
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise MapError(f"cannot write map file {path}: {exc.strerror or exc}") from None


def load_graph(path: Path | str) -> WalkGraph:
    path = Path(path)
    if not path.is_file():
        raise MapError(f"map file not found: {path} (build it with `wayfinder map build FILE.osm.pbf`)")
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
        meta = json.loads(arrays.pop("meta").tobytes())
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise MapError(
            f"cannot read map file {path}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None
    if meta.get("version") != FORMAT_VERSION:
        raise MapError(f"map file {path} has format {meta.get('version')}, expected {FORMAT_VERSION}: rebuild it")
    strings = arrays.pop("strings").tobytes().decode().split("\x00")
    if set(arrays) != set(ARRAYS):
        raise MapError(f"map file {path} lacks {sorted(set(ARRAYS) - set(arrays))}: rebuild it")
    return WalkGraph(meta=meta, strings=strings, **arrays)


def haversine_m(lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> np.ndarray:
    """Great-circle distance; edge lengths are sums of these, so they are never shorter than the chord."""
    p1, p2 = np.radians(lat1), np.radians(lat2)
    a = np.sin((p2 - p1) / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(np.radians(np.subtract(lon2, lon1)) / 2) ** 2
    return 2.0 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))
