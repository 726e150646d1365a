"""cmake --install puts the module under NLGEO_PYTHON_INSTALL_DIR with an RPATH that finds the
installed libraries: Debian's Python imports it from a scratch prefix, and the nlgeo libraries it
loads are the prefix's, not the build tree's."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

BUILD = os.environ.get("NLGEO_BUILD_DIR")
CMAKE = os.environ.get("CMAKE_COMMAND", "cmake")
PYDIR = os.environ.get("NLGEO_PYTHON_INSTALL_DIR", "lib/python3/dist-packages")

PROBE = """
import numpy as np, nlgeo
s = nlgeo.signed_distance(nlgeo.Mesh(np.eye(3), [[0, 1, 2]]), [[0.0, 0.0, 0.0]])[0]
assert abs(abs(s[0]) - 3 ** -0.5) < 1e-15, s
print(nlgeo.__file__)
print("\\n".join(sorted({line.split()[-1] for line in open("/proc/self/maps") if "libnlgeo" in line})))
"""


@pytest.mark.skipif(BUILD is None, reason="needs NLGEO_BUILD_DIR (set by ctest)")
def test_installed_module_imports_from_the_prefix(tmp_path):
    prefix = tmp_path / "prefix"
    subprocess.run([CMAKE, "--install", BUILD, "--prefix", str(prefix)], check=True, capture_output=True)
    site = prefix / PYDIR
    assert list(site.glob("nlgeo*.so")), sorted(str(p) for p in prefix.rglob("*"))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_LIBRARY_PATH")}
    env["PYTHONPATH"] = str(site)
    run = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    module, *libraries = run.stdout.split()
    assert Path(module).parent == site
    assert libraries and all(lib.startswith(str(prefix)) for lib in libraries), libraries
