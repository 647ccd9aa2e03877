"""``python -m mbsim``: see :mod:`mbsim.cli`."""

from bushride.cli import exit_process
from mbsim.cli import main

exit_process(main())
