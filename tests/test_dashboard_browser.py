"""The dashboard in a real browser (Debian's chromium through Playwright) on a simulated walk: the simulator,
localization, routing, guidance and the dashboard as processes on a loopback router. Login is required, the pose
moves, a published cue shows within 1 s, a click on the map sets the destination and a route appears, a viewer
cannot send commands. One walk serves every test of a tier (module scope)."""

from __future__ import annotations

import collections
import re
import signal
import subprocess
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx2
import pytest
import zenoh
from playwright.sync_api import Browser, Page, sync_playwright

from services.sim import scenario as scenarios
from tests.helpers import (
    Watch,
    bound_s,
    bus_env,
    listening_port,
    monaco_graph,
    needs_shared,
    router_config,
    start,
    wait_until,
)
from wayfinder import registry
from wayfinder.bus import zenoh_config
from wayfinder.msgs import audio_pb2
from wayfinder.settings import RuntimeSettings

CHROMIUM = Path("/usr/bin/chromium")
pytestmark = [
    needs_shared("osm/monaco.osm.pbf"),
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's chromium (deploy/setup.sh installs it): absent"),
]
OPERATOR, VIEWER = "operator-browser", "viewer-browser"
SCENARIO = "straight_sidewalk"
LISTENING = re.compile(r"dashboard at (http://[\d.]+:\d+)/")
START_S = 60.0


