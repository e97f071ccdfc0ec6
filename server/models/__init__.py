"""Where the ONNX pose models live and whether they are intact; building them is `build`.

The models are not in the repository: `taiso models build` converts them from the npm package
`@mediapipe/pose` (see docs/models.md) into the user cache, `$XDG_CACHE_HOME/taiso/models/` or
`~/.cache/taiso/models/`. `checksums.json` (in the repository) holds the SHA-256 of the package and
of every built file, so a cached model is used only when its bytes are the recorded ones.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path

CHECKSUMS_FILE = Path(__file__).with_name("checksums.json")
PACKAGE = "@mediapipe/pose"
PACKAGE_VERSION = "0.5.1675469404"
# Bumped whenever the converter's outputs change, so checkouts of different builds keep separate caches.
CONVERTER_REVISION = 2
BUILD_NAME = f"blazepose-{PACKAGE_VERSION}-r{CONVERTER_REVISION}"
DETECTOR_FILE = "pose_detection.onnx"
LANDMARK_FILES = {
    "lite": "pose_landmark_lite.onnx",
    "full": "pose_landmark_full.onnx",
    "heavy": "pose_landmark_heavy.onnx",
}
# The same models with their heatmap output, for heatmap refinement (the files above lack it: it
# costs 5-9 % of the model's time, computed whether read or not).
HEATMAP_FILES = {name: file.replace(".onnx", "_heatmap.onnx") for name, file in LANDMARK_FILES.items()}
REPORT_FILE = "build-report.json"


class ModelsMissing(RuntimeError):
    """The ONNX models are not built (or not intact) in the cache."""

    code = "models.missing"


def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "taiso" / "models"


def model_dir() -> Path:
    return cache_root() / BUILD_NAME


def recorded_checksums() -> dict:
    return json.loads(CHECKSUMS_FILE.read_text())


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@dataclass(frozen=True)
class FileStatus:
    name: str
    path: Path
    state: str  # "ok", "missing" or "modified"


def status() -> list[FileStatus]:
    """State of every built file against checksums.json (hashes all of them: ~0.2 s)."""
    expected = recorded_checksums()["outputs"]
    out = []
    for name, digest in sorted(expected.items()):
        path = model_dir() / name
        state = "missing" if not path.is_file() else "ok" if sha256(path) == digest else "modified"
        out.append(FileStatus(name, path, state))
    return out


@cache
def _verified(path: Path, size: int, mtime_ns: int) -> bool:
    return sha256(path) == recorded_checksums()["outputs"].get(path.name)


def model_path(file_name: str) -> Path:
    """Path of one built model file, verified against its recorded checksum (once per process)."""
    path = model_dir() / file_name
    if not path.is_file():
        raise ModelsMissing(f"model {file_name} is not built: run `taiso models build` ({path})")
    st = path.stat()
    if not _verified(path, st.st_size, st.st_mtime_ns):
        raise ModelsMissing(f"model {path} does not match its recorded checksum: run `taiso models build` again")
    return path


def build_report() -> dict | None:
    """What the last build measured (ONNX vs TFLite differences), if the models are built."""
    path = model_dir() / REPORT_FILE
    return json.loads(path.read_text()) if path.is_file() else None
