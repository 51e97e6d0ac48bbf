"""``python -m modworm.cli``: the ``modworm`` command."""

import sys

from modworm.cli import main

sys.exit(main())
