"""``python -m agb_tools`` is the ``agb`` command."""
import sys

from agb_tools.cli import main

sys.exit(main())
