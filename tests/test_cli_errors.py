"""The command line on bad input and on interruption, through a subprocess as a user runs it.

Every bad input ends with exit code 2 and ONE line on stderr naming what was wrong and
what is allowed, never a traceback; Ctrl-C during ``tune`` exits with 130 and keeps the
finished generations as a loadable partial run; nothing already saved is replaced
unless asked, and a run that cannot be saved where asked is saved elsewhere.
"""

import os
import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from bldc_course.runs import load_run

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def cli(*args, cwd, timeout=300):
    """``python -m bldc_course ARGS`` in ``cwd``."""
    return subprocess.run(
        [sys.executable, "-m", "bldc_course", *args],
        capture_output=True, text=True, cwd=cwd, env=ENV, timeout=timeout,
    )  # fmt: skip


def script(code, *args, cwd, timeout=300):
    """Run ``code`` (which ends by calling the CLI's main with ``sys.argv``) in Python."""
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True, text=True, cwd=cwd, env=ENV, timeout=timeout,
    )  # fmt: skip


def assert_refused(p, *words):
    """Exit code 2, one line on stderr starting with 'error:', holding ``words``."""
    err = p.stderr.strip()
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert "Traceback" not in p.stderr, p.stderr
    assert len(err.splitlines()) == 1, err
    assert err.startswith("error: "), err
    for w in words:
        assert w in err, (w, err)
    return err


# --- the items of issue 16 -------------------------------------------------------------------
def test_negative_seed_is_refused(tmp_path):
    assert_refused(cli("simulate", "--seed", "-1", cwd=tmp_path), "--seed = -1", ">= 0")
    assert_refused(cli("tune", "--seed", "-1", cwd=tmp_path), "--seed = -1", ">= 0")
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("overwrite", [False, True])
def test_out_that_is_a_file_is_refused_and_kept(tmp_path, overwrite):
    f = tmp_path / "mine.txt"
    f.write_text("my notes")
    args = ["tune", "--out", str(f)] + (["--overwrite"] if overwrite else [])
    assert_refused(cli(*args, cwd=tmp_path), str(f), "is a file, not a folder", "allowed")
    assert f.read_text() == "my notes"


def test_out_that_cannot_be_created_is_refused_before_the_first_generation(tmp_path):
    """A folder below a file cannot be made (root or not); nothing runs (the progress bar,
    which is on, never shows) and nothing is left behind."""
    (tmp_path / "file").write_text("x")
    bad = tmp_path / "file" / "run"
    p = cli("tune", "--pop", "4", "--gen", "1", "--out", str(bad), cwd=tmp_path)
    assert_refused(p, f"--out {bad}", "cannot create the folder", "allowed")
    assert "NSGA-II" not in p.stderr
    if Path("/proc").is_dir():  # the example
        p = cli("tune", "--pop", "4", "--gen", "1", "--out", "/proc/nope/x", cwd=tmp_path)
        assert_refused(p, "--out /proc/nope/x", "cannot create the folder")
        assert "NSGA-II" not in p.stderr


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc")
def test_out_that_cannot_be_written_is_refused_before_the_first_generation(tmp_path):
    """/proc/self exists, so it is "created", but no file can be made in it (even by root):
    the test write refuses it."""
    p = cli("tune", "--pop", "4", "--gen", "1", "--out", "/proc/self", "--overwrite", cwd=tmp_path)
    assert_refused(p, "--out /proc/self", "cannot write in the folder")
    assert "NSGA-II" not in p.stderr


