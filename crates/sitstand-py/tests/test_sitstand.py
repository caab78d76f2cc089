"""The Python package against the command line: same summaries, same files, same
inverse dynamics; and the errors a user meets."""

import csv
import json
import os
import threading
import time
import tomllib

import numpy as np
import pytest

import sitstand


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {c: np.array([float(r[k]) for r in rows[1:]]) for k, c in enumerate(rows[0])}


# ------------------------------------------------------------------ run


@pytest.mark.parametrize("example", ["pd_rise", "ddp_healthy", "patient_hip_unassisted"])
def test_run_summary_and_files_equal_the_cli(root, cli, tmp_path, example):
    path = root / "examples" / f"{example}.toml"
    r = sitstand.run(str(path))
    p = cli("run", path, "--out", tmp_path / "cli", "--quiet", check=False)
    # exit 3: an answer that fails a physics check (pd_rise's ZMP leaves the foot)
    assert p.returncode == (3 if r.warnings else 0), p.stderr
    with open(tmp_path / "cli" / "summary.json") as f:
        assert r.summary == json.load(f)
    assert r.status == r.summary["status"] and r.success
    assert r.checks == r.summary.get("checks", [])
    traj = read_csv(tmp_path / "cli" / "trajectory.csv")
    assert list(r.trajectory) == list(traj)
    for c, v in traj.items():
        assert isinstance(r.trajectory[c], np.ndarray)
        np.testing.assert_array_equal(r.trajectory[c], v, err_msg=c)
    # .write() writes the same files, byte for byte where the run determines them
    r.write(tmp_path / "py")
    names = lambda d: sorted(p.name for p in d.iterdir() if p.is_file())
    assert names(tmp_path / "py") == names(tmp_path / "cli")
    for f in ["summary.json", "trajectory.csv", "model.json", "model.osim", "motion.mot", "forces.sto"]:
        assert (tmp_path / "py" / f).read_bytes() == (tmp_path / "cli" / f).read_bytes(), f


def test_the_issue_one_liner(root):
    r = sitstand.run(os.path.join(root, "examples", "ddp_healthy.toml"))
    assert r.status == "converged"
    # standing at the end: the centre of mass near its upright height
    assert 0.8 < r.trajectory["com_y"][-1] < 1.1
    assert "gains.csv" in r.tables and all(isinstance(v, np.ndarray) for v in r.tables["gains.csv"].values())


def test_run_from_a_dict_equals_run_from_its_file(root):
    path = root / "examples" / "pd_rise.toml"
    with open(path, "rb") as f:
        d = tomllib.load(f)
    # numpy values are accepted where TOML wants numbers
    d["simulate"]["q0"] = np.array(d["simulate"]["q0"])
    a, b = sitstand.run(path), sitstand.run(d)
    assert a.summary == b.summary
    np.testing.assert_array_equal(a.trajectory["q_hip"], b.trajectory["q_hip"])


def test_scenario_errors_carry_the_cli_message(root, cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((root / "examples" / "pd_rise.toml").read_text().replace('method = "simulate"', 'method = "fly"'))
    r = cli("run", bad, "--out", tmp_path / "o", check=False)
    assert r.returncode == 2
    line = r.stderr.strip().splitlines()[-1].removeprefix("error: ")
    with pytest.raises(ValueError) as e:
        sitstand.run(str(bad))
    assert str(e.value) == line
    with pytest.raises(OSError):
        sitstand.run(str(tmp_path / "missing.toml"))
    with pytest.raises(ValueError, match="^scenario: "):
        sitstand.run(42)
    with pytest.raises(ValueError, match="unknown method `fly`"):
        sitstand.run({"method": "fly", "subject": {"preset": "narvaez2017"}})


def test_progress_callback_and_the_gil_is_released(root):
    events = []
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    t0 = time.perf_counter()
    try:
        r = sitstand.run(root / "examples" / "ddp_healthy.toml", progress=lambda e, info: events.append((e, info)))
    finally:
        t1 = time.perf_counter()
        stop.set()
        t.join()
    assert r.success
    assert any(e == "message" and "line" in i for e, i in events), events[:5]
    # the other thread ran while the solver did: the GIL was released
    during = [x for x in ticks if t0 < x < t1]
    assert len(during) > 10, (len(during), t1 - t0)

    def boom(e, info):
        raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        sitstand.run(root / "examples" / "ddp_healthy.toml", progress=boom)


# ------------------------------------------------------------------ Model

SUBJECT = dict(mass=60, height=1.6, sex="female", segments="three_link_foot")


def random_rows(n, nq, seed=7):
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(1.2, 2.0, n), rng.uniform(-2.0, 0.0, n), rng.uniform(0.0, 2.0, n)])[:, :nq]
    return q, rng.normal(size=(n, nq)), rng.normal(size=(n, nq)) * 3


