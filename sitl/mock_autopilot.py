#!/usr/bin/env python3
"""Entry point of the mock ArduPilot fixed-wing autopilot (see sitl/README.md).

Run with the venv's interpreter: sitl/.venv/bin/python sitl/mock_autopilot.py --sysid N --link URL
"""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from sortie_sitl.runner import main  # noqa: E402  (sys.path first)

if __name__ == "__main__":
    sys.exit(main())
