"""Build the walking graph file from an OSM extract: keep the ways a blind pedestrian may walk (osm_tags),
compress them to vertices at way ends, shared nodes and crossing nodes (edges keep the OSM geometry between),
give crossing ways the tags of the crossing and signal nodes on them and the lanes, speed and name of the road
they cross, and write one .npz (wayfinder/domain/walk_graph.py). Pedestrians walk both ways of a oneway street, so
edges are undirected."""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from services.routing import osm_tags as t
from services.routing.osm_reader import RawMap, Road, WalkPiece, read_osm
from services.routing.sidewalks import add_sidewalks, carriageway_m
from wayfinder.domain.geo import LocalFrame, heading_of, wrap_deg
from wayfinder.domain.walk_graph import MapError, WalkGraph, csr_arcs, haversine_m, records, save_graph
from wayfinder.progress import Progress

ONE_WAY_AGREE_DEG = 45.0
MAPS_DIR = Path(__file__).resolve().parents[2] / "maps"
OSM_SUFFIXES = (".osm.pbf", ".osm.gz", ".osm.bz2", ".pbf", ".osm")  # the extract names osmium reads, longest first
EDGE_DTYPES = {
    "highway": np.uint8,
    "footway": np.uint8,
    "sidewalk": np.uint8,
    "crossing": np.uint8,
    "signals": np.int8,
    "sound": np.int8,
    "vibration": np.int8,
    "tactile": np.int8,
    "lit": np.int8,
    "handrail": np.int8,
    "paved": np.int8,
    "underground": np.int8,
    "maxspeed_kmh": np.float32,
    "lanes": np.float32,
    "width_m": np.float32,
    "carriageway_m": np.float32,
    "step_count": np.float32,
    "crossed_lanes": np.float32,
    "crossed_maxspeed_kmh": np.float32,
    "crossed_traffic_deg": np.float32,  # a one-way road's traffic heading over the crossing, NaN both ways / unknown
    "crossing_share": np.float32,
    "way_id": np.int64,
    **{k: np.int32 for k in ("crossing_type", "crossed_name", *t.EDGE_TEXT_TAGS)},
}
VERTEX_DEFAULTS = {
    "crossing": (np.uint8, 0),
    "crossing_type": (np.int32, 0),
    "signals": (np.int8, -1),
    "sound": (np.int8, -1),
    "vibration": (np.int8, -1),
    "tactile": (np.int8, -1),
    "kerb": (np.int32, 0),
    "crossed_name": (np.int32, 0),
    "crossed_traffic_deg": (np.float32, np.nan),
}

__all__ = ["MapBuildReport", "MapError", "build_map", "default_output"]


@dataclass(frozen=True)
class MapBuildReport:
    source: Path
    out: Path
    vertices: int
    edges: int
    places: int
    walkable_ways: int
    dropped_ways: int
    length_km: float
    largest_component_share: float
    seconds: float
    size_bytes: int


def default_output(pbf: Path) -> Path:
    """maps/<stem>.graph.npz, the stem without its OSM_SUFFIXES (x.osm.gz gives x.graph.npz)."""
    stem = next((pbf.name[: -len(s)] for s in OSM_SUFFIXES if pbf.name.endswith(s)), pbf.stem)
    return MAPS_DIR / f"{stem}.graph.npz"


class _Strings:
    def __init__(self) -> None:
        self.ids: dict[str, int] = {"": 0}

    def __call__(self, text: str | None) -> int:
        return self.ids.setdefault(text or "", len(self.ids))


def _crossing_tags(piece: WalkPiece, nodes: dict[int, dict[str, str]]) -> dict[str, str]:
    """A crossing way's tags, gaps filled from the crossing, signal and kerb nodes on it."""
    merged: dict[str, str] = {}
    for ref in piece.refs:
        for key, value in nodes.get(int(ref), {}).items():
            if key == "highway" and value == "traffic_signals":
                merged.setdefault("crossing:signals", "yes")
            elif key not in ("highway", "name"):
                merged.setdefault(key, value)
    return {**merged, **piece.tags}


