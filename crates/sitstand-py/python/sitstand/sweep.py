"""Cohort sweeps from Python, locally or on a Dask cluster (docs/sweep.md).

The sweep's logic is the Rust core's (``sitstand sweep``): planning the cases
(cohort × impairments × variants, each case's scenario checked before anything
runs), running one case into ``out/cases/<id>/`` with its marker written last
(a finished case is skipped, so an interrupted sweep resumes), and the cohort
summary. This module only decides where each case runs: in this process, one
after the other, or on the workers of a ``dask.distributed`` client. The files
are the same bytes either way (wall-clock times apart, in ``timing.json``).
"""

import json
import os
import time

from . import _sitstand


def run_case(case, out):
    """Run one planned case (its JSON text, from :func:`plan`: the template with
    the case's overrides, as scenario text) into ``out/cases/<id>/`` and return
    ``{"row": {...}, "ran": bool, "seconds": float, "summary": {...}}``, the
    summary being the case's ``summary.json`` (None for a case whose pipeline
    stopped with an error). A case already finished there is read back, not run."""
    out = os.fspath(out)
    result = json.loads(_sitstand.sweep_run_case(case, out))
    path = os.path.join(out, "cases", result["row"]["id"], "summary.json")
    result["summary"] = None
    if os.path.exists(path):
        with open(path) as f:
            result["summary"] = json.load(f)
    return result


def _run_case_text(case, out):
    # workers return the outcome's JSON text: it is what sweep_finish reads, and
    # it crosses the network as a string, with no float changed on the way
    return _sitstand.sweep_run_case(case, out)


def plan(template, cohort, variants=None, out="results/sweep"):
    """Plan a sweep: ``(plan, cases, ids)``, the plan and every case as JSON text
    and the case ids. ``variants`` is a variants file, a dict of the same
    structure (``{"variant": [{"id": ..., "set": {...}, "unset": [...]}],
    "impairment": [...]}``) or None (the template alone). Bad input raises
    ``ValueError`` with the command line's one-line message."""
    return _sitstand.sweep_plan(template, cohort, variants, os.fspath(out))


def sweep(template, cohort, variants=None, out="results/sweep", client=None, progress=None):
    """Run ``template`` for every subject of ``cohort`` × impairment × variant
    and write ``out/cases/<id>/``, ``out/cohort.csv``, ``out/cohort.json``,
    ``out/report.html`` and ``out/timing.json``, as ``sitstand sweep`` does.

    ``client``: a ``dask.distributed.Client`` (``Client(LocalCluster(...))`` on
    one machine, ``Client("tcp://scheduler:8786")`` on a cluster whose workers
    see ``out`` on a shared file system and have this package installed); the
    cases are then mapped onto its workers. Without one, they run here one after
    the other. ``progress(done, total)`` is called as cases finish.

    Returns the cohort table's rows (dicts, in the plan's order)."""
    out = os.path.abspath(os.fspath(out))
    plan_json, cases, ids = plan(template, cohort, variants, out)
    total = len(cases)
    start = time.perf_counter()
    if client is None:
        outcomes = []
        for case in cases:
            outcomes.append(_run_case_text(case, out))
            if progress is not None:
                progress(len(outcomes), total)
        engine = "python, local loop"
    else:
        from distributed import as_completed

        # one task per case, keyed by the case id: a key is a name, not a hash of
        # the arguments, so that the case runs once even if submitted twice
        futures = client.map(_run_case_text, cases, out=out, key=[f"sitstand-case-{i}" for i in ids])
        done = 0
        for _ in as_completed(futures):
            done += 1
            if progress is not None:
                progress(done, total)
        outcomes = client.gather(futures)
        workers = len(client.scheduler_info().get("workers", {}))
        engine = f"dask.distributed, {workers} workers"
    seconds = time.perf_counter() - start
    return _sitstand.sweep_finish(plan_json, outcomes, out, seconds, engine)
