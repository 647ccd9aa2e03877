"""``python -m fecharac``: see :mod:`fecharac.cli`."""

from bushride.cli import exit_process
from fecharac.cli import main

exit_process(main())
