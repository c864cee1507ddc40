"""The registry against itself, the compose file, the services/ folders and the rest of the code."""

from __future__ import annotations

import ast
import subprocess
import sys

import zenoh

from wayfinder import compose, registry
from wayfinder.service import SERVICES_DIR, service_names
from wayfinder.settings import REPO_ROOT

# Producers the registry already declares whose service a later issue builds. A producer leaves
# this list in the change that adds its service (the test below fails if it stays).
NOT_YET_BUILT = {
    "detection": "not filed yet", "segmentation": "not filed yet", "dashboard": "not filed yet",
}


def test_keys_are_unique_and_under_the_rig_root():
    keys = [t.key("r1", "svc") for t in registry.TOPICS]
    assert len(keys) == len(set(keys))
    assert all(k.startswith("wf/r1/") for k in keys)
    assert len({t.name for t in registry.TOPICS}) == len(registry.TOPICS)


def test_every_concrete_key_maps_back_to_its_topic():
    for t in registry.TOPICS:
        assert registry.topic_for_key(t.key("r1", "depth")) is t
    assert registry.topic_for_key("wf/r1/health/a/b") is None
    assert registry.topic_for_key("wf/r1/nothing") is None


def test_safety_topics_are_real_time_express_block_on_their_own_session():
    for t in registry.TOPICS:
        if t.qos is registry.SAFETY:
            assert t.qos.priority == zenoh.Priority.REAL_TIME
            assert t.qos.congestion == zenoh.CongestionControl.BLOCK
            assert t.qos.express and t.qos.own_session
    safety = {t.name for t in registry.TOPICS if t.qos is registry.SAFETY}
    assert {"sonar.ranges", "depth.obstacles", "detection.obstacles", "guidance.cue"} <= safety


def test_frames_drop_and_are_latest_wins():
    frames = [t for t in registry.TOPICS if t.name.startswith("camera.") and t.name != "camera.preview"]
    assert frames
    for t in frames:
        assert t.qos.congestion == zenoh.CongestionControl.DROP
        assert t.qos.delivery is registry.Delivery.LATEST and t.qos.depth <= 2


def test_compose_services_and_service_folders_match():
    in_compose = set(compose.load())
    folders = {p.name for p in SERVICES_DIR.iterdir() if p.is_dir() and not p.name.startswith("_")}
    assert in_compose == folders == set(service_names())
    for name in folders:
        assert (SERVICES_DIR / name / "README.md").is_file(), f"services/{name} has no README"


def test_every_producer_exists_or_is_scheduled():
    built = set(compose.load())
    for producer in registry.producers():
        assert producer in built or producer in NOT_YET_BUILT, f"producer {producer!r} has no service"
    assert not built & set(NOT_YET_BUILT), "remove built services from NOT_YET_BUILT"


def test_compose_file_validates_against_the_compose_spec():
    result = subprocess.run(
        [sys.executable, "-m", "check_jsonschema", "--builtin-schema", "vendor.compose-spec",
         str(compose.COMPOSE_FILE)], capture_output=True, text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_no_key_strings_outside_the_registry():
    offenders = []
    for path in list((REPO_ROOT / "wayfinder").rglob("*.py")) + list(SERVICES_DIR.rglob("*.py")) + \
            list((REPO_ROOT / "bench").rglob("*.py")):
        if path.name == "registry.py" or "msgs" in path.parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                    node.value.startswith(f"{registry.ROOT}/"):
                offenders.append(f"{path.relative_to(REPO_ROOT)}:{node.lineno} {node.value!r}")
    assert offenders == []
