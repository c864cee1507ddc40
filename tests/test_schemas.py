"""Schemas: generated code is current, every message carries a Header first, units are in names."""

from __future__ import annotations

import re

import pytest
from google.protobuf.descriptor import FieldDescriptor

from wayfinder import registry
from wayfinder.msgs import audio_pb2, health_pb2, image_pb2, navigation_pb2, perception_pb2, sensors_pb2
from wayfinder.tools import protogen

pytestmark = pytest.mark.unit

MODULES = (audio_pb2, health_pb2, image_pb2, navigation_pb2, perception_pb2, sensors_pb2)
UNIT_SUFFIX = re.compile(r"_(m|deg|s|ms|ns|hz|px|mps|mps2|radps|ut|c|mb|bytes|percent)$")
# Dimensionless quantities and components whose unit is carried by the enclosing field's name.
DIMENSIONLESS = {
    "hdop",
    "confidence",
    "walkable_fraction",
    "normal_x",
    "normal_y",
    "normal_z",
    "x",
    "y",
    "z",
    "w",
    "distortion",
    "cost",
}
FLOAT_TYPES = {FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT}


def all_messages():
    for module in MODULES:
        yield from module.DESCRIPTOR.message_types_by_name.values()


def test_generated_code_matches_protoc_output():
    assert protogen.stale_files() == []


def test_every_top_level_message_with_a_header_has_it_as_field_1():
    for topic in (*registry.TOPICS, registry.ROUTE_QUERY):
        header = topic.msg.DESCRIPTOR.fields_by_name.get("header")
        assert header is not None, f"{topic.msg_name} on {topic.name} has no header"
        assert header.number == 1 and header.message_type.full_name == "wayfinder.msgs.Header"


@pytest.mark.parametrize("message", list(all_messages()), ids=lambda m: m.name)
def test_real_valued_fields_name_their_unit(message):
    for field in message.fields:
        if field.type in FLOAT_TYPES and field.name not in DIMENSIONLESS:
            assert UNIT_SUFFIX.search(field.name), f"{message.name}.{field.name} has no unit suffix"


def test_header_stamps_are_nanoseconds():
    header = image_pb2.Image().header.DESCRIPTOR
    assert {"stamp_ns", "wall_ns", "seq", "frame_id", "source", "valid"} <= set(header.fields_by_name)
