"""``python -m antislip``: the command line."""

import sys

from antislip.app.cli import main

sys.exit(main())
