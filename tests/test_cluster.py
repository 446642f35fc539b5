"""Sweeps and validation on a Dask LocalCluster of 2 worker processes: the same rows and the same
proof as in this process, and a worker killed mid-sweep costs nothing but time.

One cluster serves the module (starting one takes a few seconds) and is shut down at its end; the
missions are tiny (heuristic designs simulated at 10 ms, a handful of seeds)."""

from __future__ import annotations

import json
import os

import pytest
import yaml
from distributed.diagnostics.plugin import WorkerPlugin

from designer.campaign.sweep import make_spec, run_sweep
from designer.cli import main
from designer.cluster import ClusterError, Pool, open_pool
from designer.planning.heuristic import heuristic_design
from designer.simulation.montecarlo import campaign, report
from factories import mission, paper_dict, with_overrides


def _fast():
    return mission(design__kind="heuristic", simulation__dt=0.01)


def _without_wall_time(rows):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in rows]


@pytest.fixture(scope="module")
def pool():
    with open_pool(2) as p:
        assert p.workers == 2
        yield p


def test_a_sweep_on_the_cluster_gives_the_rows_of_the_serial_sweep(pool, tmp_path):
    m = _fast()
    spec = make_spec(["design.v_max=6,10", "dwell.bound=sharp,paper"], design="heuristic", validate=1)
    on_cluster = run_sweep(m, spec, tmp_path / "cluster", pool=pool)
    serial = run_sweep(m, spec, tmp_path / "serial")
    assert on_cluster.computed == serial.computed == 4
    assert _without_wall_time(on_cluster.rows) == _without_wall_time(serial.rows)
    assert {r["feasible"] for r in serial.rows} == {True, False}
    assert on_cluster.losses.workers == 0


def test_validate_on_the_cluster_equals_validate_here(pool):
    m = _fast()
    d = heuristic_design(m)
    seeds = range(0, 7)
    here = report(m, d, campaign(m, d, seeds))
    there = report(m, d, campaign(m, d, seeds, pool=pool, batch=2))
    assert there == here
    assert here["cases"]["random"]["runs"] == 7 and here["failure_count"] > 0  # the paper's heuristic fails stays_in_X_a


def test_validate_command_on_a_scheduler_writes_the_local_result(pool, tmp_path, capsys):
    path = tmp_path / "paper.yaml"
    path.write_text(yaml.safe_dump(with_overrides(paper_dict(), {"design.kind": "heuristic", "simulation.dt": 0.01})))
    address = pool.client.scheduler.address
    assert main(["validate", str(path), "--seeds", "4", "--scheduler", address, "--out", str(tmp_path / "remote")]) == 1
    assert main(["validate", str(path), "--seeds", "4", "--out", str(tmp_path / "local")]) == 1
    remote, local = (json.loads((tmp_path / f / "validation.json").read_text()) for f in ("remote", "local"))
    assert remote == local
    capsys.readouterr()


def test_an_unreachable_scheduler_is_a_clear_error():
    with pytest.raises(ClusterError, match=r"^--scheduler tcp://127.0.0.1:9: cannot connect"):
        with open_pool(scheduler="tcp://127.0.0.1:9", timeout=1.0):
            pass


class KillOnce(WorkerPlugin):
    """Kills the worker process the first time it starts one of designer's tasks (a marker file
    makes it once per cluster, whichever worker gets there first)."""

    name = "kill-once"

    def __init__(self, marker: str):
        self.marker = marker

    def transition(self, key, start, finish, **kwargs):
        if finish == "executing" and str(key).startswith("designer-"):
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL)
            except FileExistsError:
                return
            os.close(fd)
            os._exit(1)


def test_a_worker_killed_mid_sweep_costs_no_row(pool, tmp_path):
    m = _fast()
    spec = make_spec(["design.v_max=7,8,9,10"], design="heuristic")
    pool.client.register_plugin(KillOnce(str(tmp_path / "killed")))
    try:
        sweep = run_sweep(m, spec, tmp_path / "out", pool=pool)
    finally:
        pool.client.unregister_worker_plugin(KillOnce.name)
    assert (tmp_path / "killed").exists()
    assert sweep.losses.workers == 1 and sweep.losses.tasks >= 1
    assert not sweep.failed and [r["feasible"] for r in sweep.rows] == [True] * 4
    serial = run_sweep(m, spec, tmp_path / "serial")
    assert _without_wall_time(sweep.rows) == _without_wall_time(serial.rows)
    assert Pool().losses().workers == 0
