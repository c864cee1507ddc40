"""Bus messages as the page draws them: small JSON-ready dicts, rounded to what a screen shows."""

from __future__ import annotations

from wayfinder.msgs import audio_pb2, health_pb2, navigation_pb2, perception_pb2, truth_pb2


def _enum(enum_type: object, value: int, prefix: str) -> str:
    return enum_type.Name(value).removeprefix(prefix).lower()  # type: ignore[attr-defined]


def pose(msg: navigation_pb2.Pose) -> dict:
    return {
        "lat": round(msg.position.latitude_deg, 7),
        "lon": round(msg.position.longitude_deg, 7),
        "accuracy_m": round(msg.h_accuracy_m, 1),
        "heading_deg": round(msg.heading_deg, 1),
        "heading_accuracy_deg": round(msg.heading_accuracy_deg, 1),
        "speed_mps": round(msg.speed_mps, 2),
        "valid": msg.header.valid,
    }


def true_pose(msg: truth_pb2.TruePose) -> dict:
    return {
        "lat": round(msg.position.latitude_deg, 7),
        "lon": round(msg.position.longitude_deg, 7),
        "heading_deg": round(msg.heading_deg, 1),
        "surface": msg.surface,
        "walked_m": round(msg.distance_walked_m, 1),
    }


def route(msg: navigation_pb2.Route) -> dict:
    return {
        "id": msg.route_id,
        "found": msg.found,
        "error": msg.error,
        "length_m": round(msg.length_m, 1),
        "profile": msg.profile,
        "points": [[round(w.position.latitude_deg, 7), round(w.position.longitude_deg, 7)] for w in msg.waypoints],
        "instructions": [i.text for i in msg.instructions],
    }


def guidance(msg: navigation_pb2.GuidanceState) -> dict:
    return {
        "route_id": msg.route_id,
        "next": msg.next_instruction.text,
        "to_waypoint_m": round(msg.distance_to_waypoint_m, 1),
        "remaining_m": round(msg.distance_remaining_m, 1),
        "on_route": msg.on_route,
        "arrived": msg.arrived,
    }


def grid(msg: perception_pb2.ObstacleGrid) -> dict:
    return {
        "layout": msg.layout,
        "valid": msg.header.valid,
        "bins": [
            [
                round(b.azimuth_min_deg, 1),
                round(b.azimuth_max_deg, 1),
                round(b.range_min_m, 2),
                round(b.range_max_m, 2),
                b.occupied,
                round(b.nearest_range_m, 2) if b.occupied else None,
            ]
            for b in msg.bins
        ],
    }


def obstacles(msg: perception_pb2.ObstacleList) -> list[dict]:
    return [
        {
            "id": o.id,
            "class": _enum(perception_pb2.ObstacleClass, o.obstacle_class, "OBSTACLE_CLASS_"),
            "label": o.label,
            "bearing_deg": round(o.bearing_deg, 1),
            "range_m": round(o.range_m, 2),
            "band": _enum(perception_pb2.HeightBand, o.height_band, "HEIGHT_BAND_"),
            "hazard": _enum(perception_pb2.HazardLevel, o.hazard_level, "HAZARD_LEVEL_"),
            "urgent": o.urgent,
            "moving": o.moving,
        }
        for o in msg.obstacles
    ]


def cue(n: int, msg: audio_pb2.Cue) -> dict:
    return {
        "n": n,
        "wall_ns": msg.header.wall_ns,
        "kind": _enum(audio_pb2.CueKind, msg.kind, "CUE_KIND_"),
        "priority": _enum(audio_pb2.CuePriority, msg.priority, "CUE_PRIORITY_"),
        "text": msg.text,
        "reason": msg.reason,
        "azimuth_deg": round(msg.azimuth_deg),
        "distance_m": round(msg.distance_m, 1),
    }


def health(msg: health_pb2.ServiceHealth) -> dict:
    return {
        "state": _enum(health_pb2.ServiceState, msg.state, "SERVICE_STATE_"),
        "detail": msg.detail,
        "wall_ns": msg.header.wall_ns,
        "cpu_percent": round(msg.cpu_percent),
        "inputs": [
            {
                "topic": i.topic,
                "rate_hz": round(i.rate_hz, 1),
                "nominal_hz": round(i.nominal_rate_hz, 1),
                "age_s": round(i.age_s, 2),
                "fresh": i.fresh,
            }
            for i in msg.inputs
        ],
        "errors": dict(sorted(msg.errors.items())),
    }


def event(msg: truth_pb2.SimEvent) -> dict:
    return {"wall_ns": msg.header.wall_ns, "kind": msg.kind, "detail": msg.detail}
