"""``python -m retarget.cli``: the ``retarget`` command."""

import sys

from retarget.cli.main import main

sys.exit(main())
