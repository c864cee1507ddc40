"""Chatter on a recorded walk, open loop (issue 16 item 3): the cues of a `wayfinder demo` recording scored against
the recorded truth as services/sim/chatter.py and the evaluation's cue table score them, beside the cues today's
guidance gives for the same recorded inputs (replayed as tests/replay/harness.py does). The walker's path is the
recorded one, so a guidance change shows what it changes in minutes instead of a 10-minute closed-loop eval (the
walker would react to other cues: the closed loop stays `wayfinder eval`'s).

    .venv/bin/python -m bench.chatter_replay recordings/eval-X.mcap straight_sidewalk [--dump cues.jsonl]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from services.guidance import service as guidance_service
from services.guidance.commands import load_profile
from services.guidance.decide import Guidance
from services.sim import chatter as chatter_mod
from services.sim import scenario as scenarios
from services.sim.evaluation import Evaluation, is_warning
from services.sim.simulation import HEAD_SWAY_DEG, HEAD_SWAY_HZ, RigConfig, Simulation
from wayfinder.domain.geo import wrap_deg
from wayfinder.mcap_log import read
from wayfinder.msgs import audio_pb2

INPUTS = ("depth.obstacles", "depth.grid", "detection.obstacles", "sonar.ranges", "routing.guidance")


class Scorer:
    """The chatter counts and the cue table for one stream of cues over the recorded truth."""

    def __init__(self, sim: Simulation) -> None:
        self.sim = sim
        self.chatter = chatter_mod.Chatter(sim.layout)
        self.evaluation = Evaluation(0.0, sim.layout)  # its cue table, scored as the simulator scores it

    def truth(self, grid, t_s: float, clear: bool) -> None:
        self.chatter.truth(grid, t_s, clear)
        self.evaluation.truth_frame(grid, t_s)

    def cue(self, cue: audio_pb2.Cue, t_s: float) -> None:
        self.evaluation.cue(cue, t_s, None)
        if not is_warning(cue):
            return
        kerb = self.sim.level_change(cue) if chatter_mod.is_kerb_cue(cue) else None
        self.chatter.cue(cue, t_s, kerb, self.sim.echo_beyond_grid_m(cue))

    def report(self) -> dict:
        table = self.evaluation.cue_table.report()
        worst = max((v for row in table["bins"] for v in row["false_warning_rate"] if v is not None), default=None)
        return {"chatter": self.chatter.report(), "cue_table_worst_false_rate": worst, "cue_table": table}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("recording")
    ap.add_argument("scenario")
    ap.add_argument("--profile", default="default")
    ap.add_argument("--dump", help="the replayed cues, one JSON line each")
    ap.add_argument("--explain", action="store_true", help="print each false replayed cue with what guidance had")
    args = ap.parse_args()
    sim = Simulation(scenarios.load(args.scenario), RigConfig())
    by_id = {t.id: t for t in sim.world.things}
    msgs = [(rec, rec.topic.msg.FromString(rec.payload)) for rec in read(Path(args.recording))]
    origin = next(m.header.stamp_ns - round(m.sim_time_s * 1e9) for r, m in msgs if r.topic.name == "sim.clock")
    recorded, replayed = Scorer(sim), Scorer(sim)
    # Guidance runs on the simulator's clock (wayfinder/clock.py, clock=sim): now is the newest sim.clock heard.
    clock_ns = origin
    g = Guidance(load_profile(args.profile), start_ns=origin)
    period = round(1e9 / guidance_service.Settings().tick_hz)
    handlers = g.inputs()
    dump = open(args.dump, "w") if args.dump else None
    pose = objects = None
    next_tick = None

    def sim_t(now_ns: int) -> float:
        return (now_ns - origin) / 1e9

    def place(t_s: float) -> None:
        """The simulation put where the recorded truth has the walker and the things at t_s."""
        sim.t_s = t_s
        w = sim.walker
        w.x_m, w.y_m, w.heading_deg = pose.x_m, pose.y_m, pose.heading_deg
        sway = HEAD_SWAY_DEG * math.sin(2 * math.pi * HEAD_SWAY_HZ * t_s)
        w.head_yaw_deg = wrap_deg(pose.head_yaw_deg - sway)
        w.speed_mps = 0.0  # no bob: the recorded head yaw has the rest
        there = {o.id: o for o in objects.objects} if objects is not None else {}
        for tid, t in by_id.items():
            o = there.get(tid)
            t.moving = False
            if o is None:
                t.x_m, t.y_m = 1e6, 1e6
            else:
                t.x_m, t.y_m, t.yaw_deg = o.x_m, o.y_m, o.yaw_deg

    latest: dict[str, object] = {}

    def tick(now: int) -> None:
        for cue in g.tick(now):
            if pose is not None:
                before = replayed.chatter.false
                replayed.cue(cue, sim_t(now))
                if args.explain and replayed.chatter.false > before:
                    explain(cue, sim_t(now))
            if dump is not None:
                dump.write(
                    json.dumps(
                        {
                            "t_s": round(sim_t(now), 3),
                            "kind": cue.kind,
                            "reason": cue.reason,
                            "text": cue.text,
                            "az": round(cue.azimuth_deg, 1),
                            "d": round(cue.distance_m, 2),
                            "prio": cue.priority,
                        }
                    )
                    + "\n"
                )

    def explain(cue: audio_pb2.Cue, t_s: float) -> None:
        tick = replayed.chatter._ticks[-1] if replayed.chatter._ticks else None
        truth = {s: round(r, 2) for s, r in sorted(tick.nearest.items())} if tick else {}
        dep = latest.get("depth.obstacles")
        det = latest.get("detection.obstacles")
        son = latest.get("sonar.ranges")
        vision = [(round(o.bearing_deg), round(o.range_m, 2), o.label) for o in dep.obstacles] if dep else None
        tracked = (
            [(round(o.bearing_deg), round(o.range_m, 2), o.label, o.moving) for o in det.obstacles] if det else None
        )
        echoes = [(round(r.azimuth_deg), round(r.range_m, 2)) for r in son.readings if r.valid] if son else None
        print(f"FALSE t={t_s:.1f} az={cue.azimuth_deg:+.0f} d={cue.distance_m:.2f} {cue.reason!r} {cue.text!r}")
        print(f"      truth nearest per sector {truth}; depth {vision}; detection {tracked}; sonar {echoes}")

    for rec, msg in msgs:
        name = rec.topic.name
        if name == "sim.clock":
            clock_ns = max(clock_ns, msg.header.stamp_ns)
            continue
        if name in handlers:
            latest[name] = msg
            now = clock_ns
            if next_tick is None:
                next_tick = now + period
            while next_tick <= now:
                tick(next_tick)
                next_tick += period
            handler, warn_now = handlers[name]
            handler(msg, now)
            if warn_now:
                tick(now)
        elif name == "sim.truth.pose":
            pose = msg
        elif name == "sim.truth.objects":
            objects = msg
        elif name == "sim.truth.grid" and pose is not None:
            t = sim_t(msg.header.stamp_ns)
            place(t)
            clear = sim.corridor_clear()
            recorded.truth(msg, t, clear)
            replayed.truth(msg, t, clear)
        elif name == "guidance.cue" and pose is not None:
            recorded.cue(msg, sim_t(clock_ns))
    out = {"recorded": recorded.report(), "replayed": replayed.report()}
    for k in out:
        c = out[k]["chatter"]
        print(f"{k:>9}: {chatter_mod.chatter_line(c)}; worst cue-table bin {out[k]['cue_table_worst_false_rate']}")
        print(f"{'':>11}false kinds {c['false_cue_kinds']}")
    for k, v in out.items():
        rows = v["cue_table"]["bins"]
        print(f"{k:>9}: cue-table false rate by sector (0-2 m, 2-4 m):", [r["false_warning_rate"] for r in rows])
        print(f"{'':>11}cue-table recall by sector:", [r["recall"] for r in rows])


if __name__ == "__main__":
    main()
