"""Issue 17: every compose service has a healthcheck, and each passes in its own service's environment (as compose
runs it, inside that service's container) against the live services, and fails once they are gone."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from tests.helpers import SHARED_DATA, bound_s, needs_shared
from wayfinder import access
from wayfinder.bus import free_port
from wayfinder.settings import RuntimeSettings
from wayfinder.tools import compose
from wayfinder.tools.launcher import Launcher, local_argv

RIG = "health"


@pytest.mark.unit
def test_every_compose_service_has_a_healthcheck_on_its_own_health():
    for name, spec in compose.load().items():
        assert spec.health is not None, f"{name} has no healthcheck"
        assert spec.health.test == ("wayfinder", "status", "--check", name)
        assert spec.health.unhealthy_after_s <= 20, name


@pytest.mark.unit
def test_a_compose_service_whose_interpreter_sticks_exits_and_is_started_again():
    """Compose does not restart a container that is only unhealthy: the service's watchdog (WF_WATCHDOG_S) exits 1
    when its health loop stalls, and every restart policy here starts it again after that."""
    watchdog_s = RuntimeSettings().watchdog_s
    for name, spec in compose.load().items():
        assert spec.restart in ("on-failure", "always", "unless-stopped"), name
        assert "WF_WATCHDOG_S" not in spec.environment, f"{name} turns its watchdog off or changes it"
        assert spec.health is not None and watchdog_s <= spec.health.unhealthy_after_s, name


@pytest.mark.unit
def test_each_container_mounts_the_ca_certificate_and_its_own_roles_key_only() -> None:
    document = yaml.safe_load(compose.COMPOSE_FILE.read_text())
    for name, spec in document["services"].items():
        mounted = [v.split(":")[0] for v in spec.get("volumes", []) if v.startswith("./certs")]
        assert sorted(mounted) == sorted(f"./certs/{f}" for f in ("ca.pem", f"{name}.pem", f"{name}.key")), name
        assert name in access.ROLES, name


def run_check(spec: compose.ServiceSpec, base_env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    assert spec.health is not None
    env = {**base_env, **spec.environment}
    return subprocess.run(local_argv(spec.health.test), env=env, capture_output=True, text=True, timeout=30)


@pytest.mark.e2e
@needs_shared("osm/monaco.osm.pbf")
def test_every_healthcheck_passes_in_its_services_environment_against_live_services(tmp_path: Path):
    graph = Path(__file__).resolve().parents[1] / "maps" / "monaco.graph.npz"
    if not graph.exists():
        subprocess.run(
            [*local_argv(["wayfinder"]), "map", "build", str(SHARED_DATA / "osm/monaco.osm.pbf"), "-o", str(graph)],
            check=True,
            capture_output=True,
        )
    variables = {
        **compose.ONE_MACHINE,
        "WAYFINDER_ROUTER_PORT": str(free_port()),
        "WAYFINDER_RIG": RIG,
        "WAYFINDER_CLOCK": "sim",
        "WAYFINDER_MAP": str(graph),
        "WAYFINDER_AUDIO_WAV": str(tmp_path / "heard.wav"),
        "WAYFINDER_DETECT_OBJECTS": "false",
        "WAYFINDER_SIM_SPEED": "1",
        "WAYFINDER_RECORDINGS": str(tmp_path),
        "WAYFINDER_DASHBOARD_PASSWORD": "a test password, long enough",
        "WAYFINDER_DASHBOARD_PORT": str(free_port()),
    }
    specs = compose.load(variables=variables)
    base_env = {k: v for k, v in os.environ.items() if not k.startswith(("WF_", "WAYFINDER_"))}
    lines: list[str] = []
    launcher = Launcher(list(specs.values()), {**base_env, "PYTHONUNBUFFERED": "1"}, emit=lines.append)
    launcher.start()
    failing: dict[str, str] = {}
    try:
        deadline = time.monotonic() + bound_s(60)
        pending = dict(specs)
        while pending and time.monotonic() < deadline:
            for name, spec in list(pending.items()):
                result = run_check(spec, base_env)
                if result.returncode == 0:
                    del pending[name]
                else:
                    failing[name] = result.stderr.strip().splitlines()[-1] if result.stderr.strip() else "exit 1"
        assert not pending, {n: failing.get(n) for n in pending} | {"log": "\n".join(lines[-40:])}
    finally:
        launcher.stop()
    gone = run_check(specs["router"], base_env)
    assert gone.returncode == 1 and "no router" in gone.stderr, gone.stderr
