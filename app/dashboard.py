# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tune the cascade of a BLDC position drive
#
# Choose the scheme and the motor, dial the position PID `[kp, ki, kd]` and the speed PI
# (sliders, or type a value into a box and press Enter), and see the position, torque and
# speed of the closed loop on the course's trajectory, its objectives f1 (IAE of position,
# rad s) and f2 (torque distortion, -), and where it lands on the Pareto front the lectures
# saved for that scheme and motor. Served by `make app` (Voila); the composition is
# `bldc_course.widgets.TuningDashboard`.

# %%
import os

from bldc_course.widgets import TuningDashboard

TuningDashboard(os.environ.get("BLDC_COURSE_RESULTS") or None)
