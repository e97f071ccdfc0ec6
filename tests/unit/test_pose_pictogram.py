"""The display's pose pictograms (clients/godot/scripts/pose_pictogram.gd) are drawn from the held
postures of the pose templates: the angles kept in the script must be the templates' and cover
every pose a rhythm lane can ask for."""

import json
import re
from pathlib import Path

import numpy as np

from server.estimation.templates import CALISTHENICS_POSES, load_template
from server.games.rhythm import LANES

SCRIPT = Path(__file__).resolve().parents[2] / "clients" / "godot" / "scripts" / "pose_pictogram.gd"


def held_in_script() -> dict[str, np.ndarray]:
    block = re.search(r"const HELD := \{(.*?)\n\}", SCRIPT.read_text(), re.S)
    assert block, "pose_pictogram.gd has no HELD table"
    return {m[1]: np.array(json.loads(m[2])) for m in re.finditer(r'"(\w+)": (\[\[.*?\]\]),', block[1])}


def test_the_pictograms_are_the_pose_templates_held_postures() -> None:
    held = held_in_script()
    assert set(held) == set(LANES) == set(CALISTHENICS_POSES)
    for pose, angles in held.items():
        np.testing.assert_allclose(angles, load_template(pose).held, atol=1e-9, err_msg=pose)
