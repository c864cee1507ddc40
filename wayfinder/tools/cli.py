"""The `wayfinder` command."""

from __future__ import annotations

import argparse
import glob
import importlib
import json
import math
import os
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from google.protobuf.json_format import MessageToDict

from wayfinder import settings
from wayfinder.settings import RuntimeSettings, SettingsError
from wayfinder.tools import compose, protogen

DEFAULT_ROUTER_PORT = 7447
STATUS_CONNECT_TIMEOUT_MS = 2000
# A healthcheck waits this long for the service's 1 Hz health: a hung service publishes none.
CHECK_WAIT_S = 2.5


def _runtime(mode: str | None = None) -> RuntimeSettings:
    from wayfinder import registry

    runtime = settings.load(RuntimeSettings, None, known_scopes=registry.SERVICES)
    return runtime.model_copy(update={"zenoh_mode": mode}) if mode else runtime


def run_service(name: str, overrides: Sequence[str]) -> int:
    """`wayfinder run <name>`: the registry names the services, each in services/<name>/service.py."""
    from wayfinder import registry, service

    if name not in registry.SERVICES:
        raise SettingsError(f"unknown service {name!r} (known: {', '.join(sorted(registry.SERVICES))})")
    return service.run(name, importlib.import_module(f"services.{name}.service"), overrides)


def cmd_run(args: argparse.Namespace) -> int:
    return run_service(args.service, args.set)


def cmd_up(args: argparse.Namespace) -> int:
    from wayfinder.tools.launcher import Launcher

    variables = {
        **compose.ONE_MACHINE,
        **os.environ,
        "WAYFINDER_ROUTER_PORT": str(args.port),
        "WAYFINDER_BIND": "127.0.0.1",
    }
    if "sim" in args.profile or any(item.partition("=")[2] == "sim" for item in args.replace):
        variables["WAYFINDER_CLOCK"] = "sim"  # the simulator stands in: its clock is everyone's
    specs = compose.select(compose.load(args.compose, variables), args.profile, args.replace)
    if not specs:
        raise SettingsError("no services selected")
    print("wayfinder up: " + ", ".join(s.name for s in specs), flush=True)
    bus = _runtime().model_copy(
        update={"rig": variables.get("WAYFINDER_RIG") or "rig0", "zenoh_connect": [f"tcp/127.0.0.1:{args.port}"]}
    )
    return Launcher(specs, bus=bus).run_until_signalled()


def cmd_status(args: argparse.Namespace) -> int:
    import zenoh

    from wayfinder.bus import zenoh_config
    from wayfinder.tools.status import check, collect, format_table, own_router_endpoints

    runtime = _runtime("client")
    if args.check == "router" or not runtime.zenoh_connect:
        # The router's own environment (its healthcheck), where WF_ZENOH_CONNECT is the other host's router or none:
        # the router this host runs, where it listens. A router is healthy when it takes a session.
        own = own_router_endpoints(runtime.zenoh_listen or [])
        runtime = runtime.model_copy(update={"zenoh_connect": own, "zenoh_listen": []})  # not its port: the router's
    # A healthcheck runs in its service's container, which holds that role's certificate only.
    config = zenoh_config(runtime, role=args.check)
    config.insert_json5("connect/timeout_ms", str(STATUS_CONNECT_TIMEOUT_MS))  # a tool must not hang
    try:
        session = zenoh.open(config)
    except zenoh.ZError:
        endpoints = ", ".join(json.loads(config.get_json("connect/endpoints")))
        print(f"wayfinder status: no router at {endpoints}", file=sys.stderr)
        return 1
    with session:
        if args.check:
            problem = check(session, runtime.rig, args.check, max(args.wait, CHECK_WAIT_S))
            if problem:
                print(f"wayfinder status: {problem}", file=sys.stderr)
            return 1 if problem else 0
        views = collect(session, runtime.rig, args.wait)
    if args.json:
        print(
            json.dumps(
                [
                    {"service": v.name, "alive": v.alive, "health": MessageToDict(v.health) if v.health else None}
                    for v in views
                ]
            )
        )
    else:
        print(format_table(views) if views else f"no services alive on rig {runtime.rig}")
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    overrides = [f"output={args.output}"] + ([f"topics={args.topics}"] if args.topics else [])
    return run_service("recorder", overrides)


def _rate(text: str) -> float | None:
    """--rate: a positive factor on real time, or None for 'max'."""
    try:
        rate = None if text == "max" else float(text)
    except ValueError:
        rate = math.nan
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise SettingsError(f"bad --rate {text!r}: a positive number or 'max'")
    return rate


def _topic_names(text: str) -> list[str]:
    from wayfinder import registry

    names = [t.strip() for t in text.split(",") if t.strip()]
    unknown = [n for n in names if n not in {t.name for t in registry.TOPICS}]
    if unknown:
        raise SettingsError(f"bad --topics: no topic named {', '.join(unknown)} in the registry (wayfinder topics)")
    return names


