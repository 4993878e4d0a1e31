"""The engine and the LoLA backend import with only numpy, scipy and msgpack (robot deploy)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

BLOCKED = ("mujoco", "matplotlib", "click", "tqdm", "imageio", "imageio_ffmpeg", "dask",
           "hypothesis", "pytest")

SCRIPT = textwrap.dedent("""
    import importlib.abc
    import sys

    BLOCKED = {blocked!r}

    class Blocker(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in BLOCKED:
                raise ModuleNotFoundError(f"blocked for this test: {{name}}")
            return None

    sys.meta_path.insert(0, Blocker())
    import naogait
    import naogait.backends.lola
    from naogait.backends.lola import LolaClient, LolaConfig
    import naogait.engine
    engine = naogait.WalkEngine(naogait.NaoModel.default(), naogait.engine.WalkConfig.nao_v6())
    client = LolaClient(engine, LolaConfig())
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
    print("LOADED", loaded)
""")


def test_engine_and_lola_backend_import_without_workstation_packages():
    script = SCRIPT.format(blocked=BLOCKED)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=Path(__file__).parent)
    assert proc.returncode == 0, proc.stderr
    assert "LOADED []" in proc.stdout


def test_the_blocker_does_block():
    # the same script must fail if a blocked package is imported (the check can fail)
    script = SCRIPT.format(blocked=BLOCKED) + "\nimport naogait.sim\n"
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=Path(__file__).parent)
    assert proc.returncode != 0 and "blocked for this test: mujoco" in proc.stderr
