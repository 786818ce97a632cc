"""``python -m ftc_arm_ros.cli``: the ``ftc_arm`` command."""

import sys

from . import main

sys.exit(main())
