import sys

from aresim.cli.main import main

sys.exit(main())
