"""``python -m walker``: the ``walker`` command line (``mitsuba_scenes.cli``).

The entry point is the one module of this package that reaches the renderer side: the command line renders,
so it lives with the renderer; the library modules of ``walker`` never import it.
"""

import sys

from mitsuba_scenes.cli import main

if __name__ == "__main__":
    sys.exit(main())
