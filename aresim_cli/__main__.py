import sys

from aresim.cli.main import console

sys.exit(console())
