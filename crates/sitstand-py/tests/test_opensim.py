"""model.osim + motion.mot in OpenSim 4.6: its inverse dynamics reproduces forces.sto
within 1 N·m RMS away from the first and last samples: five samples at each end are
left out, as OpenSim differentiates the coordinates through splines (sitstand has the
exact derivatives) and pd_rise starts with a jump of the acceleration (the PD step),
which a spline smears over a few samples. Inside, the two agree to a few hundredths
of a N·m: the models are the same.

Runs where OpenSim is there: `import opensim` works, or OPENSIM_PYTHON names a
Python that has it; skipped otherwise."""

import os
import subprocess
import sys

import numpy as np
import pytest

import sitstand

HERE = os.path.dirname(os.path.abspath(__file__))


def opensim_python():
    env = os.environ.get("OPENSIM_PYTHON")
    if env:
        return env
    try:
        import opensim  # noqa: F401
    except ImportError:
        return None
    return sys.executable


def read_storage(path):
    with open(path) as f:
        text = f.read()
    body = text.split("endheader\n", 1)[1].strip().splitlines()
    labels = body[0].split("\t")
    rows = np.array([[float(x) for x in l.split("\t")] for l in body[1:]])
    return {c: rows[:, k] for k, c in enumerate(labels)}


@pytest.mark.opensim
# unassisted runs: there the joint torques are the only generalised forces (an
# orthosis or a device adds forces that model.osim does not have)
@pytest.mark.parametrize("example", ["pd_rise", "ddp_healthy", "pd_rise_female"])
def test_opensim_inverse_dynamics_reproduces_forces_sto(root, tmp_path, example):
    py = opensim_python()
    if py is None:
        pytest.skip("OpenSim is not installed (pip install opensim, or set OPENSIM_PYTHON)")
    r = sitstand.run(root / "examples" / f"{example}.toml")
    r.write(tmp_path)
    subprocess.run(
        [py, os.path.join(HERE, "opensim_id.py"), tmp_path / "model.osim", tmp_path / "motion.mot", tmp_path],
        check=True,
        capture_output=True,
    )
    ours, theirs = read_storage(tmp_path / "forces.sto"), read_storage(tmp_path / "id.sto")
    moments = [c for c in ours if c.endswith("_moment")]
    assert moments
    for c in moments:
        t_ours, t_theirs = ours["time"], theirs["time"]
        assert len(t_theirs) == len(t_ours)
        d = (ours[c] - theirs[c])[5:-5]
        rms = float(np.sqrt(np.mean(d**2)))
        assert rms < 1.0, f"{c}: RMS {rms:.3f} N·m"
