"""Routing engine: map build and load, numba compile and cache load, nearest vertex / nearest edge, and A*
queries (default profile) for walking-distance pairs (0.3-2 km straight line) and random pairs, on Monaco and
Helsinki (../shared/data/osm) and on a synthetic ~100k-vertex street grid (bench/street_grid.py). "astar" is
one A* between vertices; "route" is a whole request: snapping both ends, the weighted and the shortest search,
legs and instructions. Writes bench/results/routing.json and prints a table.

    .venv/bin/python -m bench.routing [--pairs 300]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from bench.common import percentiles_ms, write_results
from bench.street_grid import write_grid
from services.routing.mapbuild import build_map
from services.routing.profile import load_profile
from services.routing.search import Router
from wayfinder.domain.walk_graph import haversine_m, load_graph

OSM = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "osm"
WARM_UP = (
    "import time; t = time.perf_counter(); from services.routing import astar; astar.warm_up(); "
    "print(time.perf_counter() - t)"
)


def timed_ms(fn, *args, **kwargs) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return (time.perf_counter() - t0) * 1e3, out


def compile_s() -> dict:
    """The kernels' first compile in a fresh numba cache, then loading them from that cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = [
            float(
                subprocess.run(
                    [sys.executable, "-c", WARM_UP],
                    env=env,
                    check=True,
                    capture_output=True,
                    text=True,
                    cwd=Path(__file__).resolve().parents[1],
                ).stdout
            )
            for _ in range(2)
        ]
    return {"compile_s": round(runs[0], 2), "cache_load_s": round(runs[1], 2)}


def pairs(router: Router, rng: np.random.Generator, n: int, walking: bool) -> list[tuple[int, int]]:
    g = router.graph
    main = np.flatnonzero(router.component == np.bincount(router.component).argmax())
    x, y = g.local_xy(g.v_lat[main], g.v_lon[main])
    tree = cKDTree(np.column_stack([x, y]))
    out: list[tuple[int, int]] = []
    while len(out) < n:
        i = int(rng.integers(len(main)))
        if not walking:
            out.append((int(main[i]), int(main[rng.integers(len(main))])))
            continue
        near = np.array(tree.query_ball_point((x[i], y[i]), 2000.0), dtype=np.int64)
        near = near[np.hypot(x[near] - x[i], y[near] - y[i]) >= 300.0]
        if len(near):
            out.append((int(main[i]), int(main[rng.choice(near)])))
    return out


def bench_map(name: str, pbf: Path, out_dir: Path, n_pairs: int, keep_primary: bool = False) -> dict:
    build_ms, report = timed_ms(build_map, pbf, out_dir / f"{name}.graph.npz", keep_primary)
    load = [timed_ms(load_graph, report.out)[0] for _ in range(10)]
    init_ms, router = timed_ms(Router, load_graph(report.out))
    profile = load_profile("default")
    cost_ms, _ = timed_ms(router.costs, profile)
    g, rng = router.graph, np.random.default_rng(1)
    probe = rng.integers(g.n_vertices, size=2000)
    lat, lon = g.v_lat[probe] + rng.normal(0, 2e-4, 2000), g.v_lon[probe] + rng.normal(0, 2e-4, 2000)
    res = {
        "build_s": round(build_ms / 1e3, 2),
        "vertices": report.vertices,
        "edges": report.edges,
        "file_mb": round(report.size_bytes / 1e6, 2),
        "load": percentiles_ms(load),
        "largest_component_share": round(report.largest_component_share, 3),
        "router_init_ms": round(init_ms, 1),
        "profile_costs_ms": round(cost_ms, 2),
        "nearest_vertex": percentiles_ms(
            [timed_ms(router.index.nearest_vertex, a, b)[0] for a, b in zip(lat, lon, strict=True)]
        ),
        "nearest_edge": percentiles_ms([timed_ms(router.index.snap, a, b)[0] for a, b in zip(lat, lon, strict=True)]),
    }
    for kind, walking in (("walking", True), ("random", False)):
        chosen = pairs(router, rng, n_pairs, walking)
        res[f"astar_{kind}"] = percentiles_ms([timed_ms(router.vertex_cost, s, t, profile)[0] for s, t in chosen])
        if walking:
            detour = [
                router.vertex_cost(s, t) / float(haversine_m(g.v_lat[s], g.v_lon[s], g.v_lat[t], g.v_lon[t]))
                for s, t in chosen
            ]
            res["walking_detour_ratio_p50_p90"] = [round(float(q), 2) for q in np.percentile(detour, [50, 90])]
        res[f"route_{kind}"] = percentiles_ms(
            [
                timed_ms(router.route, (g.v_lat[s], g.v_lon[s]), (g.v_lat[t], g.v_lon[t]), profile=profile)[0]
                for s, t in chosen
            ]
        )
    return res


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=300)
    args = parser.parse_args()
    results: dict = {"numba": compile_s(), "maps": {}}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        sources = {
            "monaco": OSM / "monaco.osm.pbf",
            "monaco_keep_primary": OSM / "monaco.osm.pbf",
            "helsinki": OSM / "helsinki.osm.pbf",
            "grid_100k": write_grid(out / "grid_100k.osm.pbf"),
        }
        for name, pbf in sources.items():
            results["maps"][name] = bench_map(name, pbf, out, args.pairs, keep_primary=name.endswith("primary"))
    results["grid_100k_note"] = "synthetic 316 x 316 street grid (bench/street_grid.py), built through build_map"
    path = write_results("routing", results)
    print(f"numba: compile {results['numba']['compile_s']} s, cache load {results['numba']['cache_load_s']} s")
    head = (
        "map",
        "vertices",
        "edges",
        "build s",
        "MB",
        "load ms",
        "init ms",
        "NV us",
        "NE us",
        "A* walk p50/p95",
        "A* rand p50/p95",
        "route walk p50/p95",
        "detour p50/p90",
    )
    print(" | ".join(head))
    for name, r in results["maps"].items():
        print(
            " | ".join(
                [
                    name,
                    str(r["vertices"]),
                    str(r["edges"]),
                    str(r["build_s"]),
                    str(r["file_mb"]),
                    str(r["load"]["p50_ms"]),
                    str(r["router_init_ms"]),
                    f"{r['nearest_vertex']['p50_ms'] * 1e3:.0f}",
                    f"{r['nearest_edge']['p50_ms'] * 1e3:.0f}",
                    *(
                        f"{r[k]['p50_ms']}/{r[k]['p95_ms']} ms"
                        for k in ("astar_walking", "astar_random", "route_walking")
                    ),
                    "/".join(map(str, r["walking_detour_ratio_p50_p90"])),
                ]
            )
        )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
