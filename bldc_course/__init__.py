"""bldc_course: cascaded position control of a BLDC gimbal motor, six-step and FOC.

A thin helper package for the course notebooks: parameters, plant, inverter, controllers,
objectives, python-control models, NSGA-II tuning, plots and widgets.
"""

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

__all__ = [
    "TABLE_I",
    "DrivePars",
    "MotorPars",
    "ParameterError",
    "SimCfg",
    "line_to_line_ke_motor",
    "paper_motor",
    "paper_text_drive",
]