def test_out_that_holds_files_is_kept_without_overwrite(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert_refused(cli("tune", "--out", str(out), cwd=tmp_path), "not empty", "--overwrite")
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_empty_out_is_refused(tmp_path):
    assert_refused(cli("tune", "--out", "", cwd=tmp_path), "--out ''", "folder")
    assert not (tmp_path / "results").exists()


def test_a_population_too_large_for_memory_is_refused_with_its_bound(tmp_path):
    p = cli("tune", "--pop", "100000000", "--gen", "2", "--out", "r", cwd=tmp_path)
    err = assert_refused(p, "--pop 100000000", "memory", "GiB")
    largest = int(re.search(r"the largest population that fits is --pop (\d+)", err).group(1))
    assert 4 <= largest < 100000000
    assert not (tmp_path / "r").exists()  # refused before --out was made


@pytest.mark.parametrize(
    "args, words",
    [
        # not a number of the right count: the gains' own validator speaks
        (["simulate", "--position-gains", "-1,2"], ["--position-gains = '-1,2'", "3"]),
        (["simulate", "--speed-gains", "-1,2,3"], ["--speed-gains = '-1,2,3'", "2"]),
        (["simulate", "--pos", "-1,x,0"], ["--position-gains = '-1,x,0'"]),  # a prefix
        (["simulate", "--duty", "-2", "--duration", "0.01"], ["duty = -2.0", "-1 <= duty"]),
        (["simulate", "--duty", "-.5", "--duration", "-0.01"], ["duration = -0.01"]),
        (["simulate", "--duty", "0.5", "--load-torque", "-nan"], ["load_torque = nan"]),
        (["simulate", "--scheme", "foc", "--vq", "-inf"], ["v_dq"]),
        (["simulate", "--duty", "0.5", "--vdc", "-1e-3"], ["Vdc = -0.001", "0 < Vdc"]),
        (["tune", "--pop", "-1e3"], ["--pop", "invalid int value: '-1e3'"]),
    ],
)
def test_a_value_that_starts_with_minus_reaches_its_validator(tmp_path, args, words):
    p = cli(*args, cwd=tmp_path)
    assert "expected one argument" not in p.stderr
    assert_refused(p, *words)


def test_negative_position_gains_are_taken_as_the_gains(tmp_path):
    """``--position-gains -300,1000,0`` (no '=') reaches the simulation's checks: here the
    0.01 s run is refused for its length (or the gains for their sign), not by argparse."""
    p = cli("simulate", "--position-gains", "-300,1000,0", "--duration", "0.01", cwd=tmp_path)
    assert "expected one argument" not in p.stderr
    assert_refused(p)


@pytest.mark.parametrize("sub", [[], ["simulate"], ["tune"]])
def test_help_is_plain_text_with_defaults(tmp_path, sub):
    p = cli(*sub, "--help", cwd=tmp_path)
    assert p.returncode == 0 and p.stderr == ""
    assert "``" not in p.stdout and ":func:" not in p.stdout
    if sub == ["tune"]:
        assert re.search(r"--pop POP\s+population size, >= 4 \(default: 10\)", p.stdout)
        assert re.search(r"--gen GEN\s+generations, >= 1 \(default: 30\)", p.stdout)
        assert "(default: results/<scheme>)" in p.stdout
        assert "(default: six-step)" in p.stdout and "(default: switching)" in p.stdout
    if sub == ["simulate"]:
        assert "(default: 0)" in p.stdout and "(default: 12)" in p.stdout


# --- other bad inputs --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "args, words",
    [
        ([], ["required", "command"]),
        (["bogus"], ["invalid choice: 'bogus'"]),
        (["simulate", "--scheme", "sine"], ["invalid choice: 'sine'", "six-step"]),
        (["simulate", "--duty", "abc"], ["--duty", "invalid float value: 'abc'"]),
        (["simulate", "--duty", "nan"], ["duty = nan", "finite"]),
        (["simulate", "--duty", "0.5", "--duration", "0"], ["duration = 0.0", "> 0 s"]),
        (["simulate", "--duty", "0.5", "--duration", "inf"], ["duration = inf"]),
        (["simulate", "--duty", "0.5", "--duration", "1e12"], ["2e8 PWM periods"]),
        (["simulate", "--duty", "0.5", "--vdc", "0"], ["Vdc = 0.0"]),
        (["simulate", "--position-gains", "a,b,c"], ["--position-gains = 'a,b,c'"]),
        (["simulate", "--seed", "1.5"], ["--seed", "invalid int value: '1.5'"]),
        (["simulate", "--duration"], ["--duration", "expected one argument"]),
        (["simulate", "--inverter", "exact"], ["invalid choice: 'exact'"]),
        (["simulate", "--locked-rotor"], ["--locked-rotor is for open loop"]),
        (["simulate", "--scheme", "foc", "--duty", "0.5"], ["--duty is for --scheme six-step"]),
        (["simulate", "--vq", "2"], ["--vd/--vq are for --scheme foc"]),
        (["simulate", "--duty", "0.5", "--position-gains", "1,2,3"], ["for closed loop"]),
        (["tune", "--pop", "0"], ["--pop = 0", ">= 4"]),
        (["tune", "--pop", "3"], ["--pop = 3", ">= 4"]),
        (["tune", "--pop", "abc"], ["--pop", "invalid int value"]),
        (["tune", "--gen", "0"], ["--gen = 0", ">= 1"]),
        (["tune", "--gen", "-1"], ["--gen = -1", ">= 1"]),
        (["tune", "--scheme", "sine"], ["invalid choice: 'sine'"]),
        (["tune", "--out"], ["--out", "expected one argument"]),
        (["tune", "--json"], ["unrecognized arguments: --json"]),
    ],
)
def test_other_bad_input_gets_one_line(tmp_path, args, words):
    assert_refused(cli(*args, cwd=tmp_path), *words)
    assert not (tmp_path / "results").exists()


