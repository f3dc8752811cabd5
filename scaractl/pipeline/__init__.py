"""One way from program text to stream: the run every command drives, and the comparison of runs."""
