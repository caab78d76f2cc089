"""Cohort sweeps from Python (docs/sweep.md): on a Dask LocalCluster with two
workers, in a local loop and by the command line, the same bytes; a finished
sweep is not run again; one case run alone; errors with the file and line."""

import json
import os

import pytest

import sitstand

# seed 003's unassisted rise, three joints, 150 knots: a fraction of a second a case
TEMPLATE = """method = "ddp"
[subject]
mass = 74.0
height = 1.72
sex = "male"
segments = "three_link_foot"
[task]
horizon = 1.5
weights = "unassisted_elderly"
[ddp]
dt = 0.01
q0 = [2.0071286397934789, -2.0071286397934789, 2.0943951023931953]
"""

# ten subjects of de Leva bodies, two with a knee weakness of their own
COHORT = """id,mass,height,sex,knee_torque_limit
A,60,1.60,female,
B,75,1.75,male,
C,90,1.80,male,
D,55,1.55,female,100
E,70,1.70,male,
F,80,1.78,male,
G,58,1.58,female,
H,85,1.82,male,
I,66,1.66,female,130
J,72,1.69,male,
"""

VARIANTS = {
    "variant": [
        {"id": "elderly"},
        {"id": "healthy", "set": {"task": {"weights": "healthy"}}},
    ]
}


@pytest.fixture
def inputs(tmp_path):
    (tmp_path / "t.toml").write_text(TEMPLATE)
    (tmp_path / "c.csv").write_text(COHORT)
    return tmp_path / "t.toml", tmp_path / "c.csv"


def files(out):
    """Every file of a sweep but its wall-clock times, as bytes."""
    got = {}
    for d, _, names in os.walk(out):
        for n in names:
            if n != "timing.json":
                p = os.path.join(d, n)
                with open(p, "rb") as f:
                    got[os.path.relpath(p, out)] = f.read()
    return got


def test_dask_local_cluster_gives_the_local_sweeps_bytes(inputs, tmp_path, cli):
    distributed = pytest.importorskip("distributed")
    template, cohort = inputs
    local = sitstand.sweep(template, cohort, VARIANTS, out=tmp_path / "local")
    assert len(local) == 20
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            seen = []
            rows = sitstand.sweep(template, cohort, VARIANTS, out=tmp_path / "dask", client=client, progress=lambda d, n: seen.append((d, n)))
    assert rows == local
    assert seen[-1] == (20, 20)
    a, b = files(tmp_path / "local"), files(tmp_path / "dask")
    assert sorted(a) == sorted(b)
    # 20 summaries, their trajectories, the cohort table and report: byte for byte
    assert sum(1 for k in a if k.endswith("summary.json")) == 20
    for k in a:
        assert a[k] == b[k], k
    with open(tmp_path / "dask" / "timing.json") as f:
        t = json.load(f)
    assert t["engine"] == "dask.distributed, 2 workers" and t["cases_run"] == 20
    # and the command line's sweep of the same inputs writes the same files
    v = tmp_path / "v.toml"
    v.write_text('[[variant]]\nid = "elderly"\n[[variant]]\nid = "healthy"\n[variant.set.task]\nweights = "healthy"\n')
    cli("sweep", template, "--cohort", cohort, "--variants", v, "--out", tmp_path / "cli", "--quiet")
    c = files(tmp_path / "cli")
    assert sorted(c) == sorted(a)
    for k in a:
        assert a[k] == c[k], k
    # the rows are the cohort table's, with the weakness held: |τ_knee| ≤ 100 for D
    d = next(r for r in rows if r["id"] == "D.none.elderly")
    assert d["status"].startswith("converged")
    assert d["peak_abs_tau_nm"][d["joints"].index("knee")] <= 100 + 1e-6


def test_a_finished_sweep_is_not_run_again(inputs, tmp_path):
    template, cohort = inputs
    variants = {"variant": [{"id": "elderly"}]}
    first = sitstand.sweep(template, cohort, variants, out=tmp_path / "s")
    again = sitstand.sweep(template, cohort, variants, out=tmp_path / "s")
    assert first == again
    with open(tmp_path / "s" / "timing.json") as f:
        t = json.load(f)
    assert (t["cases_run"], t["cases_skipped"]) == (0, 10)


def test_one_case_run_alone(inputs, tmp_path):
    template, cohort = inputs
    plan, cases, ids = sitstand.sweep_plan(template, cohort, VARIANTS, out=tmp_path / "o")
    assert ids[:3] == ["A.none.elderly", "A.none.healthy", "B.none.elderly"]
    r = sitstand.sweep_case(cases[1], tmp_path / "o")
    assert r["ran"] and r["row"]["id"] == "A.none.healthy"
    with open(tmp_path / "o" / "cases" / "A.none.healthy" / "summary.json") as f:
        assert r["summary"] == json.load(f)
    assert r["row"]["objective"] == r["summary"]["objective"]
    # the case is the template with its overrides: run as a scenario, the same summary
    with open(tmp_path / "o" / "cases" / "A.none.healthy" / "scenario.toml") as f:
        text = f.read()
    assert 'weights = "healthy"' in text and "mass = 60.0" in text
    direct = sitstand.run(str(tmp_path / "o" / "cases" / "A.none.healthy" / "scenario.toml"))
    assert direct.summary == r["summary"]
    again = sitstand.sweep_case(cases[1], tmp_path / "o")
    assert not again["ran"] and again["row"] == r["row"]


def test_bad_sweeps_raise_with_file_and_line(inputs, tmp_path):
    template, cohort = inputs
    cohort.write_text(COHORT.replace("C,90,", "C,900,"))
    with pytest.raises(ValueError, match=r"c\.csv:4: mass: 900 is not between 15 and 300 kg"):
        sitstand.sweep(template, cohort, VARIANTS, out=tmp_path / "x")
    cohort.write_text(COHORT)
    bad = {"variant": [{"id": "x", "set": {"task": {"weights": "athlete"}}}]}
    with pytest.raises(ValueError, match=r"scenario\.toml:\d+: task\.weights: unknown preset `athlete`"):
        sitstand.sweep(template, cohort, bad, out=tmp_path / "x")
