"""bldc_course: cascaded position control of a BLDC gimbal motor, six-step and FOC.

A thin helper package for the course notebooks: parameters, plant, inverter, controllers,
objectives, python-control models, NSGA-II tuning, plots and widgets.  Physics modules
(params, plant, inverter, control, kernel, simulate, objectives, trajectory, linear,
statespace, tuning) never import matplotlib or ipywidgets; ``plots`` and ``widgets`` do.
"""

import os

from .defaults import default_gains, default_position_bounds
from .params import (
    TABLE_I,
    DrivePars,
    MotorPars,
    ParameterError,
    SimCfg,
    line_to_line_ke_motor,
    paper_motor,
    paper_text_drive,
)
from .pareto import select_solutions
from .runs import load_run, save_run
from .simulate import (
    LoopCfg,
    Result,
    default_trajectory,
    run_open_loop,
    simulate,
)
from .tuning import TuningRun, tune

#: True under the notebook tests (``BLDC_COURSE_TEST=1``): heavy cells shrink.
QUICK = os.environ.get("BLDC_COURSE_TEST") == "1"

__all__ = [
    "QUICK",
    "TABLE_I",
    "TuningRun",
    "DrivePars",
    "LoopCfg",
    "MotorPars",
    "ParameterError",
    "Result",
    "SimCfg",
    "default_gains",
    "default_position_bounds",
    "default_trajectory",
    "line_to_line_ke_motor",
    "load_run",
    "paper_motor",
    "paper_text_drive",
    "run_open_loop",
    "save_run",
    "select_solutions",
    "simulate",
    "tune",
]
