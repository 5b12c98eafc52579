"""Render the procedural terrain to a PNG (dhim-render-terrain; --help).

A thin wrapper: the command lives in dhim.cli.render_terrain (the package is installed editable).
"""

import sys

from dhim.cli.render_terrain import main

if __name__ == "__main__":
    sys.exit(main())
