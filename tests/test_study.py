"""Tests of bldc_course.study: a distributed study equals a serial one, resumes, survives a
lost worker, and refuses a bad spec in one line. The studies are tiny (pop 4, gen 2, a
0.3 s reference): the machine is shared."""

import json
import os
import signal
import subprocess
import sys

import pytest

from bldc_course import study
from bldc_course.params import ParameterError

pytest.importorskip("distributed")

TINY = {
    "name": "tiny",
    "seeds": [0, 1],
    "schemes": ["six-step", "foc"],
    "readings": ["band"],
    "references": ["steps"],
    "budgets": [[4, 2]],
    "duration": 0.3,
}
NUMBERS = ("key", "solution", "kp", "ki", "kd", "f1", "f2")


def _cluster(n=2):
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
        env={"NUMBA_NUM_THREADS": "1"},
    )  # fmt: skip
    return cluster, Client(cluster)


def _numbers(rows):
    return [tuple(r[c] for c in NUMBERS) for r in rows]


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    info = study.run_study(TINY, out, serial=True, progress=False)
    return out, info


def test_serial_study_writes_one_file_per_run_and_the_table(serial):
    out, info = serial
    assert info["total"] == info["computed"] == 4 and info["done_before"] == 0
    keys = [study.point_key(p) for p in study.grid(TINY)]
    assert sorted(p.stem for p in (out / "runs").glob("*.csv")) == sorted(keys)
    assert all((out / "fronts" / k / "pareto.csv").is_file() for k in keys)
    rows = study.read_table(out, keys)
    assert [r["key"] for r in rows] == sorted([r["key"] for r in rows], key=keys.index)
    r = rows[0]
    assert set(study.COLUMNS) <= set(r) and r["objective"] == "band:50" and r["pop"] == 4
    assert r["machine"] and r["numpy"] and r["pymoo"] and r["reference"] == "steps"
    # study.csv is the same table
    assert (out / "study.csv").read_text().count("\n") == len(rows) + 1


def test_two_worker_cluster_equals_serial_row_for_row(serial, tmp_path):
    cluster, client = _cluster(2)
    try:
        info = study.run_study(TINY, tmp_path, client=client, progress=False)
    finally:
        client.close()
        cluster.close()
    assert info["computed"] == 4
    keys = [study.point_key(p) for p in study.grid(TINY)]
    a = _numbers(study.read_table(serial[0], keys))
    b = _numbers(study.read_table(tmp_path, keys))
    assert a == b  # floats read back to the bit: equal gains, f1, f2


def test_stopped_study_resumes_with_only_the_missing_runs(serial, tmp_path):
    # a subset first (one seed), then the whole spec: only the other seed's runs are run
    first = study.run_study({**TINY, "seeds": [0]}, tmp_path, serial=True, progress=False)
    assert first["computed"] == 2
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "runs").iterdir()}
    lines = []
    info = study.run_study(TINY, tmp_path, serial=True, progress=lines.append)
    assert (info["done_before"], info["computed"]) == (2, 2)
    assert sum(line.startswith("[") for line in lines) == 2
    assert all((tmp_path / "runs" / n).stat().st_mtime_ns == t for n, t in stamps.items())
    # interrupted after one run (Ctrl-C): that run is kept whole, the rerun does the rest
    other = tmp_path / "interrupted"

    def stop(result, client):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        study.run_study(TINY, other, serial=True, progress=False, on_result=stop)
    assert len(list((other / "runs").glob("*.csv"))) == 1
    assert not list((other / "runs").glob(".*"))  # no temporary file left behind
    again = study.run_study(TINY, other, serial=True, progress=False)
    assert (again["done_before"], again["computed"]) == (1, 3)
    keys = [study.point_key(p) for p in study.grid(TINY)]
    assert _numbers(study.read_table(other, keys)) == _numbers(study.read_table(serial[0], keys))


def test_a_killed_worker_costs_only_its_runs_and_nothing_is_duplicated(tmp_path):
    spec = {**TINY, "seeds": [0, 1, 2]}  # 6 runs
    cluster, client = _cluster(2)
    killed = []

    def kill_a_busy_worker(result, cl):
        if killed:
            return
        busy = [w for w, keys in cl.processing().items() if keys]
        if busy:
            pid = cl.run(os.getpid, workers=[busy[0]])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    try:
        info = study.run_study(spec, tmp_path, client=client, progress=False,
                               on_result=kill_a_busy_worker)  # fmt: skip
    finally:
        client.close()
        cluster.close()
    assert killed, "no worker was busy after the first run: nothing was killed"
    assert info["computed"] == 6 and not info["failed"]
    keys = [study.point_key(p) for p in study.grid(spec)]
    rows = study.read_table(tmp_path, keys)
    assert sorted({r["key"] for r in rows}) == sorted(keys)
    pairs = [(r["key"], r["solution"]) for r in rows]
    assert len(pairs) == len(set(pairs))  # every run once
    assert len(list((tmp_path / "runs").iterdir())) == 6


def test_a_run_is_published_once(tmp_path):
    (tmp_path / "runs").mkdir()
    path = tmp_path / "runs" / "k.csv"
    assert study._publish(path, "first\n") is True
    assert study._publish(path, "second\n") is False  # a retried copy is dropped
    assert path.read_text() == "first\n" and sorted(os.listdir(tmp_path / "runs")) == ["k.csv"]


