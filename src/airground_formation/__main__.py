"""``python -m airground_formation <command>``."""

import sys

from airground_formation.cli import main

if __name__ == "__main__":
    sys.exit(main())
