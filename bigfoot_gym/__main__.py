"""Entry point for ``python -m bigfoot_gym``; same as the ``bigfoot`` command."""

import sys

from bigfoot_gym.cli import main

if __name__ == "__main__":
    sys.exit(main())
