"""Issue 17: the helmet's share installs on linux/arm64 from wheels alone, on Python 3.11 to 3.13; only the
simulator's extra needs pybullet (no aarch64 wheel: the helmet's image could not build)."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from wayfinder.settings import REPO_ROOT

PROJECT = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]
AARCH64 = ("manylinux2014_aarch64", "manylinux_2_17_aarch64", "manylinux_2_28_aarch64")


@pytest.mark.unit
def test_the_simulator_is_an_extra_and_the_rig_runs_on_python_3_11_to_3_13():
    assert not [d for d in PROJECT["dependencies"] if d.startswith("pybullet")]
    assert any(d.startswith("pybullet") for d in PROJECT["optional-dependencies"]["sim"])
    assert PROJECT["requires-python"] == ">=3.11,<3.14"


def resolve(requirements: list[str], python: str, platforms: tuple[str, ...], tmp: Path) -> subprocess.CompletedProcess:
    """pip's resolution of `requirements` (pinned by constraints.txt) from binary wheels for another platform and
    Python, as `pip download --platform ... --only-binary=:all:` would fetch them, without fetching them."""
    (tmp / "requirements.txt").write_text("\n".join(requirements) + "\n")
    platform_args = [arg for p in platforms for arg in ("--platform", p)]
    return subprocess.run(
        [sys.executable, "-m", "pip", "install", "--dry-run", "--quiet", "--ignore-installed", "--only-binary=:all:",
         *platform_args, "--python-version", python, "--implementation", "cp", "--target", str(tmp / "target"),
         "--report", str(tmp / "report.json"), "-c", str(REPO_ROOT / "constraints.txt"),
         "-r", str(tmp / "requirements.txt")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip


@pytest.mark.process
@pytest.mark.parametrize("python", ["3.11", "3.13"])
def test_the_helmets_dependencies_resolve_to_aarch64_wheels(python: str, tmp_path: Path):
    result = resolve(PROJECT["dependencies"], python, AARCH64, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    installed = json.loads((tmp_path / "report.json").read_text())["install"]
    wheels = [i["download_info"]["url"].rsplit("/", 1)[-1] for i in installed]
    assert all(w.endswith(".whl") for w in wheels), wheels
    names = {i["metadata"]["name"].lower() for i in installed}
    assert {"eclipse-zenoh", "numpy", "opencv-python-headless", "onnxruntime"} <= names
    assert "pybullet" not in names


@pytest.mark.process
def test_the_simulator_alone_has_no_aarch64_wheel(tmp_path: Path):
    """Why it is an extra: were it a dependency, the helmet's arm64 image would not build."""
    sim = PROJECT["optional-dependencies"]["sim"]
    result = resolve(sim, "3.11", AARCH64, tmp_path)
    assert result.returncode != 0 and "pybullet" in result.stderr
