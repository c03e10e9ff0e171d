"""Interactive panels for the lectures (ipywidgets): dial parameters, see the response.

Each panel is a small class that holds its sliders, an ``ipywidgets.Output`` and its last
result, with an ``update()`` method that simulates and redraws. The sliders call it; a
notebook test calls it directly (no front end needed), so every panel runs headless.
``widget`` is the ipywidgets box; a panel displays itself as that box. Sliders use
``continuous_update=False`` (kf_book's habit): a redraw simulates the motor and draws a
figure, which costs more than a frame. Figures come from :mod:`bldc_course.plots`.

A panel builds its figure once and, on a slider move, puts the new data into the figure's
lines and redraws only that figure (laid out on the first draw, then kept), sent to the
page as a PNG in an ``ipywidgets.Image``: a tenth of a second where displaying a new
figure each time (a second layout pass and a tight bounding box) took several.

The panels live in ``gains`` (position PID, speed PI), ``dashboard``, ``motor`` (lectures
1-3) and ``fronts`` (lectures 5 and 8); ``_common`` holds what they share. Physics
modules never import this package; it imports ipywidgets and (through plots)
matplotlib.
"""

from .dashboard import MOTORS, READINGS, TuningDashboard, find_front
from .fronts import FrontSortPanel, RobustnessPanel, front_sort_panel, robustness_panel
from .gains import PositionPIDPanel, SpeedPIPanel, position_pid_panel, speed_pi_panel
from .motor import (
    MotorModelPanel,
    OpenLoopPanel,
    OperatingPointPanel,
    motor_model_panel,
    open_loop_panel,
    operating_point_panel,
)

__all__ = [
    "PositionPIDPanel",
    "position_pid_panel",
    "SpeedPIPanel",
    "speed_pi_panel",
    "TuningDashboard",
    "MOTORS",
    "READINGS",
    "find_front",
    "OperatingPointPanel",
    "operating_point_panel",
    "MotorModelPanel",
    "motor_model_panel",
    "OpenLoopPanel",
    "open_loop_panel",
    "FrontSortPanel",
    "front_sort_panel",
    "RobustnessPanel",
    "robustness_panel",
]
