"""examples/distance_slice.py runs and writes a PNG of the slice."""

import os
import subprocess
import sys
from pathlib import Path

SOURCE = Path(os.environ.get("NLGEO_SOURCE_DIR", Path(__file__).resolve().parents[2]))


def test_distance_slice(tmp_path):
    out = tmp_path / "slice.png"
    run = subprocess.run([sys.executable, str(SOURCE / "examples" / "distance_slice.py"), str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "closed: False" in run.stdout and f"wrote {out}" in run.stdout
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000
