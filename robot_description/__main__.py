"""`python -m robot_description`: regenerate `hybrid5.urdf` from `hybrid5.toml`."""

import sys

from robot_description.urdf import main

sys.exit(main())
