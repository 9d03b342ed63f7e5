"""`python -m nauts_drake.cli ...` runs the `nauts-drake` command."""

import sys

from nauts_drake.cli import main

sys.exit(main())
