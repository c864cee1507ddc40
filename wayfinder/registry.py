"""Every key expression on the Wayfinder bus, declared once.

Keys live under ``wf/<rig>/``. A topic names its message type, nominal rate, producing service and
quality of service; nothing else in the code base spells a key. Per-service keys (health, liveliness)
carry a ``{service}`` placeholder.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Generic, TypeVar

import zenoh
from google.protobuf.message import Message

from wayfinder.msgs import (
    audio_pb2,
    health_pb2,
    image_pb2,
    navigation_pb2,
    perception_pb2,
    sensors_pb2,
    truth_pb2,
)

ROOT = "wf"
# Every service, by the name that `wayfinder run <name>` takes (its code is services/<name>/service.py) and that
# scopes its WF_<NAME>_* settings; docker-compose.yml places each on a host (a test keeps the two equal).
SERVICES = (
    "router",
    "recorder",
    "sim",
    "camera",
    "sonar",
    "gnss",
    "imu",
    "depth",
    "detection",
    "segmentation",
    "localization",
    "routing",
    "guidance",
    "audio",
    "dashboard",
)


class Delivery(enum.Enum):
    """How a subscriber's queue behaves when its consumer is slower than the topic."""

    LATEST = "latest"  # keep only the newest `depth` samples, drop older ones (frames, state)
    QUEUE = "queue"  # keep every sample up to a large bound (safety, commands, streams to integrate)


@dataclass(frozen=True)
class Qos:
    priority: zenoh.Priority
    congestion: zenoh.CongestionControl
    express: bool
    delivery: Delivery
    depth: int
    # Messages on topics with this QoS travel on their own zenoh session, so frames queued in the
    # main session's send buffers cannot delay them.
    own_session: bool = False


FRAME = Qos(zenoh.Priority.DATA_LOW, zenoh.CongestionControl.DROP, False, Delivery.LATEST, 1)
SAFETY = Qos(zenoh.Priority.REAL_TIME, zenoh.CongestionControl.BLOCK, True, Delivery.QUEUE, 1024, True)
STREAM = Qos(zenoh.Priority.DATA_HIGH, zenoh.CongestionControl.BLOCK, False, Delivery.QUEUE, 1024)
STATE = Qos(zenoh.Priority.DATA, zenoh.CongestionControl.DROP, False, Delivery.LATEST, 4)
CONTROL = Qos(zenoh.Priority.INTERACTIVE_HIGH, zenoh.CongestionControl.BLOCK, True, Delivery.QUEUE, 256)
# The simulator's clock: only the newest step matters, and frames must not hold it back.
CLOCK = Qos(zenoh.Priority.REAL_TIME, zenoh.CongestionControl.DROP, True, Delivery.LATEST, 1, True)
DIAGNOSTIC = Qos(zenoh.Priority.BACKGROUND, zenoh.CongestionControl.DROP, False, Delivery.QUEUE, 256)

M = TypeVar("M", bound=Message)
EVERY_SERVICE = "*"
MiB = 1 << 20


@dataclass(frozen=True)
class Topic(Generic[M]):
    name: str
    path: str  # below wf/<rig>/, may hold a {service} placeholder
    msg: type[M]
    rate_hz: float  # nominal; 0 for event topics that have no steady rate
    producer: str
    qos: Qos
    max_bytes: int = MiB
    description: str = ""
    reply: type[Message] | None = None  # queries only: the reply's message type
    # Roles besides the producer that may publish it (the routers' access control, wayfinder.access).
    also_published_by: tuple[str, ...] = ()

    def key(self, rig: str, service: str = "") -> str:
        path = self.path.format(service=service) if "{service}" in self.path else self.path
        return f"{ROOT}/{rig}/{path}"

    def pattern(self, rig: str) -> str:
        """Key expression matching this topic for every service (for per-service topics)."""
        return f"{ROOT}/{rig}/{self.path.replace('{service}', '*')}"

    @property
    def msg_name(self) -> str:
        return self.msg.DESCRIPTOR.full_name


