"""Worlds, robots, teacher and teleop import without dartpy and rerun; DART says what is missing."""

import subprocess
import sys

CODE = r"""
import sys
sys.modules["dartpy"] = None   # makes `import dartpy` fail
sys.modules["rerun"] = None
import hpsl.robots, hpsl.worlds, hpsl.worlds.dart, hpsl.robots.dart, hpsl.teacher, hpsl.demos
import hpsl.teleop
from hpsl.errors import DependencyNotInstalled
from hpsl.worlds import FakeWorld, apartment
FakeWorld(apartment(), seed=0).step([0.1, 0.0])
try:
    hpsl.worlds.dart.DartWorld(apartment())
except DependencyNotInstalled as exc:
    print("MISSING:", exc)
"""


def test_no_heavy_import_at_package_import_and_a_clear_message_when_needed():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                         cwd=".", timeout=60)
    assert out.returncode == 0, out.stderr
    assert "MISSING: 'dartpy' is needed for building worlds in DART" in out.stdout
    assert "pip install dartpy" in out.stdout
