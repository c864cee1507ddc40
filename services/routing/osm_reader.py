"""One pass over an OSM extract (.osm.pbf or .osm XML) with pyosmium: the walkable ways with their node ids and
locations, the tags of crossing, signal and kerb nodes, the node ids, lanes, speed and name of every road (so a
crossing knows what it crosses, even a road pedestrians may not walk along), and named places: points of interest
(nodes and closed ways) and street names, including streets the filter drops (a destination snaps to the
nearest walkable edge)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import osmium

from services.routing import osm_tags
from wayfinder.domain.walk_graph import MapError
from wayfinder.progress import Progress

POI_KEYS = ("amenity", "shop", "tourism", "leisure", "public_transport", "historic", "office", "healthcare", "craft")
PROGRESS_EVERY = 4096  # objects read between progress updates (an update per object would slow the pass)
STATION_RAILWAYS = frozenset({"station", "halt", "tram_stop", "subway_entrance"})
WAY_TAGS = (
    "highway",
    "footway",
    "sidewalk",
    "sidewalk:both",
    "sidewalk:left",
    "sidewalk:right",
    "maxspeed",
    "lanes",
    "oneway",
    "tunnel",
    "surface",
    "smoothness",
    "incline",
    "width",
    "step_count",
    "handrail",
    "handrail:left",
    "handrail:right",
    "handrail:center",
    "lit",
    "crossing",
    "crossing:signals",
    "crossing_ref",
    "crossing:markings",
    "traffic_signals:sound",
    "traffic_signals:vibration",
    "tactile_paving",
    "kerb",
    "name",
    "foot",
    "access",
)


@dataclass
class WalkPiece:
    """A walkable way, or the part of one whose node locations are all in the extract."""

    way_id: int
    tags: dict[str, str]
    refs: np.ndarray  # int64 node ids
    lat: np.ndarray
    lon: np.ndarray


@dataclass
class Road:
    refs: np.ndarray
    lanes: float
    maxspeed_kmh: float
    name: str
    oneway: int  # 1: traffic only in the way's direction, -1: only against it, 0: both ways
    lat: np.ndarray  # per node, NaN where the extract lacks its location
    lon: np.ndarray


@dataclass
class RawMap:
    pieces: list[WalkPiece] = field(default_factory=list)
    nodes: dict[int, dict[str, str]] = field(default_factory=dict)  # crossing / signal / kerb node tags
    roads: list[Road] = field(default_factory=list)
    places: list[tuple[str, str, float, float]] = field(default_factory=list)  # name, kind, lat, lon
    dropped_ways: int = 0
    node_count: int = 0  # every node and way read, walkable or not
    way_count: int = 0


def poi_kind(tags: osmium.osm.TagList) -> str | None:
    for key in POI_KEYS:
        if key in tags:
            return f"{key}={tags[key]}"
    if tags.get("railway") in STATION_RAILWAYS:
        return f"railway={tags['railway']}"
    if tags.get("highway") == "bus_stop":
        return "highway=bus_stop"
    return None


def _is_special_node(tags: osmium.osm.TagList) -> bool:
    return tags.get("highway") in ("crossing", "traffic_signals") or "crossing" in tags or "kerb" in tags


def _way_coords(way: osmium.osm.Way) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    refs = np.fromiter((n.ref for n in way.nodes), np.int64)
    coords = [(n.lat, n.lon) if n.location.valid() else (np.nan, np.nan) for n in way.nodes]
    latlon = np.array(coords, np.float64).reshape(-1, 2)
    return refs, latlon[:, 0], latlon[:, 1]


def _valid_runs(refs: np.ndarray, lat: np.ndarray, lon: np.ndarray):
    """Runs of consecutive nodes with locations (an extract may cut a way), repeated nodes dropped."""
    keep = np.concatenate([[True], refs[1:] != refs[:-1]])
    refs, lat, lon = refs[keep], lat[keep], lon[keep]
    valid = ~np.isnan(lat)
    bounds = np.flatnonzero(np.diff(np.concatenate([[0], valid.astype(np.int8), [0]])))
    for start, stop in zip(bounds[::2], bounds[1::2], strict=True):
        if stop - start >= 2:
            yield refs[start:stop], lat[start:stop], lon[start:stop]


def read_osm(path: Path, keep_primary: bool = False, progress: Progress | None = None) -> RawMap:
    """The extract's walkable ways, roads, special nodes and places; `progress` counts the objects read."""
    if not path.is_file():
        raise MapError(f"OSM file not found: {path}")
    raw = RawMap()
    try:
        for obj in osmium.FileProcessor(str(path), osmium.osm.NODE | osmium.osm.WAY).with_locations():
            if obj.is_node():
                raw.node_count += 1
                _read_node(raw, obj)
            else:
                raw.way_count += 1
                _read_way(raw, obj, keep_primary)
            if progress is not None and (raw.node_count + raw.way_count) % PROGRESS_EVERY == 0:
                _read_so_far(progress, raw)
    except RuntimeError as exc:  # libosmium's io, pbf, xml and gzip errors all reach Python as RuntimeError
        raise MapError(f"cannot read {path} as OSM: {str(exc).splitlines()[0]}") from None
    if progress is not None:
        _read_so_far(progress, raw)
    return raw


def _read_so_far(progress: Progress, raw: RawMap) -> None:
    progress.update(raw.node_count + raw.way_count, f"{raw.node_count:,} nodes and {raw.way_count:,} ways")


def _read_node(raw: RawMap, node: osmium.osm.Node) -> None:
    tags = node.tags
    if not len(tags):
        return
    if _is_special_node(tags):
        raw.nodes[node.id] = {k: tags[k] for k in osm_tags.NODE_TAGS if k in tags}
    kind = poi_kind(tags) if "name" in tags else None
    if kind and node.location.valid():
        raw.places.append((tags["name"], kind, node.location.lat, node.location.lon))


def _read_way(raw: RawMap, way: osmium.osm.Way, keep_primary: bool) -> None:
    tags = way.tags
    highway = tags.get("highway")
    if highway is None:
        kind = poi_kind(tags) if "name" in tags and way.is_closed() else None
        if kind:
            _, lat, lon = _way_coords(way)
            if not np.isnan(lat).all():
                raw.places.append((tags["name"], kind, float(np.nanmean(lat[1:])), float(np.nanmean(lon[1:]))))
        return
    refs, lat, lon = _way_coords(way)
    name = tags.get("name", "")
    if highway in osm_tags.ROAD_HIGHWAYS:
        lanes, speed = osm_tags.number(tags.get("lanes")), osm_tags.maxspeed_kmh(tags.get("maxspeed"))
        raw.roads.append(Road(refs, lanes, speed, name, osm_tags.oneway(tags), lat, lon))
    if name and highway not in osm_tags.NEVER_HIGHWAYS:
        ok = ~np.isnan(lat)
        raw.places.extend((name, "street", float(a), float(b)) for a, b in zip(lat[ok], lon[ok], strict=True))
    if not osm_tags.walkable(tags, keep_primary):
        raw.dropped_ways += 1
        return
    kept = {k: tags[k] for k in WAY_TAGS if k in tags}
    raw.pieces.extend(WalkPiece(way.id, kept, *run) for run in _valid_runs(refs, lat, lon))
