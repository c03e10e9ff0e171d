"""Plausible wrong answers to lecture 7's exercises: each must fail the question's checks.

``MISTAKES[name]`` lists Python sources that replace the solution cell of question
``name`` (see the graded-exercise format); they run in the lecture's namespace.
"""

_PARK = (
    "ia_, ib_, ic_ = i_abc_ex\n"
    "al_ = {k} * (2 * ia_ - ib_ - ic_) / 3\n"
    "be_ = {k} * (ib_ - ic_) / np.sqrt(3)\n"
    "ang = {angle}\n"
    "my_idq = (np.cos(ang) * al_ + np.sin(ang) * be_, -np.sin(ang) * al_ + np.cos(ang) * be_)"
)

MISTAKES = {
    "l07_park": [
        # power-invariant scaling: sqrt(2/3) instead of 2/3 (the vector sqrt(3/2) too long)
        _PARK.format(k="np.sqrt(1.5)", angle="p * theta_m_ex + np.pi"),
        # the mechanical angle taken as the electrical one (pole pairs forgotten)
        _PARK.format(k="1.0", angle="theta_m_ex + np.pi"),
        # the d axis at theta_e, not theta_e + pi (the package's convention ignored)
        _PARK.format(k="1.0", angle="p * theta_m_ex"),
    ],
    "l07_sixth_harmonic": [
        # the mechanical frequency: pole pairs forgotten
        "my_f_ripple = 6 * 85.0 / (2 * np.pi)",
        # the fundamental (electrical) frequency, not its sixth harmonic
        "my_f_ripple = p * 85.0 / (2 * np.pi)",
        # rad/s taken for Hz
        "my_f_ripple = 6 * p * 85.0",
    ],
    "l07_matched_gains": [
        # a pure P controller, stiff: the old check passed it (issue 18)
        "my_gains = [1500.0, 0.0, 0.0]",
        # a solution of the six-step front (its min-f2 end, seed 0), run on the matched drive
        "my_gains = [388.088786, 114469.084, 0.230964087]",
        # a soft P controller
        "my_gains = [250.0, 0.0, 0.0]",
    ],
}
