"""A second real four-camera recording: Pose2Sim's single-person demo, from its PyPI wheel.

No data is kept in the repo: `single_person()` downloads the pose2sim wheel with pip
(`pip download --no-deps pose2sim==0.10.49`, BSD-3-Clause like the shared multi-person demo) into
~/.cache/taiso/pose2sim (TAISO_POSE2SIM_CACHE overrides) and unpacks Demo_SinglePerson's four
videos (one person, 100 frames at 60 fps, 1080 or 1088 x 1920 portrait). The demo's calibration
file is byte for byte the shared multi-person recording's (the same four cameras), so the shared
Calib.toml, converted from it, serves both; `single_person()` checks that before use.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

from detector_real import CAMERAS, MULTI

CACHE = Path(os.environ.get("TAISO_POSE2SIM_CACHE", Path.home() / ".cache" / "taiso" / "pose2sim"))
SPEC, WHEEL = "pose2sim==0.10.49", "pose2sim-0.10.49-py3-none-any.whl"
DEMO = "Pose2Sim/Demo_SinglePerson"


def single_person() -> Path:
    """The folder of the demo's videos (cam01.mp4 ... cam04.mp4), fetched once."""
    videos = CACHE / "Demo_SinglePerson" / "videos"
    calib = CACHE / "Demo_SinglePerson" / "Calib.qca.txt"
    if not all((videos / f"{c}.mp4").exists() for c in CAMERAS) or not calib.exists():
        subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "-q", "-d", str(CACHE), SPEC],
                       check=True)  # fmt: skip
        videos.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(CACHE / WHEEL) as wheel:
            for c in CAMERAS:
                (videos / f"{c}.mp4").write_bytes(wheel.read(f"{DEMO}/videos/{c}.mp4"))
            calib.write_bytes(wheel.read(f"{DEMO}/calibration/Calib.qca.txt"))
    if calib.read_bytes() != (MULTI / "calibration" / "Calib.qca.txt").read_bytes():
        raise SystemExit(f"{calib}: not the shared recording's calibration; the shared Calib.toml does not apply")
    return videos


if __name__ == "__main__":
    print(single_person())