@pytest.mark.parametrize(
    "change, match",
    [({"seeds": []}, "spec seeds = \\[\\]: must be a non-empty list"),
     ({"seeds": [-1]}, "seeds\\[\\] = -1"),
     ({"schemes": ["sine"]}, "'sine': allowed are 'six-step', 'foc'"),
     ({"readings": ["thd"]}, "unknown reading 'thd'"),
     ({"references": ["ramp"]}, "'ramp': allowed are steps, smooth"),
     ({"variations": [{"L": 1.2}]}, "'L': allowed are R, Ls, ke, J, B"),
     ({"variations": [{"J": 0}]}, "J factor 0: must be a number > 0"),
     ({"budgets": [[2, 3]]}, "budgets pop = 2: must be a whole number >= 4"),
     ({"budget": [[4, 2]]}, "unknown key 'budget'")],
)  # fmt: skip
def test_bad_spec_is_refused_in_one_line(change, match):
    with pytest.raises(ParameterError, match=match) as err:
        study.check_spec({**TINY, **change})
    assert "\n" not in str(err.value)


def test_same_point_same_key_reading_spelled_either_way():
    a = study.grid({**TINY, "readings": ["band"]})
    b = study.grid({**TINY, "readings": ["band:50"]})
    assert [study.point_key(p) for p in a] == [study.point_key(p) for p in b]
    c = study.grid({**TINY, "readings": ["band:100"]})
    assert not {study.point_key(p) for p in a} & {study.point_key(p) for p in c}


def _cli(*args, timeout=300):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "bldc_course", *args], capture_output=True,
                          text=True, timeout=timeout, env=env)  # fmt: skip


def test_cli_example_spec_is_valid_and_a_tiny_study_runs(tmp_path):
    r = _cli("study", "--example")
    assert r.returncode == 0
    assert study.check_spec(json.loads(r.stdout))["name"] == "example"
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({**TINY, "seeds": [0], "schemes": ["foc"],
                                "readings": ["hold"], "references": ["smooth"]}))  # fmt: skip
    r = _cli("study", str(spec), "--out", str(tmp_path / "out"), "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert "1 run(s) computed" in r.stdout and "[1/1] foc seed 0 hold:0.005 smooth" in r.stderr
    rows = study.read_table(tmp_path / "out")
    assert {x["objective_unit"] for x in rows} == {"N m"}
    r = _cli("study", str(spec), "--out", str(tmp_path / "out"), "--workers", "1")
    assert r.returncode == 0 and "0 run(s) computed, 1 already done" in r.stdout


@pytest.mark.parametrize(
    "args, match",
    [(("study",), "study needs SPEC"),
     (("study", "nope.json", "--out", "x"), "SPEC nope.json: No such file"),
     (("study", "--example", "--out", "x"), "--example prints a spec")],
)  # fmt: skip
def test_cli_study_errors_are_one_line(args, match):
    r = _cli(*args)
    assert r.returncode == 2 and match in r.stderr
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1


def test_cli_tune_takes_objective_and_reference(tmp_path):
    out = tmp_path / "run"
    r = _cli("tune", "--scheme", "foc", "--pop", "4", "--gen", "1", "--objective", "hold:0.002",
             "--reference", "smooth", "--out", str(out), "--no-progress")  # fmt: skip
    assert r.returncode == 0, r.stderr
    settings = json.loads((out / "settings.json").read_text())
    text = json.dumps(settings)
    assert "objective='hold:0.002'" in text and "reference='smooth'" in text
    assert "N m" in text
    r = _cli("tune", "--objective", "band:-3", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "f_cut = -3.0 Hz: allowed is f_cut > 0" in r.stderr


def test_a_variation_scales_the_simulated_motor_only():
    base = {**TINY, "seeds": [0], "schemes": ["foc"], "variations": [{}, {"J": 1.2}]}
    nominal, heavy = (study.run_point(p) for p in study.grid(base))
    assert heavy["rows"][0]["variation"] == "J*1.2" and nominal["rows"][0]["variation"] == "nominal"
    desc = heavy["run"].settings["evaluator"]
    assert "J=5.76e-07" in desc and "speed_gains=" in desc  # the nominal design, given
    assert heavy["run"].bounds[1].tolist() == nominal["run"].bounds[1].tolist()
    assert heavy["rows"][0]["f1"] != nominal["rows"][0]["f1"]


def test_cli_study_on_a_running_scheduler(tmp_path):
    cluster, client = _cluster(1)
    try:
        spec = tmp_path / "spec.json"
        spec.write_text(json.dumps({**TINY, "seeds": [3], "schemes": ["six-step"]}))
        r = _cli("study", str(spec), "--out", str(tmp_path / "out"), "--scheduler",
                 cluster.scheduler_address, "--no-progress")  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert "1 run(s) computed" in r.stdout and "[1/1]" not in r.stderr
        # this scheduler ran it (the CLI started no cluster of its own)
        assert any(p.startswith("bldc-run") for p in cluster.scheduler.task_prefixes)
    finally:
        client.close()
        cluster.close()
    assert len(study.read_table(tmp_path / "out")) >= 1


def test_a_run_of_other_code_is_not_taken_for_this_one(monkeypatch):
    """The key holds the code's fingerprint: an edited model does not resume an old study."""
    point = study.grid(TINY)[0]
    here = study.code_fingerprint()
    assert len(here) == 16 and here == study.code_fingerprint()
    assert study.point_key(point) == study.point_key(point, here)
    assert study.point_key(point, "0" * 16) != study.point_key(point, here)
    monkeypatch.setattr(study, "code_fingerprint", lambda: "f" * 16)
    assert study.point_key(point) == study.point_key(point, "f" * 16)
