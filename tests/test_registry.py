"""The registry against itself, the compose file, the services/ folders and the rest of the code."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest
import zenoh

from wayfinder import registry
from wayfinder.settings import REPO_ROOT
from wayfinder.tools import compose

SERVICES_DIR = REPO_ROOT / "services"

# Producers the registry already declares whose service a later issue builds. A producer leaves
# this list in the change that adds its service (the test below fails if it stays).
NOT_YET_BUILT = {
    "segmentation": "issue 18",
}


@pytest.mark.unit
def test_keys_are_unique_and_under_the_rig_root():
    keys = [t.key("r1", "svc") for t in registry.TOPICS]
    assert len(keys) == len(set(keys))
    assert all(k.startswith("wf/r1/") for k in keys)
    assert len({t.name for t in registry.TOPICS}) == len(registry.TOPICS)


@pytest.mark.unit
def test_every_concrete_key_maps_back_to_its_topic():
    for t in registry.TOPICS:
        assert registry.topic_for_key(t.key("r1", "depth")) is t
    assert registry.topic_for_key("wf/r1/health/a/b") is None
    assert registry.topic_for_key("wf/r1/nothing") is None
    assert registry.topic_for_key("/camera/image_raw") is None  # another system's recording


@pytest.mark.unit
def test_safety_topics_are_real_time_express_block_on_their_own_session():
    for t in registry.TOPICS:
        if t.qos is registry.SAFETY:
            assert t.qos.priority == zenoh.Priority.REAL_TIME
            assert t.qos.congestion == zenoh.CongestionControl.BLOCK
            assert t.qos.express and t.qos.own_session
    safety = {t.name for t in registry.TOPICS if t.qos is registry.SAFETY}
    assert {"sonar.ranges", "depth.obstacles", "detection.obstacles", "guidance.cue"} <= safety


@pytest.mark.unit
def test_frames_drop_and_are_latest_wins():
    frames = [t for t in registry.TOPICS if t.name.startswith("camera.") and t.name != "camera.preview"]
    assert frames
    for t in frames:
        assert t.qos.congestion == zenoh.CongestionControl.DROP
        assert t.qos.delivery is registry.Delivery.LATEST and t.qos.depth <= 2


@pytest.mark.unit
def test_compose_services_registry_services_and_service_folders_match():
    in_compose = set(compose.load())
    folders = {p.name for p in SERVICES_DIR.iterdir() if p.is_dir() and not p.name.startswith("_")}
    assert in_compose == folders == set(registry.SERVICES)
    for name in folders:
        assert (SERVICES_DIR / name / "README.md").is_file(), f"services/{name} has no README"
        assert (SERVICES_DIR / name / "service.py").is_file(), f"services/{name} has no service.py"


@pytest.mark.unit
def test_every_producer_exists_or_is_scheduled():
    built = set(compose.load())
    for producer in registry.producers():
        assert producer in built or producer in NOT_YET_BUILT, f"producer {producer!r} has no service"
    assert not built & set(NOT_YET_BUILT), "remove built services from NOT_YET_BUILT"


@pytest.mark.process
def test_compose_file_validates_against_the_compose_spec():
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "check_jsonschema",
            "--builtin-schema",
            "vendor.compose-spec",
            str(compose.COMPOSE_FILE),
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.unit
def test_no_key_strings_outside_the_registry():
    offenders = []
    for path in (
        list((REPO_ROOT / "wayfinder").rglob("*.py"))
        + list(SERVICES_DIR.rglob("*.py"))
        + list((REPO_ROOT / "bench").rglob("*.py"))
    ):
        if path.name == "registry.py" or "msgs" in path.parts:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Constant)
                and isinstance(node.value, str)
                and node.value.startswith(f"{registry.ROOT}/")
            ):
                offenders.append(f"{path.relative_to(REPO_ROOT)}:{node.lineno} {node.value!r}")
    assert offenders == []


# Layers, lowest first: an import may only run to its own layer or one below; tests and bench stand above them all.
LAYERS = ("core", "domain", "service", "tool", "test")
DYNAMIC_IMPORTS = {"import_module", "__import__"}  # importlib.import_module(name), __import__(name)


def layer_of(module: str) -> str | None:
    if module.startswith(("wayfinder.tools", "wayfinder.__main__")):
        return "tool"
    if module.startswith("wayfinder.domain"):
        return "domain"
    if module == "wayfinder" or module.startswith("wayfinder."):
        return "core"
    if module == "services" or module.startswith("services."):
        return "service"
    return "test" if module.split(".")[0] in ("tests", "bench") else None


def imported_modules(module: str, source: str) -> list[tuple[int, str]]:
    """(line, module) of every import in `source` (the code of `module`), at any depth: function-local imports
    count, relative ones are resolved, and a dynamic import (importlib) is reported as the target `<dynamic>`."""
    package = module.removesuffix(".__init__").split(".")
    if not module.endswith(".__init__"):
        package = package[:-1]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            prefix = ".".join([*base, *([node.module] if node.module else [])])
            found += [(node.lineno, f"{prefix}.{alias.name}") for alias in node.names]
        elif isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", None)
            if name in DYNAMIC_IMPORTS:
                found.append((node.lineno, "<dynamic>"))
    return found


def import_violations(sources: dict[str, str]) -> list[str]:
    """Imports from a lower layer to a higher one, from one service into another, and dynamic imports below the
    tools (the check cannot follow them), in {module: source}."""
    out = []
    for module, source in sources.items():
        here = layer_of(module)
        if here is None:
            continue
        for line, target in imported_modules(module, source):
            if target == "<dynamic>":
                if LAYERS.index(here) < LAYERS.index("tool"):
                    out.append(f"{module}:{line} ({here}) imports a module by name")
                continue
            there = layer_of(target)
            if there is None:
                continue
            if LAYERS.index(there) > LAYERS.index(here):
                out.append(f"{module}:{line} ({here}) imports {target} ({there})")
            elif here == there == "service" and target.split(".")[1] != module.split(".")[1]:
                out.append(f"{module}:{line} imports another service: {target}")
    return out


def _tree_sources() -> dict[str, str]:
    paths = list((REPO_ROOT / "wayfinder").rglob("*.py")) + list(SERVICES_DIR.rglob("*.py"))
    return {
        ".".join(p.relative_to(REPO_ROOT).with_suffix("").parts): p.read_text() for p in paths if "msgs" not in p.parts
    }


@pytest.mark.unit
def test_imports_run_downward_and_no_service_imports_another():
    assert import_violations(_tree_sources()) == []


@pytest.mark.parametrize(
    ("module", "source"),
    [
        ("wayfinder.bus", "from services.recorder import service"),
        ("wayfinder.bus", "def f():\n    from wayfinder.tools import compose"),
        ("wayfinder.registry", "import wayfinder.domain.geo"),
        ("wayfinder.domain.geo", "from services.sim.world import World"),
        ("services.guidance.priority", "from services.depth.grid import accumulate"),
        ("services.audio.render", "from wayfinder.tools.evaluate import run"),
        ("services.audio.render", "from ..depth import grid"),  # relative, resolved to services.depth
        ("services.sim.world", "from tests.helpers import start"),
        ("services.depth.pipeline", "from bench import common"),
        ("wayfinder.service", "import importlib\nm = importlib.import_module(name)"),
        ("services.guidance.service", "m = __import__('services.depth')"),
    ],
)
@pytest.mark.unit
def test_the_layer_check_catches_an_upward_or_sideways_import(module, source):
    assert len(import_violations({module: source})) == 1


@pytest.mark.unit
def test_the_layer_check_lets_a_relative_import_within_a_service_through():
    assert import_violations({"services.depth.pipeline": "from .grid import accumulate\nfrom . import stereo"}) == []
    assert import_violations({"wayfinder.tools.cli": "import importlib\nimportlib.import_module(name)"}) == []
