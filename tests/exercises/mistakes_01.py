"""Plausible wrong answers to lecture 1's exercises: each must fail the question's checks.

``MISTAKES[name]`` lists Python sources that replace the solution cell of question
``name`` (see the graded-exercise format); they run in the lecture's namespace.
"""

MISTAKES = {
    "l01_jacobian_entry": [
        # the star point forgotten: the paper's phase-voltage entry, -ke f_a / Ls
        "my_dia_domega = -ke * fa / (L - M)",
        # the star point kept, but L where eq. 1 has L - M
        "my_dia_domega = -ke * (fa - (fa + fb + fc) / 3) / L",
        # the sign of the back-EMF term lost
        "my_dia_domega = ke * (fa - (fa + fb + fc) / 3) / (L - M)",
    ],
    "l01_loaded_speed": [
        # ke taken twice: Table I's 0.047 V s/rad read as 2 x the per-phase value
        "ke2 = 2 * motor.ke\n"
        "my_speed = (drive.Vdc - motor.R * 0.01 / ke2) / (2 * ke2 + motor.R * motor.B / ke2)",
        # the load forgotten: the no-load speed of section 6
        "my_speed = drive.Vdc / (2 * motor.ke + motor.R * motor.B / motor.ke)",
        # one phase instead of two in series
        "my_speed = (drive.Vdc - motor.R * 0.01 / motor.ke) / motor.ke",
        # the torque constant of Table I (kt = 0.07 N m/A) for the current
        "I = 0.01 / 0.07\nmy_speed = (drive.Vdc - 2 * motor.R * I) / (2 * motor.ke)",
    ],
}