def _crossing_attrs(tags: dict[str, str], crossing: bool, strings: _Strings) -> dict[str, int]:
    kind = t.crossing_type(tags) if crossing else ""
    signals = t.tri(tags.get("crossing:signals"))
    if crossing and signals == -1 and kind:
        signals = int(kind in t.SIGNALISED)
    return {
        "crossing": t.code(t.CROSSINGS, t.crossing_control(kind, signals)) if crossing else 0,
        "crossing_type": strings(kind),
        "signals": signals if crossing else -1,
        "sound": t.tri(tags.get("traffic_signals:sound")),
        "vibration": t.tri(tags.get("traffic_signals:vibration")),
        "tactile": t.tri(tags.get("tactile_paving")),
        "kerb": strings(tags.get("kerb")),
    }


def _way_attrs(piece: WalkPiece, raw: RawMap, crossed: dict, strings: _Strings) -> dict[str, float]:
    crossing = t.is_crossing_way(piece.tags)
    tags = _crossing_tags(piece, raw.nodes) if crossing else piece.tags
    hits = [crossed[int(r)] for r in piece.refs if int(r) in crossed] if crossing else []
    return {
        **{k: strings(tags.get(k)) for k in t.EDGE_TEXT_TAGS},
        **_crossing_attrs(tags, crossing, strings),
        "highway": t.code(t.HIGHWAYS, tags.get("highway")),
        "footway": t.code(t.FOOTWAYS, t.footway(tags)),
        "sidewalk": t.code(t.SIDEWALKS, t.sidewalk(tags)),
        "lit": t.tri(tags.get("lit")),
        "handrail": t.handrail(tags),
        "paved": t.paved(tags.get("surface")),
        "underground": int(t.underground(tags)),
        "maxspeed_kmh": t.maxspeed_kmh(tags.get("maxspeed")),
        "lanes": t.number(tags.get("lanes")),
        "width_m": t.number(tags.get("width")),
        "carriageway_m": carriageway_m(tags) if tags.get("highway") in t.ROAD_HIGHWAYS else np.nan,
        "step_count": t.number(tags.get("step_count")),
        "crossed_lanes": max((h[0] for h in hits), default=np.nan),
        "crossed_maxspeed_kmh": max((h[1] for h in hits), default=np.nan),
        "crossed_name": strings(next((h[2] for h in hits if h[2]), "")),
        "crossed_traffic_deg": _one_way_heading_deg([h[3] for h in hits]),
        "way_id": piece.way_id,
    }


def _crossed_roads(raw: RawMap, node_ids: np.ndarray) -> dict[int, tuple[float, float, str, float]]:
    """Per node: the most lanes and the highest speed of the roads through it, a road name, and the compass heading
    of their traffic where all of it goes one way (NaN: both ways, or not known)."""
    crossed: dict[int, tuple[float, float, str]] = {}
    traffic: dict[int, list[float]] = {}
    for road in raw.roads:
        for i in np.flatnonzero(_member(node_ids, road.refs)):
            ref = int(road.refs[i])
            lanes, speed, name = crossed.get(ref, (np.nan, np.nan, ""))
            crossed[ref] = (np.fmax(lanes, road.lanes), np.fmax(speed, road.maxspeed_kmh), name or road.name)
            traffic.setdefault(ref, []).append(_traffic_heading_deg(road, int(i)))
    return {ref: (*attrs, _one_way_heading_deg(traffic[ref])) for ref, attrs in crossed.items()}


