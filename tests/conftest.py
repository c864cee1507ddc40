"""Shared fixtures: a real zenoh router on a free loopback port, runtime settings pointing at it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import zenoh

from wayfinder.bus import free_port, zenoh_config
from wayfinder.settings import RuntimeSettings


@pytest.fixture
def router_port() -> Iterator[int]:
    """A zenoh session in router mode on a free loopback port, as the rig's router is."""
    port = free_port()
    runtime = RuntimeSettings(zenoh_mode="router", zenoh_listen=[f"tcp/127.0.0.1:{port}"], zenoh_connect=[])
    with zenoh.open(zenoh_config(runtime)):
        yield port


@pytest.fixture
def runtime(router_port: int) -> RuntimeSettings:
    return RuntimeSettings(rig="test", zenoh_connect=[f"tcp/127.0.0.1:{router_port}"],
                           zenoh_listen=["tcp/127.0.0.1:0"])


@pytest.fixture
def session(runtime: RuntimeSettings) -> Iterator[zenoh.Session]:
    with zenoh.open(zenoh_config(runtime)) as s:
        yield s
