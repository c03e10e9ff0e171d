"""Plausible wrong answers to lecture 2's exercises: each must fail the question's checks.

``MISTAKES[name]`` lists Python sources that replace the solution cell of question
``name`` (see the graded-exercise format); they run in the lecture's namespace.
"""

MISTAKES = {
    "l02_dcm_speed": [
        # the duty-averaged model: the winding sees d Vdc, continuous conduction assumed
        "my_dcm_speed = 0.15 * drive.Vdc / (2 * motor.ke)",
        # duty times the no-load speed (the same reading, with friction)
        "my_dcm_speed = 0.15 * w0",
        # the back-EMF taken to reach Vdc: the current pulse (and the torque) vanish there
        "my_dcm_speed = drive.Vdc / (2 * motor.ke)",
        # ke taken twice in the line-to-line back-EMF (E = 4 ke omega)
        "def _s(w):\n"
        "    E = 4 * motor.ke * w\n"
        "    I_peak = (drive.Vdc - E) * 0.15 * drive.T_pwm / (2 * motor.Ls)\n"
        "    I_mean = 0.5 * I_peak * (0.15 * drive.T_pwm + I_peak * 2 * motor.Ls / E) "
        "/ drive.T_pwm\n"
        "    return 2 * motor.ke * I_mean - motor.B * w\n"
        "my_dcm_speed = brentq(_s, 1.0, drive.Vdc / (4 * motor.ke) * (1 - 1e-9))",
    ],
    "l02_euler_step": [
        # the stability limit taken for the accuracy limit
        "my_euler_step = 2 * motor.Ls / motor.R",
        # the paper's step, 1 / f_pwm
        "my_euler_step = drive.T_pwm",
        # the electrical time constant itself
        "my_euler_step = motor.Ls / motor.R",
        # a safe but far too small step (1 % of tau): not the largest
        "my_euler_step = 0.01 * motor.Ls / motor.R",
    ],
}
