"""process.

The `polishplan` console script imports this package first: `_early_signals` gives a signal
that comes while the command starts one line and exit 130 / 143 (only in the command).
"""

from process import _early_signals  # noqa: F401
