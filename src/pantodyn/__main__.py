"""``python -m pantodyn`` runs the command line."""

import sys

from pantodyn.cli import main

sys.exit(main())
