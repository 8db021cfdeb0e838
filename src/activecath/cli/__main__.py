"""``python -m activecath.cli`` is the ``activecath`` command."""

import sys

from . import main

sys.exit(main())