TOPICS: tuple[Topic, ...] = (
    Topic(
        "camera.stereo",
        "camera/stereo",
        image_pb2.StereoPair,
        15,
        "camera",
        FRAME,
        8 * MiB,
        "rectified stereo pair with intrinsics and baseline",
    ),
    Topic(
        "camera.rgbd",
        "camera/rgbd",
        image_pb2.DepthFrame,
        30,
        "camera",
        FRAME,
        8 * MiB,
        "colour image with aligned depth",
    ),
    Topic(
        "camera.color",
        "camera/color",
        image_pb2.Image,
        30,
        "camera",
        FRAME,
        8 * MiB,
        "monocular colour image for detection and segmentation",
    ),
    Topic(
        "camera.preview",
        "camera/preview",
        image_pb2.CompressedImage,
        2,
        "camera",
        DIAGNOSTIC,
        description="small JPEG for the dashboard",
    ),
    Topic(
        "sonar.ranges",
        "sonar/ranges",
        sensors_pb2.SonarRanges,
        10,
        "sonar",
        SAFETY,
        64 * 1024,
        "one sweep of the ultrasonic belt",
    ),
    Topic("gnss.fix", "gnss/fix", sensors_pb2.GnssFix, 10, "gnss", STREAM, 64 * 1024),
    Topic("imu.sample", "imu/sample", sensors_pb2.ImuSample, 100, "imu", STREAM, 64 * 1024),
    Topic(
        "depth.grid",
        "depth/grid",
        perception_pb2.ObstacleGrid,
        15,
        "depth",
        SAFETY,
        description="seed 002 polar cumulative grid and ground plane",
    ),
    Topic(
        "depth.obstacles",
        "depth/obstacles",
        perception_pb2.ObstacleList,
        15,
        "depth",
        SAFETY,
        description="positive, head-level and negative obstacles from depth",
    ),
    Topic(
        "depth.free_direction",
        "depth/free_direction",
        perception_pb2.FreeDirection,
        15,
        "depth",
        SAFETY,
        description="seed 000 five-way avoidance direction",
    ),
    Topic(
        "detection.obstacles",
        "detection/obstacles",
        perception_pb2.ObstacleList,
        10,
        "detection",
        SAFETY,
        description="detected and tracked objects with hazard levels",
    ),
    Topic(
        "segmentation.walkable",
        "segmentation/walkable",
        perception_pb2.WalkableArea,
        10,
        "segmentation",
        STATE,
        description="walkable ground and path correction",
    ),
    Topic("localization.heading", "localization/heading", sensors_pb2.Heading, 20, "localization", STATE),
    Topic("localization.pose", "localization/pose", navigation_pb2.Pose, 10, "localization", STATE),
    Topic(
        "routing.route",
        "routing/route",
        navigation_pb2.Route,
        0,
        "routing",
        CONTROL,
        8 * MiB,
        "the active route, on every change",
    ),
    Topic("routing.guidance", "routing/guidance", navigation_pb2.GuidanceState, 5, "routing", STATE),
    Topic(
        "guidance.cue",
        "guidance/cue",
        audio_pb2.Cue,
        0,
        "guidance",
        SAFETY,
        64 * 1024,
        "what to tell the user, rendered by audio",
    ),
    Topic(
        "user.command",
        "user/command",
        audio_pb2.UserCommand,
        0,
        "dashboard",
        CONTROL,
        64 * 1024,
        "repeat, verbosity, mute, pause, destination, route profile",
        also_published_by=("controls",),  # the rig's own buttons
    ),
    Topic(
        "health",
        "health/{service}",
        health_pb2.ServiceHealth,
        1,
        EVERY_SERVICE,
        DIAGNOSTIC,
        description="every service's health at 1 Hz",
    ),
    # Ground truth from the simulator: for evaluation and the dashboard, never read by services under test.
    Topic("sim.truth.pose", "sim/truth/pose", truth_pb2.TruePose, 10, "sim", STATE),
    Topic("sim.truth.objects", "sim/truth/objects", truth_pb2.TrueObjects, 10, "sim", STATE),
    Topic(
        "sim.truth.grid",
        "sim/truth/grid",
        truth_pb2.TrueGrid,
        10,
        "sim",
        STATE,
        description="objects in each seed-002 polar bin",
    ),
    Topic(
        "sim.truth.labels",
        "sim/truth/labels",
        image_pb2.Image,
        15,
        "sim",
        FRAME,
        8 * MiB,
        "CamVid class per pixel of the left camera",
    ),
    Topic(
        "sim.clock",
        "sim/clock",
        truth_pb2.SimClock,
        100,
        "sim",
        CLOCK,
        description="the simulator's time at each step; services run with clock=sim follow it",
    ),
    Topic("sim.event", "sim/event", truth_pb2.SimEvent, 0, "sim", CONTROL, 64 * 1024, "collisions, falls, arrival"),
)

