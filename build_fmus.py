"""Build the FMUs and the SSP into build/: the entry point of ``fmus.build`` (see there).

    python build_fmus.py [--out build] [--only Plant ...]
"""
import sys

from fmus.build import main

if __name__ == "__main__":
    sys.exit(main())