def cmd_replay(args: argparse.Namespace) -> int:
    from wayfinder import logs
    from wayfinder.bus import Bus
    from wayfinder.mcap_log import RecordingError
    from wayfinder.progress import Progress
    from wayfinder.service import stop_on_signals
    from wayfinder.tools.replay import recorded, replay

    runtime = _runtime()
    logs.setup("replay", runtime.log_format, runtime.log_level)
    rate = _rate(args.rate)
    try:
        messages = recorded(args.file, _topic_names(args.topics))
    except RecordingError as exc:
        raise SettingsError(str(exc)) from None
    bus = Bus(runtime, "replay")
    stop = threading.Event()
    try:
        with stop_on_signals(stop), Progress(f"replay {args.file.name}", len(messages), "messages") as progress:
            count = replay(bus, messages, rate, args.wait_subscribers, stop, progress)
    finally:
        bus.close()
    print(f"replayed {count} messages")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from wayfinder.domain.walk_graph import MapError
    from wayfinder.mcap_log import RecordingError
    from wayfinder.tools import report

    output = args.output or args.file.with_suffix(".html")
    map_path = args.map or (report.DEFAULT_MAP if report.DEFAULT_MAP.is_file() else None)
    try:
        walk = report.write(args.file, output, map_path)
    except (RecordingError, MapError) as exc:
        raise SettingsError(str(exc)) from None
    print(f"{output}: {walk.duration_s:.0f} s walk, {len(walk.cues)} cues, {len(walk.hazards)} true hazards")
    return 0


def cmd_topics(args: argparse.Namespace) -> int:
    from wayfinder import registry

    print(registry.markdown_table())
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from wayfinder.tools import evaluate

    return evaluate.demo(args.scenario, args.speed)


def cmd_eval(args: argparse.Namespace) -> int:
    from services.sim import scenario
    from wayfinder.tools import evaluate

    names = args.scenarios or scenario.all_names()
    reports = evaluate.run(names, args.speed, args.output, runs=args.runs, without=tuple(args.without))
    cut = {name: r["cut_reason"] for name, r in reports.items() if r["cut"]}
    for name, reason in cut.items():
        print(f"wayfinder eval: {name} cut short: {reason}", file=sys.stderr)
    return evaluate.EXIT_CUT if cut else 0


def cmd_calibrate_stereo(args: argparse.Namespace) -> int:
    from services.camera.calibration import CalibrationError, Rectifier, calibrate, rectified_row_error

    lefts, rights = (sorted(Path(p) for p in glob.glob(pattern)) for pattern in (args.left, args.right))
    cols, _, rows = args.board.partition("x")
    if not (cols.isdigit() and rows.isdigit()):
        raise SettingsError(f"bad --board {args.board!r}: inner corners as COLSxROWS, e.g. 9x6")
    board = (int(cols), int(rows))
    try:
        calib = calibrate(lefts, rights, board, args.square_mm / 1000)
    except CalibrationError as exc:
        raise SettingsError(str(exc)) from None
    calib.save(args.output)
    dy = rectified_row_error(Rectifier.from_calibration(calib), lefts, rights, board)
    print(
        f"{calib.pairs_used} of {len(lefts)} pairs, RMS reprojection {calib.rms_px:.3f} px, baseline "
        f"{calib.baseline_m * 1000:.1f} mm, rectified rows mean |dy| {dy:.3f} px; wrote {args.output}"
    )
    return 0


def cmd_map_build(args: argparse.Namespace) -> int:
    from services.routing.mapbuild import build_map
    from wayfinder.domain.walk_graph import MapError
    from wayfinder.progress import Progress

    try:
        with Progress(f"map build {args.pbf.name}", unit="OSM objects read") as progress:
            r = build_map(args.pbf, args.output, keep_primary=args.keep_primary, progress=progress)
    except MapError as exc:
        raise SettingsError(str(exc)) from None
    print(
        f"{r.source}: {r.walkable_ways} walkable ways kept, {r.dropped_ways} dropped; {r.vertices} vertices, "
        f"{r.edges} edges, {r.length_km:.1f} km, {r.places} named places, largest component "
        f"{r.largest_component_share:.0%}; {r.seconds:.2f} s; wrote {r.out} ({r.size_bytes / 1e6:.1f} MB)"
    )
    return 0


def cmd_certs(args: argparse.Namespace) -> int:
    from wayfinder.tools import certs

    roles = certs.make_rig(args.output, args.rig, args.router_host)
    print(f"wrote {args.output}/ca.pem and the certificates of {len(roles)} roles: {', '.join(roles)}")
    print(f"keep {args.output}/ca.key off the rig; give each host {args.output} (WAYFINDER_CERTS)")
    return 0


