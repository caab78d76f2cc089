import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


def _cli():
    env = os.environ.get("SITSTAND_BIN")
    if env:
        return pathlib.Path(env)
    for p in (ROOT / "target" / "release" / "sitstand", shutil.which("sitstand")):
        if p and pathlib.Path(p).is_file():
            return pathlib.Path(p)
    return None


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def cli():
    """Run the command line: cli("run", path, "--out", dir) -> CompletedProcess."""
    exe = _cli()
    if exe is None:
        pytest.fail("the sitstand binary is needed: build it (cargo build --release) or set SITSTAND_BIN")

    def call(*args, check=True):
        r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
        if check and r.returncode != 0:
            raise AssertionError(f"sitstand {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
        return r

    return call


def pytest_configure(config):
    config.addinivalue_line("markers", "opensim: needs OpenSim (import opensim, or OPENSIM_PYTHON)")