def test_rnea_equals_sitstand_id(root, cli, tmp_path):
    m = sitstand.Model(**SUBJECT)
    assert m.joints == ["ankle", "knee", "hip"] and m.nq == 3
    q, v, a = random_rows(12, m.nq)
    # the same rows through `sitstand id`, with the velocities and accelerations given
    cols = ["time"] + [f"{p}_{j}" for p in ("q", "qd", "qdd") for j in m.joints]
    with open(tmp_path / "m.csv", "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(len(q)):
            f.write(",".join(repr(float(x)) for x in [0.01 * i, *q[i], *v[i], *a[i]]) + "\n")
    scen = (root / "examples" / "pd_rise.toml").read_text()
    scen = scen.replace('preset = "narvaez2017"', 'mass = 60\nheight = 1.6\nsex = "female"\nsegments = "three_link_foot"')
    (tmp_path / "subject.toml").write_text(scen)
    cli("id", "--model", tmp_path / "subject.toml", "--motion", tmp_path / "m.csv", "--out", tmp_path / "id.csv")
    ref = read_csv(tmp_path / "id.csv")
    tau = m.rnea(q, v, a)
    assert tau.shape == q.shape
    for k, j in enumerate(m.joints):
        np.testing.assert_allclose(tau[:, k], ref[f"tau_{j}"], rtol=0, atol=1e-12)
    # and the same through Model.inverse_dynamics, from the file and from a dict
    for motion in (str(tmp_path / "m.csv"), read_csv(tmp_path / "m.csv")):
        out = m.inverse_dynamics(motion)
        for j in m.joints:
            np.testing.assert_allclose(out[f"tau_{j}"], ref[f"tau_{j}"], rtol=0, atol=1e-12)


def test_batched_rows_equal_single_rows_and_the_dynamics_agree():
    m = sitstand.Model(preset="narvaez2017")
    q, v, a = random_rows(5, m.nq, seed=3)
    tau = m.rnea(q, v, a)
    M = m.mass_matrix(q)
    assert M.shape == (5, 3, 3)
    com = m.com(q)
    assert com.shape == (5, 2)
    for i in range(5):
        np.testing.assert_array_equal(tau[i], m.rnea(q[i], v[i], a[i]))
        np.testing.assert_allclose(M[i], M[i].T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(M[i]) > 0)
        # rnea = M a + h, with h = rnea at zero acceleration
        h = m.rnea(q[i], v[i], np.zeros(3))
        np.testing.assert_allclose(M[i] @ a[i] + h, tau[i], atol=1e-9)
        np.testing.assert_array_equal(com[i], m.com(list(q[i])))
    # forward dynamics inverts rnea
    np.testing.assert_allclose(m.forward_dynamics(q, v, tau), a, atol=1e-9)
    # standing upright: the centre of mass straight above the ankle
    assert abs(m.com([np.pi / 2, 0, 0])[0]) < 1e-12


def test_bad_input_raises_value_error_naming_the_argument():
    m = sitstand.Model(preset="narvaez2017")
    z = np.zeros(3)
    with pytest.raises(ValueError, match=r"^q: expected shape \(3,\) or \(rows, 3\), got \(4,\)"):
        m.rnea(np.zeros(4), z, z)
    with pytest.raises(ValueError, match=r"^a: expected shape"):
        m.rnea(z, z, np.zeros((2, 2, 3)))
    with pytest.raises(ValueError, match=r"^v: element 1 is not a finite number"):
        m.rnea(z, [0, np.nan, 0], z)
    with pytest.raises(ValueError, match=r"^q: row 1, element 2 is not a finite number"):
        m.com(np.array([[1, 1, 1], [1, 1, np.inf]]))
    # what numpy cannot make an array of numbers of: named too, not numpy's bare message
    with pytest.raises(ValueError, match=r"^q: expected an array of numbers \(.*could not convert string"):
        m.rnea(["a", "b", "c"], z, z)
    with pytest.raises(ValueError, match=r"^v: expected an array of numbers \("):
        m.forward_dynamics(np.zeros((2, 3)), [[0, 0, 0], [0, 0]], np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"^q: "):
        m.mass_matrix(None)
    with pytest.raises(ValueError, match=r"^tau: 2 rows but q is 1-D"):
        m.forward_dynamics(z, z, np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"^preset: unknown preset `nobody` \(known: "):
        sitstand.Model(preset="nobody")
    with pytest.raises(ValueError, match=r"^sex: "):
        sitstand.Model(mass=60, height=1.6, sex="other")
    with pytest.raises(ValueError, match=r"^mass: must be a positive number"):
        sitstand.Model(mass=float("nan"), height=1.6, sex="male")
    with pytest.raises(ValueError, match=r"^segments: unknown segment set"):
        sitstand.Model(mass=60, height=1.6, sex="male", segments="seven")
    with pytest.raises(ValueError, match=r"^preset: give either"):
        sitstand.Model(preset="narvaez2017", mass=60)
    with pytest.raises(ValueError, match=r"^motion: "):
        m.inverse_dynamics({"time": [0, 1], "q_ankle": [0, 1, 2]})


def test_presets_and_model_json():
    assert "narvaez2017" in sitstand.presets()
    m = sitstand.Model(preset="geravand2016_s1")
    j = m.to_json()
    assert j["source"] == m.source and "foot" in j
    assert abs(m.total_mass - sum(b["mass_kg"] for b in j["bodies"])) < 1e-12


# ------------------------------------------------------------------ OpenSim files


def test_to_osim_and_read_motion(root, tmp_path):
    m = sitstand.Model(**SUBJECT)
    m.to_osim(tmp_path / "m.osim")
    text = (tmp_path / "m.osim").read_text()
    for name in ["ankle_angle_r", "knee_angle_r", "hip_flexion_r", "WeldJoint", "<Body name=\"foot\">"]:
        assert name in text
    r = sitstand.run(root / "examples" / "pd_rise.toml")
    r.write(tmp_path / "run")
    mot = sitstand.read_motion(tmp_path / "run" / "motion.mot")
    for j in ["ankle", "knee", "hip"]:
        np.testing.assert_allclose(mot[f"q_{j}"], r.trajectory[f"q_{j}"], atol=1e-9)
    # the file itself holds OpenSim's conventions: degrees, 0 with the shank upright
    with open(tmp_path / "run" / "motion.mot") as f:
        lines = f.read().split("endheader\n")[1].splitlines()
    labels = lines[0].split("\t")
    first = [float(x) for x in lines[1].split("\t")]
    assert labels == ["time", "ankle_angle_r", "knee_angle_r", "hip_flexion_r"]
    np.testing.assert_allclose(first[1], np.degrees(r.trajectory["q_ankle"][0] - np.pi / 2), atol=1e-6)


def test_checks_and_warnings_of_pd_rise(root):
    r = sitstand.run(os.path.join(root, "examples", "pd_rise.toml"))
    # the PD law reaches the pose, but its ZMP leaves the foot by metres
    assert r.status == "completed_with_warnings" and r.success and r.warnings
    by_name = {c["name"]: c for c in r.checks}
    assert by_name["target_pose_reached"]["passed"]
    zmp = by_name["zmp_inside_support"]
    assert not zmp["passed"] and zmp["value"] > 1.0 and zmp["bound"] == "at_most"
    assert any(line.startswith("zmp_inside_support:") for line in r.failed_checks)