def cmd_gen_proto(args: argparse.Namespace) -> int:
    if args.check:
        stale = protogen.stale_files()
        for name in stale:
            print(f"generated code differs from proto/: {name}", file=sys.stderr)
        return 1 if stale else 0
    protogen.generate(protogen.GENERATED_ROOT)
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="wayfinder", description=__doc__)
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run one service in the foreground")
    p.add_argument("service")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a service setting")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("up", help="run the compose file's services as local processes")
    p.add_argument("--compose", type=Path, default=compose.COMPOSE_FILE)
    p.add_argument("--profile", action="append", default=[], help="host share: helmet, backpack, ...")
    p.add_argument("--replace", action="append", default=[], metavar="OLD=NEW")
    p.add_argument("--port", type=int, default=DEFAULT_ROUTER_PORT, help="local router port")
    p.set_defaults(func=cmd_up)

    p = sub.add_parser("status", help="live services, their state, rates and ages")
    p.add_argument("--wait", type=float, default=1.5, help="seconds to wait for health messages")
    p.add_argument(
        "--check", metavar="SERVICE", help="exit 0 if SERVICE is alive and its health fresh and not ERROR, 1 if not"
    )
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_status)

    p = sub.add_parser("record", help="record everything on the bus to MCAP until Ctrl-C")
    p.add_argument("-o", "--output", type=Path, required=True)
    p.add_argument("--topics", default="", help="comma-separated registry topic names")
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("replay", help="put a recording back on the bus")
    p.add_argument("file", type=Path)
    p.add_argument("--rate", default="1", help="1 for real time, 2 for twice as fast, max for flat out")
    p.add_argument("--topics", default="", help="comma-separated registry topic names")
    p.add_argument(
        "--wait-subscribers",
        type=float,
        default=0.0,
        metavar="S",
        help="wait up to S seconds for a subscriber on every recorded key",
    )
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("report", help="a recorded simulated walk as a page: map, route, cues and hazards against truth")
    p.add_argument("file", type=Path, help="an MCAP recording of a simulated walk (wayfinder demo, record)")
    p.add_argument("-o", "--output", type=Path, help="the HTML page (default: the recording's name with .html)")
    p.add_argument("--map", type=Path, help="walking graph to draw (default maps/monaco.graph.npz if built)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("topics", help="print the registry's topics as a markdown table")
    p.set_defaults(func=cmd_topics)

    p = sub.add_parser("demo", help="a simulated walk through the whole system, with its evaluation")
    p.add_argument("--scenario", default="straight_sidewalk")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second; 0 for flat out")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("eval", help="run scenarios through the system and report against the truth")
    p.add_argument("scenarios", nargs="*", help="names under maps/scenarios/ or YAML files (default: all)")
    p.add_argument("-o", "--output", type=Path, help="report JSON")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second; 0 for flat out")
    p.add_argument(
        "--runs", type=int, help="run each scenario as seeds 1..RUNS (noise and agent start jitter) and count hits"
    )
    p.add_argument(
        "--without",
        action="append",
        default=[],
        metavar="SERVICE",
        help="leave a service out of the walks (e.g. segmentation, to see what it changes); repeatable",
    )
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("calibrate-stereo", help="stereo calibration from chessboard pairs")
    p.add_argument("--left", required=True, help="glob of left images, e.g. 'calib/left*.jpg'")
    p.add_argument("--right", required=True, help="glob of right images, in the same order")
    p.add_argument("--board", default="9x6", help="inner corners, COLSxROWS")
    p.add_argument("--square-mm", type=float, default=25.0, help="side of one chessboard square")
    p.add_argument("-o", "--output", type=Path, default=Path("stereo_calibration.json"))
    p.set_defaults(func=cmd_calibrate_stereo)

    p = sub.add_parser("map", help="offline maps for routing")
    maps = p.add_subparsers(dest="map_command", required=True)
    b = maps.add_parser("build", help="an OpenStreetMap extract to the walking graph (maps/<name>.graph.npz)")
    b.add_argument("pbf", type=Path, help="an .osm.pbf, .pbf, .osm, .osm.gz or .osm.bz2 file")
    b.add_argument(
        "-o",
        "--output",
        type=Path,
        help="where to write the graph (default maps/<name>.graph.npz: x.osm.pbf or x.osm.gz gives maps/x.graph.npz)",
    )
    b.add_argument(
        "--keep-primary",
        action="store_true",
        help="keep primary roads without sidewalk tags (seed 001 drops them as unsafe)",
    )
    b.set_defaults(func=cmd_map_build)

    p = sub.add_parser("certs", help="a rig's certificate authority and a certificate per role (mutual TLS)")
    p.add_argument("-o", "--output", type=Path, default=Path("certs"))
    p.add_argument("--rig", default="rig0")
    p.add_argument(
        "--router-host",
        action="append",
        default=[],
        metavar="NAME_OR_IP",
        help="a name or address the other host reaches a router at (besides localhost); repeatable",
    )
    p.set_defaults(func=cmd_certs)

    p = sub.add_parser("gen-proto", help="regenerate wayfinder/msgs from proto/")
    p.add_argument("--check", action="store_true", help="only report files that differ")
    p.set_defaults(func=cmd_gen_proto)
    return top


def _interrupted(*_: object) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    # SIGTERM (docker stop, timeout, kill) unwinds like Ctrl-C, so whatever a command started is stopped with it;
    # the services run in sessions of their own and would otherwise outlive it. `up` installs its own handler.
    signal.signal(signal.SIGTERM, _interrupted)
    try:
        return args.func(args)
    except SettingsError as exc:
        print(f"wayfinder {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