# Query keys (zenoh queryables): request message in, reply message out.
ROUTE_QUERY = Topic(
    "routing.query",
    "routing/query",
    navigation_pb2.RouteRequest,
    0,
    "routing",
    CONTROL,
    description="route request; the reply is a Route",
    reply=navigation_pb2.Route,
)

# Stand-in services and the producers whose topics they publish in their place (`wayfinder up --replace`); a
# router lets them only where it is told to (a simulated rig).
STAND_INS: dict[str, tuple[str, ...]] = {"sim": ("camera", "sonar", "gnss", "imu")}

# Liveliness tokens, one per running service.
ALIVE_PATH = "alive/{service}"

_BY_NAME = {t.name: t for t in TOPICS}
QUERIES = (ROUTE_QUERY,)


def topic(name: str) -> Topic:
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"no topic named {name!r} in the registry") from None


def alive_key(rig: str, service: str) -> str:
    return f"{ROOT}/{rig}/{ALIVE_PATH.format(service=service)}"


def alive_pattern(rig: str) -> str:
    return f"{ROOT}/{rig}/{ALIVE_PATH.format(service='*')}"


def all_pattern(rig: str = "*") -> str:
    return f"{ROOT}/{rig}/**"


def service_of_alive_key(key: str) -> str:
    return key.rsplit("/", 1)[-1]


def split_key(key: str) -> tuple[str, str]:
    """`wf/<rig>/<path>` -> (rig, path); ValueError for keys outside the Wayfinder tree."""
    parts = key.split("/", 2)
    if len(parts) != 3 or parts[0] != ROOT:
        raise ValueError(f"key {key!r} is not under {ROOT}/<rig>/")
    return parts[1], parts[2]


def topic_for_key(key: str) -> Topic | None:
    """The registry topic a concrete key belongs to, or None (also for a key outside the Wayfinder tree)."""
    try:
        _, path = split_key(key)
    except ValueError:
        return None
    for t in TOPICS + QUERIES:
        if "{service}" in t.path:
            prefix = t.path.split("{service}")[0]
            rest = path[len(prefix) :] if path.startswith(prefix) else ""
            if rest and "/" not in rest:
                return t
        elif t.path == path:
            return t
    return None


def producers() -> set[str]:
    return {t.producer for t in TOPICS + QUERIES} - {EVERY_SERVICE}


def _enum_name(value: object) -> str:
    return str(value).rsplit(".", 1)[-1]  # zenoh's enums have no .name


def markdown_table() -> str:
    """The topic table of the README (`wayfinder topics`); a test keeps the two equal."""
    rows = [
        "| topic | key under `wf/<rig>/` | message | rate Hz | producer | priority | congestion | delivery |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for t in (*TOPICS, ROUTE_QUERY):
        delivery = f"{t.qos.delivery.value} {t.qos.depth}" + (", own session" if t.qos.own_session else "")
        rows.append(
            f"| `{t.name}` | `{t.path}` | `{t.msg.DESCRIPTOR.name}` | {t.rate_hz:g} | {t.producer} "
            f"| {_enum_name(t.qos.priority)} | {_enum_name(t.qos.congestion)} | {delivery} |"
        )
    return "\n".join(rows)
