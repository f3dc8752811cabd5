"""The arm's physics: the stream run through a dynamic model (MuJoCo)."""
