import sys

from cardiokin.cli import main

sys.exit(main())
