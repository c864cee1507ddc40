"""Opening an ONNX model for a service: one line naming the file when it is missing or corrupt, and the threads a
service on the shared cores may take."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import onnxruntime as ort  # type: ignore[import-untyped]


class ModelError(Exception):
    """The model file is missing, is not ONNX, or is not the model the service runs; str() is one line naming it."""


def open_session(
    path: Path, intra_op_threads: int, providers: Sequence[str] = ("CPUExecutionProvider",)
) -> ort.InferenceSession:
    """A session on intra_op_threads threads, one inter-op thread, sequential execution, idle threads yielding
    their core (depth keeps the other one)."""
    if not path.is_file():
        raise ModelError(f"{path}: no such model file")
    options = ort.SessionOptions()
    options.intra_op_num_threads = intra_op_threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    options.log_severity_level = 3
    try:
        return ort.InferenceSession(str(path), options, providers=list(providers))
    except Exception as exc:
        raise ModelError(f"{path}: not a loadable ONNX model ({one_line(exc)})") from None


def one_line(exc: BaseException, limit: int = 160) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."
