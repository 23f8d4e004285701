"""``python -m topowrestle`` is the ``topowrestle`` command."""

import sys

from topowrestle.cli import main

sys.exit(main())
