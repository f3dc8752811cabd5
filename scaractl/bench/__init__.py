"""`scaractl bench`: cost per cycle, and durations against the time-optimal references."""
