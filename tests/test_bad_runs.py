"""Runs that are physically meaningless say so (issue 16, part B).

Every bad input ends in one of two ways: refused before the run with one line naming what
was wrong and what is allowed (``ParameterError`` in the API, exit code 2 and one stderr
line on the command line, never a traceback), or a result flagged ``failed`` (or, closed
loop, not ``settled``) with a one-line reason. Valid runs keep their figures and stay well
inside every new tolerance.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bldc_course import objectives as obj
from bldc_course.display import markdown_table
from bldc_course.params import DrivePars, MotorPars
from bldc_course.trajectory import time_optimal_motion

S = sys.modules["bldc_course.simulate"]  # (the package's ``simulate`` is the function)
ROOT = Path(__file__).resolve().parent.parent
M, D = MotorPars(), DrivePars()
W_NL = D.Vdc / (2 * M.ke)  # no-load speed, 127.66 rad/s
T_STALL = M.ke * D.Vdc / M.R  # stall torque, 0.1007 N m


def cli(*args):
    """``python -m bldc_course simulate ARGS`` in a subprocess: (returncode, stdout, stderr)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run(
        [sys.executable, "-m", "bldc_course", "simulate", *args],
        capture_output=True, text=True, env=env, cwd=ROOT,
    )  # fmt: skip
    return p.returncode, p.stdout, p.stderr


def strict_json(text):
    """Parse JSON refusing NaN and inf (``json.loads`` accepts them by default)."""

    def refuse(name):
        raise ValueError(f"non-finite {name} in the output")

    return json.loads(text, parse_constant=refuse)


def refused_in_one_line(rc, err, start):
    assert rc == 2 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + start), err


# --- 4. torque_distortion and ripple_ratio: rounding near zero ----------------------------------
def test_torque_distortion_takes_a_denormal_rounding_of_the_bin_means():
    """A bin whose torque is 2.3e-162 N m: its square rounds to the denormal 5e-324 and the
    mean of squares to 0. That is rounding (a double has no relative precision there),
    not a mean of squares below the squared mean: f2 as for the consistent input."""
    fs, n = 1e3, 1000
    t = np.arange(n) / fs
    x = 0.01 * np.sin(2 * np.pi * 5 * t) + 1e-3 * np.sin(2 * np.pi * 300 * t)
    x[-100:] = 2.3e-162
    sq = x * x
    assert sq[-1] == 5e-324
    bad = sq.copy()
    bad[-100:] = 0.0
    f2 = obj.torque_distortion(x, fs, 50.0, torque_sq=bad)
    assert f2 == obj.torque_distortion(x, fs, 50.0, torque_sq=sq) and 0.05 < f2 < 0.2
    assert obj.ripple_ratio(2.3e-162, 0.0) == obj.ripple_ratio(2.3e-162, 5e-324)
    # a genuinely inconsistent input is still refused, naming the bin with plain numbers
    wrong = sq.copy()
    wrong[10] = 0.5 * sq[10]
    with pytest.raises(ValueError, match=r"torque_sq\[10\] = [0-9.e-]+ < torque\[10\]\*\*2"):
        obj.torque_distortion(x, fs, 50.0, torque_sq=wrong)
    with pytest.raises(ValueError, match="below the square of the mean"):
        obj.ripple_ratio(1e-3, 0.5e-6)


def test_the_lagged_time_optimal_torque_of_lecture_4_has_an_f2():
    """The case that raised: the fastest motion's torque through the current's lag decays
    to denormals in the holds; its 100 us bin means of the torque and of its square."""
    from bldc_course.simulate import default_trajectory

    _, _, T = time_optimal_motion(default_trajectory(), M, D, w_max=100.0, current_lag=True)
    x, sq = T.reshape(-1, 10).mean(axis=1), (T**2).reshape(-1, 10).mean(axis=1)
    assert np.any(sq < x * x)  # the rounding that was refused
    assert 1.0 < obj.torque_distortion(x, 1e4, torque_sq=sq) < 10.0


# --- 5. Markdown tables ------------------------------------------------------------------------
def test_markdown_table_escapes_pipes_in_titles_and_cells():
    text = markdown_table(["scheme", "max |S|"], [["six-step", "|x| = 1.3"], ["foc", 2.0]])
    lines = text.splitlines()
    assert lines[0] == r"| scheme | max \|S\| |"
    assert lines[2] == r"| six-step | \|x\| = 1.3 |"
    for line in lines:  # every line has two cells: three unescaped pipes
        assert len(line.replace(r"\|", "")) - len(line.replace(r"\|", "").replace("|", "")) == 3
