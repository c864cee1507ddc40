"""Seed 001's 22 obstacle classes and hazard levels (§3.2, Table 1), and what the COCO detector's labels are in them.

Seed 001: "Low-hazard obstacles, such as static objects or slow-moving entities like pedestrians, are processed
only when they are near the user, using a depth map threshold"; high-hazard ones are tracked at every range, so
only High objects are reported beyond NEAR_RANGE_M (tracking any class is another matter). A COCO
label the table does not list is dropped (not an obstacle, or indoor); depth still reports what it is as a generic
obstacle, as it does for the seed classes COCO cannot see (UNSEEN_BY_COCO).
"""

from __future__ import annotations

from dataclasses import dataclass

from services.detection.detector import COCO_LABELS
from wayfinder.msgs import perception_pb2 as pb

LOW, MEDIUM, HIGH = pb.HAZARD_LEVEL_LOW, pb.HAZARD_LEVEL_MEDIUM, pb.HAZARD_LEVEL_HIGH

# Seed 001 §3.2, in Table 1's names ("tree" is Table 1's "tree trunk"; "light traffic (vehicle and pedestrian)" is
# Table 1's "traffic light").
SEED001_CLASSES: dict[str, int] = {
    **dict.fromkeys(
        (
            "tree trunk",
            "potted plant",
            "traffic light",
            "pole",
            "bollard",
            "traffic sign",
            "table",
            "chair",
            "moving sign",
            "barricade",
            "bench",
            "rubbish",
            "parking meter",
            "bus station",
            "bike support",
        ),
        LOW,
    ),
    "person": MEDIUM,
    **dict.fromkeys(("car", "truck", "bus", "motorcycle", "scooter", "bicycle"), HIGH),
}

# Low and Medium objects are reported within this range (m). Seed 001 gives its depth threshold no number; 3 m is
# about 2.5 s of walking at 1.2 m/s, time to be told and step round a static object or a slow pedestrian, and up
# to there seed 004's sonar belt confirms the range (guidance's fusion trusts sonar below 3 m).
NEAR_RANGE_M = 3.0


@dataclass(frozen=True)
class CocoHazard:
    """What a COCO label is for guidance: seed 001's class (or the nearest kind, for the few COCO obstacles seed
    001 does not list), its hazard level and the message's obstacle class."""

    seed_class: str
    hazard_level: int  # perception_pb2.HazardLevel
    obstacle_class: int  # perception_pb2.ObstacleClass


COCO_HAZARDS: dict[str, CocoHazard] = {
    "person": CocoHazard("person", MEDIUM, pb.OBSTACLE_CLASS_PERSON),
    "bicycle": CocoHazard("bicycle", HIGH, pb.OBSTACLE_CLASS_BICYCLE),
    "car": CocoHazard("car", HIGH, pb.OBSTACLE_CLASS_VEHICLE),
    # COCO's motorcycle includes motor scooters (mopeds), not kick scooters: seed 001's "scooter" stays unseen.
    "motorcycle": CocoHazard("motorcycle", HIGH, pb.OBSTACLE_CLASS_VEHICLE),
    "bus": CocoHazard("bus", HIGH, pb.OBSTACLE_CLASS_VEHICLE),
    "truck": CocoHazard("truck", HIGH, pb.OBSTACLE_CLASS_VEHICLE),
    "traffic light": CocoHazard("traffic light", LOW, pb.OBSTACLE_CLASS_POLE),
    "stop sign": CocoHazard("traffic sign", LOW, pb.OBSTACLE_CLASS_POLE),
    "parking meter": CocoHazard("parking meter", LOW, pb.OBSTACLE_CLASS_POLE),
    "bench": CocoHazard("bench", LOW, pb.OBSTACLE_CLASS_OBSTRUCTION),
    "chair": CocoHazard("chair", LOW, pb.OBSTACLE_CLASS_OBSTRUCTION),
    "dining table": CocoHazard("table", LOW, pb.OBSTACLE_CLASS_OBSTRUCTION),
    "potted plant": CocoHazard("potted plant", LOW, pb.OBSTACLE_CLASS_OBSTRUCTION),
    # Not among seed 001's 22 but met on a street: a tram is COCO's train; a hydrant is a knee-high post like a
    # bollard; animals move at a walker's pace, so Medium like a person.
    "train": CocoHazard("tram", HIGH, pb.OBSTACLE_CLASS_VEHICLE),
    "fire hydrant": CocoHazard("fire hydrant", LOW, pb.OBSTACLE_CLASS_OBSTRUCTION),
    **{a: CocoHazard(a, MEDIUM, pb.OBSTACLE_CLASS_ANIMAL) for a in ("dog", "cat", "horse", "sheep", "cow")},
}

# Everything else COCO knows: carried things, food, indoor objects, sports gear, aircraft and boats, birds (they
# fly off) and zoo animals (on a street, more likely a mistaken vehicle).
DROPPED_COCO: tuple[str, ...] = tuple(label for label in COCO_LABELS if label not in COCO_HAZARDS)

# Seed 001's classes no COCO label maps to: depth reports them as generic obstacles (segmentation may label some).
UNSEEN_BY_COCO: tuple[str, ...] = tuple(
    c for c in SEED001_CLASSES if c not in {h.seed_class for h in COCO_HAZARDS.values()}
)
# Seen, but only in part.
PARTLY_SEEN_BY_COCO: dict[str, str] = {
    "traffic sign": "stop signs only (COCO has no other sign)",
    "motorcycle": "motor scooters are found as motorcycles",
}


def reported(hazard: CocoHazard, range_m: float) -> bool:
    """Seed 001: High objects at every range; Low ones (static) and Medium ones (pedestrians, slow) when near."""
    return hazard.hazard_level == HIGH or range_m <= NEAR_RANGE_M
