"""Plausible wrong answers to lecture 8's exercises: each must fail the question's checks.

``MISTAKES[name]`` lists Python sources that replace the solution cell of question
``name`` (see the graded-exercise format); they run in the lecture's namespace.
"""

MISTAKES = {
    "l08_seed_share": [
        # deciding from one seed (the paper's single run)
        "def my_share(F_a, F_b):\n    return float(np.min(F_b[0][:, 1]) < np.min(F_a[0][:, 1]))",
        # pooling the seeds: the lowest f2 over all runs of each scheme
        "def my_share(F_a, F_b):\n"
        "    return float(min(f[:, 1].min() for f in F_b) < min(f[:, 1].min() for f in F_a))",
        # a count of seeds, not a share
        "def my_share(F_a, F_b):\n"
        "    return float(sum(fb[:, 1].min() < fa[:, 1].min() for fa, fb in zip(F_a, F_b)))",
        # the wrong end of the front: comparing the f2 of the fast ends (min f1)
        "def my_share(F_a, F_b):\n"
        "    return float(np.mean([fb[np.argmin(fb[:, 0]), 1] < fa[np.argmin(fa[:, 0]), 1]\n"
        "                          for fa, fb in zip(F_a, F_b)]))",
    ],
    "l08_robust_f2": [
        # the controllers redesigned for the changed motor (simulate's default)
        "g_knee = select_solutions(fronts['foc', 0])['knee'].gains\n"
        "f2_nom = simulate('foc', g_knee, trajectory=trajectory).objectives['thd']\n"
        "f2_J = [simulate('foc', g_knee, motor=trap.scaled(J=f), trajectory=trajectory)"
        ".objectives['thd'] for f in (0.8, 1.2)]\n"
        "my_worst_f2 = max(abs(v / f2_nom - 1) for v in f2_J)",
        # per cent instead of a fraction
        "g_knee = select_solutions(fronts['foc', 0])['knee'].gains\n"
        "f2_nom = simulate('foc', g_knee, trajectory=trajectory, **kept('foc')).objectives['thd']\n"
        "f2_J = [simulate('foc', g_knee, motor=trap.scaled(J=f), trajectory=trajectory, "
        "**kept('foc')).objectives['thd'] for f in (0.8, 1.2)]\n"
        "my_worst_f2 = 100 * max(abs(v / f2_nom - 1) for v in f2_J)",
        # only the lighter rotor
        "g_knee = select_solutions(fronts['foc', 0])['knee'].gains\n"
        "f2_nom = simulate('foc', g_knee, trajectory=trajectory, **kept('foc')).objectives['thd']\n"
        "f2_J = simulate('foc', g_knee, motor=trap.scaled(J=1.2), trajectory=trajectory, "
        "**kept('foc')).objectives['thd']\n"
        "my_worst_f2 = abs(f2_J / f2_nom - 1)",
    ],
}
