"""A stand-in for the simulator service in `wayfinder eval`'s tests (`python -m tests.fake_sim`): it walks no world,
it only keeps the simulated clock, at twice real time, and ends its walk as its scenario's name says: `finishes`
(writes a report at duration_s), `stalls` (its clock stands still halfway; stopped, it writes a report), `dies`
(exits 3 halfway, writing nothing); `seed_2_dies` dies as seed 2 of a series and finishes as any other."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from services.sim import scenario as scenarios
from wayfinder import registry, service
from wayfinder.msgs import truth_pb2
from wayfinder.service import Service
from wayfinder.settings import StrictModel

STEP_S = 0.01
DIED = 3


class Settings(StrictModel):
    scenario: str
    speed: float = 1.0
    report: Path | None = None
    seed: int | None = None


def behaviour(name: str, seed: int | None) -> str:
    if name == "seed_2_dies":
        return "dies" if seed == 2 else "finishes"
    return name


def main(svc: Service, settings: Settings) -> None:
    scenario = scenarios.load(settings.scenario)
    does = behaviour(scenario.name, settings.seed)
    clock = svc.publisher(registry.topic("sim.clock"))
    svc.ready()
    t_s = 0.0
    while t_s < scenario.duration_s and not svc.stop.is_set():
        halfway = t_s >= scenario.duration_s / 2
        if does == "dies" and halfway:
            os._exit(DIED)
        if not (does == "stalls" and halfway):
            t_s += STEP_S
        clock.put(truth_pb2.SimClock(sim_time_s=t_s))
        svc.stop.wait(STEP_S / 2)
    report = {
        "scenario": scenario.name,
        "sim_time_s": round(t_s, 2),
        "seed": settings.seed,
        "arrived": t_s >= scenario.duration_s,
        "time_s": round(t_s, 2),
        "path_to_route_ratio": 1.0,
        "collisions": 0,
        "falls": 0,
        "pedestrian_surface_share": 1.0,
        "warnings_per_minute": 0.0,
        "cue_latency_ms": {"count": 0},
        "error": None,
    }
    assert settings.report is not None
    settings.report.write_text(json.dumps(report))


if __name__ == "__main__":
    sys.exit(service.run("sim", sys.modules[__name__]))
