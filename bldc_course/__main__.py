"""``python -m bldc_course``: see :mod:`bldc_course.cli`."""

import sys

from .cli import main

sys.exit(main())
