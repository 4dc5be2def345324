"""Write the JSON Schema of every hypergoal file format into this folder (docs/bundle.md lists them).

    python docs/schemas/make_schemas.py          # rewrite the .schema.json files
    python docs/schemas/make_schemas.py --check  # exit 1 when a committed file differs from the code

Each schema is generated from the dataclasses the reader and the writer use (hypergoal.schema), so a client in
another language validates exactly what hypergoal accepts, except the rules across fields that each class's
``check`` adds (listed in the docs).
"""

from __future__ import annotations

import sys
from pathlib import Path

from hypergoal.config import schema_documents
from hypergoal.drivers.arm_config import ArmFile
from hypergoal.formats.keys import KeyMap
from hypergoal.goal_scene import GoalScene
from hypergoal.manifest import ArmInfo, ManifestDoc
from hypergoal.perturbations import PerturbationsFile
from hypergoal.robot import RobotFile
from hypergoal.schema import json_schema, render
from hypergoal.training.config import TrainConfig

FOLDER = Path(__file__).resolve().parent


def documents() -> dict[str, str]:
    """File name -> the text of its JSON Schema."""
    classes = {"manifest.schema.json": (ManifestDoc, "hypergoal bundle manifest.yaml"),
               "goal.schema.json": (GoalScene, "hypergoal goal.json"),
               "robot.schema.json": (RobotFile, "hypergoal robot description, config/robots/<robot>.yaml"),
               "arm.schema.json": (ArmFile, "hypergoal arm connection config, config/robots/<arm>.yaml"),
               "arm_info.schema.json": (ArmInfo, "the arm's ctl/info reply, as checked against a bundle"),
               "train.schema.json": (TrainConfig, "hypergoal training config, config/train/<name>.yaml"),
               "lerobot_keys.schema.json": (KeyMap, "hypergoal LeRobot key mapping, hypergoal-dataset --keys"),
               "perturbations.schema.json": (PerturbationsFile, "hypergoal camera perturbation levels, "
                                                                "config/eval/perturbations.yaml"),
               **schema_documents()}
    return {name: render(json_schema(cls, title=title, schema_id=name)) for name, (cls, title) in classes.items()}


def main(argv: list[str]) -> int:
    stale = []
    for name, text in documents().items():
        path = FOLDER / name
        if "--check" in argv:
            if not path.is_file() or path.read_text() != text:
                stale.append(name)
        else:
            path.write_text(text)
            print(path)
    if stale:
        print(f"out of date: {', '.join(stale)}; run python docs/schemas/make_schemas.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
