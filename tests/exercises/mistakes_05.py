"""Plausible wrong answers to lecture 5's exercises; each must fail the checks."""

MISTAKES = {
    "l05_sort_front": [
        # equal in one objective taken as "not dominated" (strict < in both objectives)
        "my_ranks = [1, 1, 1, 1, 1, 1, 2, 1, 2]",
        # maximising instead of minimising
        "my_ranks = [3, 2, 1, 3, 2, 2, 1, 1, 1]",
        # only the first front found, everything else lumped into front 2
        "my_ranks = [1, 2, 1, 1, 2, 1, 2, 2, 2]",
    ],
    "l05_crowding": [
        # not normalised by the objective's range
        "import numpy as np\n"
        "f1, f2 = EX_FRONT[:, 0], EX_FRONT[:, 1]\n"
        "my_cd = np.full(len(EX_FRONT), np.inf)\n"
        "for i in range(1, len(EX_FRONT) - 1):\n"
        "    my_cd[i] = (f1[i + 1] - f1[i - 1]) + (f2[i - 1] - f2[i + 1])\n",
        # the boundary points given the one-neighbour gap instead of infinity
        "import numpy as np\n"
        "f1, f2 = EX_FRONT[:, 0], EX_FRONT[:, 1]\n"
        "s1, s2 = f1[-1] - f1[0], f2[0] - f2[-1]\n"
        "my_cd = np.zeros(len(EX_FRONT))\n"
        "for i in range(len(EX_FRONT)):\n"
        "    lo, hi = max(i - 1, 0), min(i + 1, len(EX_FRONT) - 1)\n"
        "    my_cd[i] = (f1[hi] - f1[lo]) / s1 + (f2[lo] - f2[hi]) / s2\n",
        # pymoo's mean instead of the paper's sum
        "import numpy as np\n"
        "f1, f2 = EX_FRONT[:, 0], EX_FRONT[:, 1]\n"
        "my_cd = np.full(len(EX_FRONT), np.inf)\n"
        "for i in range(1, len(EX_FRONT) - 1):\n"
        "    my_cd[i] = ((f1[i + 1] - f1[i - 1]) / (f1[-1] - f1[0])\n"
        "                + (f2[i - 1] - f2[i + 1]) / (f2[0] - f2[-1])) / 2\n",
    ],
}
