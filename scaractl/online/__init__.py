"""The online interpolator: a queue of statements planned as it grows, served over WebSocket."""
