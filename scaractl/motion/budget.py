"""What one run may cost before it starts: the most rows a stream may have.

A module of its own, without imports, so that the command line's options can show the
default without loading the planner.
"""

#: The most rows a stream may have unless the caller allows more (``--max-rows``): 1e8 rows
#: are 55 h of motion at 2 ms, a CSV of about 15 GB.
MAX_ROWS = 100_000_000
