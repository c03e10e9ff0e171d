"""Plausible wrong answers to lecture 3's exercises: each must fail the question's checks."""

MISTAKES = {
    "l03_operating_point": [
        # the load forgotten: the duty for 60 rad/s at no load
        "my_duty = float(six_step_point(omega=60.0).inputs[0])",
        # the per-phase figures: R, ke instead of the line-to-line 2R, 2ke
        "my_duty = (motor.ke * 60.0 + motor.R * (motor.B * 60.0 + 0.01) / motor.ke) / drive.Vdc",
        # ke taken twice: the back-EMF as 2 * (2 ke) omega
        "my_duty = (4 * motor.ke * 60.0 + 2 * motor.R * (motor.B * 60.0 + 0.01)"
        " / (2 * motor.ke)) / drive.Vdc",
    ],
    "l03_load_gain": [
        # friction alone: the back-EMF's damping forgotten
        "my_load_gain = -1.0 / motor.B",
        # the sign slipped: a load that speeds the motor up
        "my_load_gain = abs(float(tf_of(lin6, 'T_L', 'omega').dcgain()))",
        # the per-phase figures: -R / (R B + ke^2)
        "my_load_gain = -motor.R / (motor.R * motor.B + motor.ke**2)",
    ],
}
