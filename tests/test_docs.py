"""The README stays true: its two commands, CI running the same test command (tier by tier), the topic table."""

from __future__ import annotations

import re

import pytest

from tests.helpers import TIERS
from wayfinder import registry
from wayfinder.settings import REPO_ROOT
from wayfinder.tools import compose

pytestmark = pytest.mark.unit

README = (REPO_ROOT / "README.md").read_text()


def test_readme_has_the_install_and_test_commands_and_ci_runs_the_same_test_command():
    commands = re.findall(r"^    (\S.*)$", README.split("## Two commands")[1].split("##")[0], re.M)
    assert commands == ["deploy/setup.sh && .venv/bin/wayfinder demo", ".venv/bin/pytest -q"]
    ci = (REPO_ROOT / ".ci" / "run").read_text().splitlines()
    # CI installs first, then runs the README's test command split by tier: together, every test.
    by_tier = [f"{commands[1]} -m {tier}" for tier in TIERS]
    assert ci[-len(TIERS) :] == by_tier
    assert "deploy/setup.sh" in ci and ci.index("deploy/setup.sh") < ci.index(by_tier[0])


def test_readme_topic_table_is_the_registry():
    assert registry.markdown_table() in README


def test_readme_lists_every_service_with_its_readme():
    for name in compose.load():
        assert f"(services/{name}/README.md)" in README
