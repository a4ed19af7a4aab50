import sys

from aresim_cli.main import main

sys.exit(main())
