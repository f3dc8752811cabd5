"""What a stream becomes: files, metrics, comparisons, the viewer."""
