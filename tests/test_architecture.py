"""The house: no import circle between packages, and a light ``hybridtrack.trackers``."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_no_package_imports_another_that_imports_it_back():
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "import_graph.py")], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0 and "circles: none" in proc.stdout, proc.stdout


def test_the_trackers_import_no_heavy_dependency():
    heavy = ("yaml", "pyproj", "cv2", "matplotlib", "onnxruntime", "scipy", "pynmea2", "torch")
    code = ("import sys, hybridtrack.trackers; "
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"hybridtrack.trackers imported {out.stdout.strip()}"
