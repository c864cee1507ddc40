"""Shared fixtures: a real zenoh router on a loopback port it chose, runtime settings pointing at it; and the
check that every test has exactly one tier marker."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import zenoh

from tests.helpers import NO_SIMULATOR, SIMULATOR_MISSING, TIERS, listening_port, realtime_scale, router_config
from wayfinder.bus import zenoh_config
from wayfinder.settings import RuntimeSettings

# A test module that imports the simulator is skipped where its extra is missing, saying so (helpers.needs_simulator
# marks the tests that run it as a process).


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector):
    outcome = yield
    report = outcome.get_result()
    if SIMULATOR_MISSING and report.failed and "No module named 'pybullet'" in str(report.longrepr):
        report.outcome = "skipped"
        report.longrepr = (str(collector.path), 0, f"Skipped: {NO_SIMULATOR}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    outcome = yield
    report = outcome.get_result()
    if SIMULATOR_MISSING and report.failed and call.excinfo is not None:
        error = call.excinfo.value
        if isinstance(error, ModuleNotFoundError) and error.name == "pybullet":
            report.outcome = "skipped"
            report.longrepr = (str(item.path), 0, f"Skipped: {NO_SIMULATOR}")


def pytest_configure(config: pytest.Config) -> None:
    try:
        realtime_scale()  # a bad WF_REALTIME_SCALE stops the run before any test
    except ValueError as exc:
        raise pytest.UsageError(str(exc)) from None


@pytest.hookimpl(tryfirst=True)  # before -m deselects: the tiers cover the whole suite whatever is selected
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    wrong = []
    for item in items:
        tiers = sorted({m.name for m in item.iter_markers() if m.name in TIERS})
        if len(tiers) != 1:
            wrong.append(f"{item.nodeid}: {', '.join(tiers) or 'no tier'}")
    if wrong:
        raise pytest.UsageError(
            f"every test needs exactly one tier marker ({', '.join(TIERS)}):\n  " + "\n  ".join(wrong)
        )


@pytest.fixture
def router_port() -> Iterator[int]:
    """A zenoh session in router mode, as the rig's router is, on the loopback port the system gave it."""
    runtime = RuntimeSettings(zenoh_mode="router", zenoh_listen=["tcp/127.0.0.1:0"], zenoh_connect=[])
    with zenoh.open(router_config(runtime)) as router:
        yield listening_port(router)


@pytest.fixture
def runtime(router_port: int) -> RuntimeSettings:
    return RuntimeSettings(rig="test", zenoh_connect=[f"tcp/127.0.0.1:{router_port}"], zenoh_listen=["tcp/127.0.0.1:0"])


@pytest.fixture
def session(runtime: RuntimeSettings) -> Iterator[zenoh.Session]:
    with zenoh.open(zenoh_config(runtime)) as s:
        yield s
