"""The rig's zenoh router: peers discover each other here; tools and the other host connect here."""

from __future__ import annotations

from wayfinder.service import Service, wait_stopped
from wayfinder.settings import NoSettings as Settings

ZENOH_MODE = "router"

__all__ = ["ZENOH_MODE", "Settings", "main"]


def main(service: Service, settings: Settings) -> None:
    service.ready()
    wait_stopped(service.stop)
