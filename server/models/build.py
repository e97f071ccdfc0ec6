"""`taiso models build`: npm package -> throwaway venv -> ONNX files in the cache, checksummed.

Idempotent: when every file in checksums.json is already cached with its recorded hash, nothing
runs. Otherwise (minutes the first time, mostly installing tensorflow-cpu):
1. a venv under the cache (`build-venv/`, reused while build-requirements.txt is unchanged) gets
   the pinned converter stack; the server's own environment never imports it;
2. `npm pack` fetches the package tarball, whose SHA-256 must be the recorded one;
3. `convert.py` runs in that venv (densify, tf2onnx, ONNX-vs-TFLite check);
4. each output must hash to its recorded value before it is moved into the cache.
A file lock makes concurrent builds (set-up and tests started together) wait for each other.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from server import models

HERE = Path(__file__).parent
REQUIREMENTS = HERE / "build-requirements.txt"
CONVERT_SCRIPT = HERE / "convert.py"


class BuildError(RuntimeError):
    code = "models.build_failed"


def _run(cmd: list[str], what: str, **kwargs) -> subprocess.CompletedProcess:
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    except FileNotFoundError:
        raise BuildError(f"{what}: `{cmd[0]}` is not installed") from None
    if done.returncode != 0:
        raise BuildError(f"{what} failed ({' '.join(cmd[:3])} ...):\n{done.stderr[-3000:]}")
    return done


@contextmanager
def _lock(root: Path):
    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".build.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def build_venv(log: Callable[[str], None]) -> Path:
    """The converter venv's python, created or refreshed when the pins change."""
    venv = models.cache_root() / "build-venv"
    python = venv / "bin" / "python"
    stamp = venv / ".requirements-sha256"
    want = models.sha256(REQUIREMENTS)
    if python.exists() and stamp.is_file() and stamp.read_text() == want:
        return python
    log(f"creating the converter venv in {venv} (tensorflow-cpu, tf2onnx, ai-edge-litert) ...")
    shutil.rmtree(venv, ignore_errors=True)
    _run([sys.executable, "-m", "venv", str(venv)], "creating the build venv")
    _run(
        [str(python), "-m", "pip", "install", "--quiet", "-r", str(REQUIREMENTS)],
        "installing the converter packages",
    )
    stamp.write_text(want)
    return python


def fetch_package(dest: Path, expected_sha256: str, log: Callable[[str], None]) -> Path:
    """`npm pack` the pinned package into dest, check its hash, unpack; returns package/."""
    spec = f"{models.PACKAGE}@{models.PACKAGE_VERSION}"
    log(f"fetching {spec} with npm pack ...")
    done = _run(["npm", "pack", spec, "--json", "--pack-destination", str(dest)], "npm pack", cwd=dest)
    tarball = dest / json.loads(done.stdout)[0]["filename"]
    got = models.sha256(tarball)
    if got != expected_sha256:
        raise BuildError(f"{tarball.name} has SHA-256 {got}, recorded {expected_sha256}")
    with tarfile.open(tarball) as tar:
        tar.extractall(dest, filter="data")
    return dest / "package"


def build(log: Callable[[str], None] = print, record: bool = False) -> Path:
    """Build the models into the cache unless they are there; returns the model directory.

    `record=True` writes the hashes of this build into checksums.json instead of checking them
    (for a maintainer who changed a pin or the converter; commit the file afterwards).
    """
    recorded = models.recorded_checksums()
    with _lock(models.cache_root()):
        if not record and all(s.state == "ok" for s in models.status()):
            log(f"models are up to date in {models.model_dir()}")
            return models.model_dir()
        python = build_venv(log)
        with tempfile.TemporaryDirectory(prefix="taiso-models-") as tmp:
            work = Path(tmp)
            src = fetch_package(work, recorded["package"]["sha256"], log)
            out = work / "out"
            log("converting TFLite -> ONNX and comparing the outputs ...")
            env = {**os.environ, "PYTHONHASHSEED": "0", "TF_CPP_MIN_LOG_LEVEL": "3"}
            done = _run(
                [
                    str(python),
                    str(CONVERT_SCRIPT),
                    str(src),
                    str(out),
                    str(out / models.REPORT_FILE),
                ],
                "conversion",
                env=env,
            )
            for line in done.stdout.splitlines():
                log("  " + line)
            digests = {p.name: models.sha256(p) for p in sorted(out.glob("*.onnx"))}
            if record:
                recorded["outputs"] = digests
                models.CHECKSUMS_FILE.write_text(json.dumps(recorded, indent=2) + "\n")
                log(f"recorded new checksums in {models.CHECKSUMS_FILE}")
            elif digests != recorded["outputs"]:
                bad = sorted(k for k in recorded["outputs"] if digests.get(k) != recorded["outputs"][k])
                raise BuildError(f"built files differ from checksums.json: {', '.join(bad)}")
            target = models.model_dir()
            target.mkdir(parents=True, exist_ok=True)
            for path in out.iterdir():
                shutil.move(str(path), str(target / path.name))
    log(f"models built in {target}")
    return target