# --- interruption and saving -----------------------------------------------------------------
def test_ctrl_c_during_tune_keeps_the_finished_generations(tmp_path):
    """A real SIGINT once the progress bar shows a finished generation: exit 130, one
    message line after the bar, and the folder loads as a partial run."""
    out = tmp_path / "run"
    p = subprocess.Popen(
        [sys.executable, "-m", "bldc_course", "tune", "--pop", "4", "--gen", "100000",
         "--inverter", "average", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path, env=ENV,
    )  # fmt: skip
    os.set_blocking(p.stderr.fileno(), False)
    seen, deadline = b"", time.monotonic() + 300  # a timeout against a hang, not a measurement
    try:
        while not re.search(rb"\| *[1-9]\d*/100000 \[", seen):
            if p.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"tune ended or hung before a generation: {seen[-2000:]!r}")
            seen += p.stderr.read() or b""
            time.sleep(0.05)
        p.send_signal(signal.SIGINT)
        rest_out, rest_err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    err = (seen + rest_err).decode()
    assert p.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("interrupted: the ") and str(out) in last and "partial" in last
    with pytest.warns(RuntimeWarning, match="interrupted run"):
        run = load_run(out)
    assert run.interrupted and run.settings["interrupted"]
    done = run.settings["n_gen_done"]
    assert 1 <= done < 100000 == run.settings["n_gen"] and len(run.history) == done
    assert f"the {done} finished generation(s) of 100000" in last


#: Python run in a subprocess: the CLI's tune with a cheap synthetic evaluator (so no
#: simulation), which raises KeyboardInterrupt on its call number sys.argv[1] (0: never).
SYNTHETIC = """
import sys
import numpy as np
import bldc_course.tuning as T
from bldc_course.cli import main

stop = int(sys.argv[1])
calls = []

def make_evaluator(scheme, **kw):
    def ev(X):
        calls.append(1)
        if len(calls) == stop:
            raise KeyboardInterrupt
        u = X / np.array([2342.0, 1.4e6, 0.3])
        return u[:, 0], 1.0 - np.sqrt(np.clip(u[:, 0], 0, 1)) + u[:, 1], np.zeros(len(X), bool)
    ev.description = "synthetic"
    return ev

T.make_evaluator = make_evaluator
"""


def test_ctrl_c_before_the_first_generation_leaves_nothing(tmp_path):
    out = tmp_path / "a" / "b"
    code = SYNTHETIC + "sys.exit(main(sys.argv[2:]))"
    p = script(code, "1", "tune", "--out", str(out), "--no-progress", cwd=tmp_path)
    assert p.returncode == 130 and "Traceback" not in p.stderr
    assert p.stderr.strip() == "interrupted (Ctrl-C) before anything was finished: nothing saved"
    assert not (tmp_path / "a").exists()  # the folders made for --out are removed again


def test_ctrl_c_with_overwrite_keeps_the_earlier_run(tmp_path):
    """--overwrite was for a finished run: after Ctrl-C the earlier run stays, and the
    partial one goes beside it."""
    code = SYNTHETIC + "sys.exit(main(sys.argv[2:]))"
    out = tmp_path / "res"
    p = script(code, "0", "tune", "--gen", "5", "--out", str(out), "--no-progress", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    before = {f.name: f.read_bytes() for f in out.iterdir()}
    args = ["tune", "--gen", "5", "--out", str(out), "--overwrite", "--no-progress"]
    p = script(code, "4", *args, cwd=tmp_path)
    assert p.returncode == 130 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert str(tmp_path / "res-interrupted") in p.stderr
    assert {f.name: f.read_bytes() for f in out.iterdir()} == before
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        part = load_run(tmp_path / "res-interrupted")
    assert part.interrupted and len(part.history) == 3
    assert not load_run(out).interrupted


def test_a_run_that_cannot_be_saved_at_the_end_is_saved_elsewhere(tmp_path):
    """--out passed the test write, then saving fails (the disk filled up, say): the run
    goes to a temporary folder, and the one line says where."""
    code = SYNTHETIC + (
        "import bldc_course.runs as R\n"
        "real = R.save_run\n"
        "def save_run(run, folder, **kw):\n"
        "    if 'bldc_course-unsaved-run-' not in str(folder):\n"
        "        raise OSError(28, 'No space left on device')\n"
        "    return real(run, folder, **kw)\n"
        "R.save_run = save_run\n"
        "sys.exit(main(sys.argv[2:]))"
    )
    out = tmp_path / "res"
    p = script(code, "0", "tune", "--gen", "3", "--out", str(out), "--no-progress", cwd=tmp_path)
    assert p.returncode == 1 and "Traceback" not in p.stderr
    err = p.stderr.strip()
    assert len(err.splitlines()) == 1 and "No space left on device" in err, err
    rescue = Path(re.search(r"it was saved to (\S+) instead", err).group(1))
    try:
        run = load_run(rescue)
        assert len(run.history) == 3 and not run.interrupted
    finally:
        for f in rescue.iterdir():
            f.unlink()
        rescue.rmdir()
