"""The package installs what it needs: a wheel carries the robot models and ``py.typed``, and
the models are found through the package, not through the source tree."""

import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_wheel_carries_the_models_and_the_type_marker(tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("pa_drake-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {
        "pa_drake/models/lwr4plus.urdf",
        "pa_drake/models/sponge_tool.sdf",
        "pa_drake/py.typed",
        "pa_drake/sweep/engine.py",
    } <= names


def test_the_models_are_found_through_the_package():
    from pa_drake.robot.plant import ARM_URDF, TOOL_SDF

    assert ARM_URDF.is_file() and TOOL_SDF.is_file()
    assert ARM_URDF.read_bytes() == (ROOT / "models" / "lwr4plus.urdf").read_bytes()
