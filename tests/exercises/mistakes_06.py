"""Plausible wrong answers to lecture 6's exercises; each must fail the checks."""

MISTAKES = {
    "l06_knee": [
        # the min-f1 boundary taken as the knee
        "my_knee = 0",
        # the distance to the ideal point without normalising: f2's units swamp f1's
        "import numpy as np\n"
        "lo = EX_KNEE_FRONT.min(axis=0)\n"
        "my_knee = int(np.argmin(np.hypot(*(EX_KNEE_FRONT - lo).T)))\n",
        # the middle row of the table instead of a distance
        "my_knee = len(EX_KNEE_FRONT) // 2 - 1",
    ],
    "l06_floor": [
        # the factor 2 of the triangle forgotten
        "import numpy as np\n"
        "d = np.diff(np.concatenate([[trajectory.reference(0.0)], trajectory.targets]))\n"
        "my_floor = float(np.sum(d**2) / 80.0)\n",
        # the moves in degrees
        "import numpy as np\n"
        "d = np.diff(np.concatenate([[trajectory.reference(0.0)], trajectory.targets]))\n"
        "d = np.degrees(d)\n"
        "my_floor = float(np.sum(d**2) / (2 * 80.0))\n",
        # the old speed limit kept
        "import numpy as np\n"
        "d = np.diff(np.concatenate([[trajectory.reference(0.0)], trajectory.targets]))\n"
        "my_floor = float(np.sum(d**2) / (2 * 100.0))\n",
        # |d| instead of d squared
        "import numpy as np\n"
        "d = np.diff(np.concatenate([[trajectory.reference(0.0)], trajectory.targets]))\n"
        "my_floor = float(np.sum(np.abs(d)) / (2 * 80.0))\n",
    ],
}
