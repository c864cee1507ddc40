"""Generate Python from proto/ with the pinned protoc (grpcio-tools), and check the committed copy."""

from __future__ import annotations

import filecmp
import tempfile
from pathlib import Path

from grpc_tools import protoc

from wayfinder.settings import REPO_ROOT

PROTO_ROOT = REPO_ROOT / "proto"
GENERATED_ROOT = REPO_ROOT
GENERATED_DIR = Path("wayfinder") / "msgs"


def sources() -> list[Path]:
    return sorted(PROTO_ROOT.glob("wayfinder/msgs/*.proto"))


def generate(out_root: Path) -> list[Path]:
    """Write *_pb2.py and *_pb2.pyi for every proto under out_root/wayfinder/msgs."""
    (out_root / GENERATED_DIR).mkdir(parents=True, exist_ok=True)
    args = ["protoc", f"-I{PROTO_ROOT}", f"--python_out={out_root}", f"--pyi_out={out_root}"]
    rc = protoc.main(args + [str(p.relative_to(PROTO_ROOT)) for p in sources()])
    if rc != 0:
        raise RuntimeError(f"protoc failed with exit code {rc}")
    return sorted((out_root / GENERATED_DIR).glob("*_pb2.py*"))


def stale_files() -> list[str]:
    """Generated files whose committed copy differs from a fresh generation (or is missing/extra)."""
    with tempfile.TemporaryDirectory() as tmp:
        fresh = {p.name: p for p in generate(Path(tmp))}
        committed = {p.name: p for p in (GENERATED_ROOT / GENERATED_DIR).glob("*_pb2.py*")}
        names = set(fresh) | set(committed)
        return sorted(
            n
            for n in names
            if n not in fresh or n not in committed or not filecmp.cmp(fresh[n], committed[n], shallow=False)
        )