def _traffic_heading_deg(road: Road, i: int) -> float:
    """The compass heading of a one-way road's traffic at its node i (from the nodes either side), else NaN."""
    if road.oneway == 0:
        return np.nan
    a, b = max(i - 1, 0), min(i + 1, len(road.refs) - 1)
    dx, dy = LocalFrame(float(road.lat[a]), float(road.lon[a])).to_xy(float(road.lat[b]), float(road.lon[b]))
    if not math.hypot(dx, dy) > 0:  # NaN where a neighbour lies outside the extract
        return np.nan
    return (heading_of(dx, dy) + (180.0 if road.oneway < 0 else 0.0)) % 360.0


def _one_way_heading_deg(headings: list[float]) -> float:
    """The heading of all the traffic through a place, when it all goes about one way (within ONE_WAY_AGREE_DEG):
    a two-way road, or one-way roads going different ways (a dual carriageway's two halves), give NaN."""
    if not headings or any(math.isnan(h) for h in headings):
        return np.nan
    return headings[0] if all(abs(wrap_deg(h - headings[0])) <= ONE_WAY_AGREE_DEG for h in headings) else np.nan


def _member(sorted_ids: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """np.isin for a sorted table, without re-sorting it on every call."""
    i = np.minimum(np.searchsorted(sorted_ids, ids), len(sorted_ids) - 1)
    return sorted_ids[i] == ids if len(sorted_ids) else np.zeros(len(ids), bool)


def build_map(
    pbf: Path, out: Path | None = None, keep_primary: bool = False, progress: Progress | None = None
) -> MapBuildReport:
    """Build the graph file (default maps/<stem>.graph.npz); keep_primary: see osm_tags.walkable; `progress`
    counts the OSM objects read."""
    start = time.perf_counter()
    pbf, out = Path(pbf), Path(out) if out else default_output(Path(pbf))
    if out.is_dir():
        raise MapError(f"cannot write map file {out}: a directory (name the file: {out / default_output(pbf).name})")
    raw = read_osm(pbf, keep_primary, progress)
    if not raw.pieces:
        raise MapError(f"no walkable ways in {pbf} (ways read: {raw.way_count}, nodes read: {raw.node_count})")
    graph = add_sidewalks(_compress(raw, _Strings()))
    graph.meta.update(source=pbf.name, keep_primary=keep_primary)
    save_graph(out, graph)
    labels = connected_components(
        coo_matrix((np.ones(graph.n_edges), (graph.e_u, graph.e_v)), shape=(graph.n_vertices,) * 2), directed=False
    )[1]
    return MapBuildReport(
        pbf,
        out,
        graph.n_vertices,
        graph.n_edges,
        len(graph.places),
        len({p.way_id for p in raw.pieces}),
        raw.dropped_ways,
        float(graph.e_len.sum()) / 1000,
        float(np.bincount(labels).max() / graph.n_vertices),
        time.perf_counter() - start,
        out.stat().st_size,
    )


def _compress(raw: RawMap, strings: _Strings) -> WalkGraph:
    all_refs = np.concatenate([p.refs for p in raw.pieces])
    uniq, first, counts = np.unique(all_refs, return_index=True, return_counts=True)
    crossing_nodes = np.array(sorted(r for r, tags in raw.nodes.items() if t.is_crossing_node(tags)), np.int64)
    ends = np.concatenate([p.refs[[0, -1]] for p in raw.pieces])
    vertex_ids = np.unique(np.concatenate([uniq[counts >= 2], ends, crossing_nodes[_member(uniq, crossing_nodes)]]))
    crossing_refs = [p.refs for p in raw.pieces if t.is_crossing_way(p.tags)]
    crossed = _crossed_roads(raw, np.unique(np.concatenate([crossing_nodes, *crossing_refs])))
    edges: dict[str, list] = {k: [] for k in ("u", "v", "len", "lat", "lon", "osm", *EDGE_DTYPES)}
    for piece in raw.pieces:
        attrs = _way_attrs(piece, raw, crossed, strings)
        cum = np.concatenate(
            [[0.0], np.cumsum(haversine_m(piece.lat[:-1], piece.lon[:-1], piece.lat[1:], piece.lon[1:]))]
        )
        splits = np.flatnonzero(_member(vertex_ids, piece.refs))
        loops = [
            (i + j) // 2 for i, j in itertools.pairwise(splits) if piece.refs[i] == piece.refs[j]
        ]  # a loop with no vertex inside gets one in its middle
        if loops:
            splits = np.union1d(splits, loops)
            vertex_ids = np.union1d(vertex_ids, piece.refs[loops])
        for i, j in itertools.pairwise(splits):
            for key, value in (
                ("u", piece.refs[i]),
                ("v", piece.refs[j]),
                ("len", cum[j] - cum[i]),
                ("lat", piece.lat[i : j + 1]),
                ("lon", piece.lon[i : j + 1]),
                ("osm", piece.refs[i : j + 1]),
            ):
                edges[key].append(value)
            for key, value in attrs.items():
                edges[key].append(value)
            edges["crossing_share"].append((cum[j] - cum[i]) / cum[-1] if attrs["crossing"] else 0.0)
    return _assemble(raw, strings, edges, vertex_ids, uniq, first, crossed)


def _assemble(
    raw: RawMap,
    strings: _Strings,
    edges: dict[str, list],
    vertex_ids: np.ndarray,
    uniq: np.ndarray,
    first: np.ndarray,
    crossed: dict,
) -> WalkGraph:
    lat = np.concatenate([p.lat for p in raw.pieces])[first[np.searchsorted(uniq, vertex_ids)]]
    lon = np.concatenate([p.lon for p in raw.pieces])[first[np.searchsorted(uniq, vertex_ids)]]
    e_u = np.searchsorted(vertex_ids, np.array(edges["u"], np.int64)).astype(np.int32)
    e_v = np.searchsorted(vertex_ids, np.array(edges["v"], np.int64)).astype(np.int32)
    vertex = {k: np.full(len(vertex_ids), fill, dtype) for k, (dtype, fill) in VERTEX_DEFAULTS.items()}
    for ref, tags in raw.nodes.items():
        i = int(np.searchsorted(vertex_ids, ref))
        if i < len(vertex_ids) and vertex_ids[i] == ref and t.is_crossing_node(tags):
            for key, value in _crossing_attrs(tags, True, strings).items():
                vertex[key][i] = value
            _, _, name, traffic_deg = crossed.get(ref, (np.nan, np.nan, "", np.nan))
            vertex["crossed_name"][i], vertex["crossed_traffic_deg"][i] = strings(name), traffic_deg
    sizes = np.array([len(g) for g in edges["lat"]])
    frame = ((float(lat.min()) + float(lat.max())) / 2, (float(lon.min()) + float(lon.max())) / 2)
    places = records(
        {
            "name": np.array([strings(p[0]) for p in raw.places], np.int32),
            "kind": np.array([strings(p[1]) for p in raw.places], np.int32),
            "lat": np.array([p[2] for p in raw.places], np.float64),
            "lon": np.array([p[3] for p in raw.places], np.float64),
        }
    )
    return WalkGraph(
        meta={
            "frame": frame,
            "tables": {"highway": t.HIGHWAYS, "sidewalk": t.SIDEWALKS, "footway": t.FOOTWAYS, "crossing": t.CROSSINGS},
        },
        v_lat=lat,
        v_lon=lon,
        v_osm=vertex_ids,
        vertex=records(vertex),
        e_u=e_u,
        e_v=e_v,
        e_len=np.array(edges["len"], np.float64),
        edge=records({k: np.array(edges[k], dtype) for k, dtype in EDGE_DTYPES.items()}),
        g_ptr=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        g_lat=np.concatenate(edges["lat"]),
        g_lon=np.concatenate(edges["lon"]),
        g_osm=np.concatenate(edges["osm"]),
        **dict(zip(("indptr", "heads", "arc_edge"), csr_arcs(len(vertex_ids), e_u, e_v), strict=True)),
        places=places,
        strings=list(strings.ids),
    )
