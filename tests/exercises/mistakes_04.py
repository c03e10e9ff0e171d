"""Plausible wrong answers to lecture 4's exercises: each must fail the question's checks."""

MISTAKES = {
    "l04_pi_for_pm": [
        # the computation delay ignored: designed on the plant without z^-1
        "my_kp, my_ki = (float(g) for g in pi_for_crossover(P6_free, 300.0, 50.0))",
        # the wrong integrator: forward Euler Ts/(z - 1) instead of the kernel's Ts z/(z - 1)
        "my_kp, my_ki = (float(g) for g in pi_for_crossover(PLANT['six-step'], 300.0, 50.0,"
        " integrator=lambda zc: Ts / (zc - 1)))",
        # the continuous integrator 1/(j w) used as the discrete one
        "my_kp, my_ki = (float(g) for g in pi_for_crossover(PLANT['six-step'], 300.0, 50.0,"
        " integrator=lambda zc: 1 / (1j * np.angle(zc) / Ts)))",
        # a unit slip: 300 rad/s taken for 300 Hz
        "my_kp, my_ki = (float(g) for g in pi_for_crossover(PLANT['six-step'],"
        " 300.0 / (2 * math.pi), 50.0))",
    ],
    "l04_pm_no_overshoot": [
        # the default 60 deg: 7 % overshoot
        "my_pm = 60.0",
        # too cautious: no overshoot, but the bandwidth falls below 600 Hz
        "my_pm = 80.0",
        # a unit slip: 70 deg given in radians
        "my_pm = math.radians(70.0)",
    ],
}
