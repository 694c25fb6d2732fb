import sys

from fsgl.cli import main

sys.exit(main())
