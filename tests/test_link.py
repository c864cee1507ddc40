"""The routers' link policy (wayfinder/link.py) on a real router: what leaves through the link's interface (here
loopback, standing in for it) keeps every small message and at most LINK_FRAME_HZ frames."""

from __future__ import annotations

import threading
import time

import pytest
import zenoh

from tests.helpers import listening_port, router_config, wait_until
from wayfinder import registry
from wayfinder.bus import zenoh_config
from wayfinder.link import LINK_FRAME_HZ
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.process
RIG = "link"
SENT_HZ, SECONDS = 40.0, 2.0


def test_frames_cross_the_link_at_its_rate_and_safety_messages_all():
    runtime = RuntimeSettings(
        rig=RIG, zenoh_mode="router", zenoh_listen=["tcp/127.0.0.1:0"], zenoh_connect=[], zenoh_link_interfaces=["lo"]
    )
    with zenoh.open(router_config(runtime)) as router:
        client = RuntimeSettings(rig=RIG, zenoh_connect=[f"tcp/127.0.0.1:{listening_port(router)}"], zenoh_shm=False)
        frame, sonar = registry.topic("camera.stereo").key(RIG), registry.topic("sonar.ranges").key(RIG)
        heard = {frame: 0, sonar: 0}
        lock = threading.Lock()

        def on_sample(sample: zenoh.Sample) -> None:
            with lock:
                heard[str(sample.key_expr)] += 1

        with (
            zenoh.open(zenoh_config(client, mode="client")) as sub,
            zenoh.open(zenoh_config(client, mode="client")) as pub,
        ):
            subs = [sub.declare_subscriber(k, on_sample) for k in heard]
            pubs = {k: pub.declare_publisher(k) for k in heard}
            deadline = time.monotonic() + 5
            while heard[sonar] == 0 and time.monotonic() < deadline:  # until the subscriptions reached the router
                pubs[sonar].put(b"warm-up")
                time.sleep(0.05)
            with lock:
                heard.update({frame: 0, sonar: 0})
            sent = int(SENT_HZ * SECONDS)
            for _ in range(sent):
                pubs[frame].put(bytes(10_000))
                pubs[sonar].put(b"range")
                time.sleep(1 / SENT_HZ)
            wait_until(lambda: heard[sonar] >= sent, 2, "every safety message")
            for s in subs:
                s.undeclare()
    assert heard[sonar] == sent
    assert 0 < heard[frame] <= LINK_FRAME_HZ * SECONDS * 1.3 + 1, heard