class Output:
    """A process's output, read all along (a full pipe would stop it), with a wait for a line."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.lines: collections.deque[str] = collections.deque(maxlen=400)
        self._changed = threading.Condition()
        threading.Thread(target=self._read, args=(proc,), daemon=True).start()

    def _read(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            with self._changed:
                self.lines.append(line)
                self._changed.notify_all()

    def wait_for(self, pattern: re.Pattern[str], timeout_s: float) -> re.Match[str]:
        found: list[re.Match[str]] = []

        def seen() -> bool:
            found[:] = [m for line in self.lines if (m := pattern.search(line))]
            return bool(found)

        with self._changed:
            assert self._changed.wait_for(seen, timeout_s), f"no {pattern.pattern!r} within {timeout_s} s: " + "".join(
                self.lines
            )
        return found[0]


@dataclass
class Walk:
    url: str
    runtime: RuntimeSettings
    session: zenoh.Session
    commands: Watch
    destination: tuple[float, float]


@pytest.fixture(scope="module")
def walk() -> Iterator[Walk]:
    router_rt = RuntimeSettings(zenoh_mode="router", zenoh_listen=["tcp/127.0.0.1:0"], zenoh_connect=[])
    scenario = scenarios.load(scenarios.resolve(SCENARIO))
    graph = monaco_graph()
    with zenoh.open(router_config(router_rt)) as router:
        runtime = RuntimeSettings(
            rig="browser", zenoh_connect=[f"tcp/127.0.0.1:{listening_port(router)}"], zenoh_listen=["tcp/127.0.0.1:0"]
        )
        env = bus_env(runtime, WF_CLOCK="sim")
        commands = {
            "sim": ["--set", f"scenario={SCENARIO}", "--set", "camera_rate_hz=2", "--set", "width_px=160",
                    "--set", "height_px=120", "--set", "labels=false"],
            "localization": [],
            # Routing holds a destination for a pose within 10 m or 20 s of the walk; the walk's first fixes are
            # ±14 m for about 15 s of it, which a loaded machine stretches past the click test's wait. That hold has
            # its own test (test_routing_service); here the click is planned from the next pose.
            "routing": ["--set", f"map={graph}", "--set", "plan_wait_s=0"],
            "guidance": [],
            "dashboard": ["--set", "port=0", "--set", f"operator_password={OPERATOR}",
                          "--set", f"viewer_password={VIEWER}", "--set", f"map={graph}"],
        }  # fmt: skip
        procs = {name: start(["run", name, *args], env) for name, args in commands.items()}
        outputs = {name: Output(p) for name, p in procs.items()}
        try:
            url = outputs["dashboard"].wait_for(LISTENING, START_S)[1]
            with zenoh.open(zenoh_config(runtime)) as session:
                watch = Watch(session, runtime.rig, "user.command", "dashboard")
                yield Walk(url, runtime, session, watch, (scenario.destination.lat, scenario.destination.lon))
                watch.close()
        finally:
            for p in procs.values():
                p.send_signal(signal.SIGTERM)
            for p in procs.values():
                try:
                    p.wait(15)
                except subprocess.TimeoutExpired:
                    p.kill()


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])
        yield browser
        browser.close()


def logged_in(browser: Browser, walk: Walk, password: str) -> Page:
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.goto(walk.url)
    page.get_by_label("Password").fill(password)
    page.get_by_role("button", name="Log in").click()
    page.locator("#live").wait_for(state="visible", timeout=10_000)
    return page


# The time (Date.now()) a cue log entry with the given text first appears, in window.seenAtMs.
SEEN_AT = """text => {
  window.seenAtMs = null;
  const log = document.getElementById("cues");
  new MutationObserver((_, observer) => {
    if ([...log.querySelectorAll("li")].some(li => li.textContent.includes(text))) {
      window.seenAtMs = Date.now();
      observer.disconnect();
    }
  }).observe(log, { childList: true, subtree: true, characterData: true });
}"""


def live(page: Page, section: str) -> object:
    return page.evaluate(f"() => window.wayfinder.live.sections[{section!r}] || null")


@pytest.mark.e2e
def test_nothing_is_shown_before_a_login_and_a_wrong_password_is_refused(browser: Browser, walk: Walk):
    page = browser.new_page()
    page.goto(walk.url)
    page.locator("#login").wait_for(state="visible", timeout=10_000)
    assert page.locator("#live").is_hidden()
    page.get_by_label("Password").fill("not-the-password")
    page.get_by_role("button", name="Log in").click()
    page.get_by_role("alert").filter(has_text="wrong password").wait_for(timeout=5_000)
    assert page.locator("#live").is_hidden()
    page.close()


@pytest.mark.e2e
def test_the_pose_moves_on_the_map(browser: Browser, walk: Walk):
    page = logged_in(browser, walk, VIEWER)
    page.wait_for_function("() => window.wayfinder.live.sections.pose", timeout=START_S * 1000)
    first = live(page, "pose")
    page.wait_for_function(
        "p => { const q = window.wayfinder.live.sections.pose; return q.lat !== p.lat || q.lon !== p.lon; }",
        arg=first,
        timeout=30_000,
    )
    assert live(page, "truth") is not None
    assert "±" in page.locator("#pose-text").inner_text()
    page.close()


@pytest.mark.realtime
def test_a_published_cue_is_in_the_log_within_1_s(browser: Browser, walk: Walk):
    page = logged_in(browser, walk, VIEWER)
    page.wait_for_function("() => window.wayfinder.live.sections.services", timeout=START_S * 1000)
    text = f"test cue {time.monotonic_ns()}"
    # When the page shows it, on the page's clock (the host's wall clock, as this process's): Playwright's own polling
    # of the page, not the page, took up to 0.1 s more under load.
    page.evaluate(SEEN_AT, text)
    cue = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, text=text, reason="browser test", priority=2)
    published_ms = time.time() * 1e3
    walk.session.put(registry.topic("guidance.cue").key(walk.runtime.rig), cue.SerializeToString())
    page.wait_for_function("() => window.seenAtMs !== null", timeout=bound_s(5) * 1000)
    assert page.evaluate("() => window.seenAtMs") - published_ms < bound_s(1.0) * 1e3
    page.close()


@pytest.mark.e2e
def test_a_click_on_the_map_sets_the_destination_the_route_appears_and_a_route_profile_replans_it(
    browser: Browser, walk: Walk
):
    page = logged_in(browser, walk, OPERATOR)
    page.wait_for_function("() => window.wayfinder.live.sections.pose", timeout=START_S * 1000)
    page.get_by_label("Follow the walker").uncheck()
    for _ in range(2):
        page.get_by_role("button", name="Zoom out").click()
    x, y = page.evaluate("([lat, lon]) => window.wayfinder.clientPoint(lat, lon)", list(walk.destination))
    box = page.locator("#map").bounding_box()
    assert box["x"] < x < box["x"] + box["width"] and box["y"] < y < box["y"] + box["height"], (x, y, box)
    page.mouse.click(x, y)
    page.locator("#commands li", has_text="set_destination").wait_for(timeout=5_000)
    # Acted on: routing's route, planned from the next pose; on a loaded machine in seconds.
    page.locator("#commands li.acted", has_text="set_destination").wait_for(timeout=30_000)
    page.wait_for_function(
        "() => { const r = window.wayfinder.live.sections.route; return r && r.found && r.points.length > 1; }",
        timeout=5_000,
    )
    assert "route" in page.locator("#guidance-text").inner_text()
    sent = [c for c in walk.commands.snapshot() if c.kind == audio_pb2.USER_COMMAND_KIND_SET_DESTINATION]
    lat, lon = (float(v) for v in sent[-1].argument.split(","))
    assert abs(lat - walk.destination[0]) < 2e-5 and abs(lon - walk.destination[1]) < 2e-5  # within 2 m
    first = live(page, "route")
    assert first["profile"] == "default"
    page.get_by_label("Route profile").select_option("cautious")
    page.get_by_role("button", name="Replan with profile").click()
    page.locator("#commands li.acted", has_text="set_route_profile cautious").wait_for(timeout=30_000)
    page.wait_for_function(
        "id => { const r = window.wayfinder.live.sections.route; return r && r.id > id && r.profile === 'cautious'; }",
        arg=first["id"],
        timeout=5_000,
    )
    assert "(cautious)" in page.locator("#guidance-text").inner_text()
    page.close()


@pytest.mark.e2e
def test_a_viewer_cannot_send_commands(browser: Browser, walk: Walk):
    page = logged_in(browser, walk, VIEWER)
    before = walk.commands.count()
    assert page.get_by_role("button", name="Stop guidance").is_disabled()
    assert page.get_by_label("Destination: street or place").is_disabled()
    assert page.get_by_label("Route profile").is_disabled()
    assert page.locator("#viewer-note").is_visible()
    status = page.evaluate(
        """() => fetch('/api/command', {method: 'POST', headers: {'Content-Type': 'application/json'},
                                         body: JSON.stringify({kind: 'pause'})}).then(r => r.status)"""
    )
    assert status == 403
    box = page.locator("#map").bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 3)
    token = httpx2.post(f"{walk.url}/api/login", json={"password": OPERATOR}).json()["token"]
    fence = httpx2.post(
        f"{walk.url}/api/command", json={"kind": "repeat_last"}, headers={"Authorization": f"Bearer {token}"}
    )
    assert fence.status_code == 202
    wait_until(lambda: walk.commands.count() > before, 5, "the operator's command on the bus")
    assert [c.kind for c in walk.commands.snapshot()[before:]] == [audio_pb2.USER_COMMAND_KIND_REPEAT_LAST]
    page.close()


@pytest.mark.e2e
def test_the_simulated_cameras_preview_is_shown(browser: Browser, walk: Walk):
    page = logged_in(browser, walk, VIEWER)
    page.wait_for_function(
        "() => { const img = document.getElementById('preview'); return !img.hidden && img.naturalWidth > 0; }",
        timeout=START_S * 1000,
    )
    assert page.locator("#preview-none").is_hidden()
    page.close()
